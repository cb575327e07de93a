//! Run-folder files go through the project's one atomic writer ([`durable::write_atomic`]:
//! temp file beside the target, fsync, rename, temp removed on every error path, the usual
//! file mode); [`remove_stale`] sweeps the temporary files a killed run left behind.

pub use durable::{remove_stale, tmp_path, write_atomic, TMP_SUFFIX};
