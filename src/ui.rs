//! Terminal output shared by the subcommands: progress bars, error printing and interrupts.

use indicatif::{ProgressBar, ProgressStyle};

/// A progress bar over `len` items (hidden when stderr is not a terminal).
pub fn progress(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>10} [{bar:30}] {pos}/{len} {per_sec} eta {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_prefix(what.to_string());
    pb
}

/// A progress bar that shows what [`pipeline`] reports: frames done, each bad frame's error
/// (with its causes), notes.
pub struct BarProgress(ProgressBar);

impl BarProgress {
    /// A bar titled `what`, over `len` frames until the run says how many it labels.
    pub fn new(len: u64, what: &str) -> Self {
        BarProgress(progress(len, what))
    }

    /// Clears the bar.
    pub fn finish(&self) {
        self.0.finish_and_clear();
    }
}

impl pipeline::Progress for BarProgress {
    fn start(&self, frames: usize) {
        self.0.set_length(frames as u64);
    }
    fn tick(&self) {
        self.0.inc(1);
    }
    fn failed(&self, scan: &str, error: &pipeline::PipelineError) {
        self.0.suspend(|| {
            eprintln!("error: frame {scan}");
            let mut cause: Option<&dyn std::error::Error> = Some(error);
            while let Some(c) = cause {
                eprintln!("  caused by: {c}");
                cause = c.source();
            }
        });
    }
    fn note(&self, text: &str) {
        self.0.suspend(|| eprintln!("note: {text}"));
    }
}

/// Print an error and its chain of causes to stderr.
pub fn print_error(e: &anyhow::Error) {
    eprintln!("error: {e}");
    for cause in e.chain().skip(1) {
        eprintln!("  caused by: {cause}");
    }
}

/// The error of a command stopped by SIGINT / SIGTERM after it finished the frames in flight
/// and wrote its summary; `main` exits with [`durable::interrupt::EXIT_CODE`] (130).
#[derive(Debug)]
pub struct Interrupted {
    /// Frames not started.
    pub left: usize,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted: {} frames not started; the summary describes the frames done, and the same command finishes the rest",
            self.left
        )
    }
}

impl std::error::Error for Interrupted {}

/// Installs the interrupt handler of a frame-processing command: the first Ctrl-C lets the
/// frames in flight finish and the summary be written; a second one ends the process.
pub fn watch_interrupts() -> anyhow::Result<()> {
    durable::interrupt::install().map_err(anyhow::Error::msg)
}
