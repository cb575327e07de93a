//! The interrupt flag. A command that processes frames installs the SIGINT / SIGTERM handler
//! with [`install`], asks [`requested`] before it starts each frame, lets the frames in flight
//! finish, writes its summary and exits with [`EXIT_CODE`]. A second signal ends the process
//! at once, as the default handler would.

use std::sync::atomic::{AtomicBool, Ordering};

/// Exit status of a command stopped by an interrupt (128 + SIGINT), as shells report it.
pub const EXIT_CODE: i32 = 130;

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Whether an interrupt arrived.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// Marks an interrupt as arrived (what the handler does; tests call it directly).
pub fn request() {
    REQUESTED.store(true, Ordering::Relaxed);
}

/// Installs the handler once per process: the first signal sets the flag, a second exits
/// with [`EXIT_CODE`] at once. Installing twice is harmless.
pub fn install() -> Result<(), String> {
    static DONE: std::sync::Once = std::sync::Once::new();
    let mut result = Ok(());
    DONE.call_once(|| {
        result = ctrlc::set_handler(|| {
            if REQUESTED.swap(true, Ordering::Relaxed) {
                std::process::exit(EXIT_CODE);
            }
        })
        .map_err(|e| format!("cannot install the interrupt handler: {e}"));
    });
    result
}
