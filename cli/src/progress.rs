//! The progress bar of long runs.

use std::time::Instant;

/// A progress bar over `runs` runs, shown on a terminal once a run has lasted a second.
pub(crate) struct Progress {
    bar: indicatif::ProgressBar,
    start: Instant,
    runs: u64,
}

impl Progress {
    pub(crate) fn new(runs: u64) -> Self {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(1000 * runs),
            indicatif::ProgressDrawTarget::hidden(),
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} {msg} [{bar:40}] {percent:>3}% eta {eta}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Self {
            bar,
            start: Instant::now(),
            runs,
        }
    }
    /// Run `run` (of model `name`) has done `done` of its `total` steps.
    pub(crate) fn update(&self, run: u64, name: &str, done: u64, total: u64) {
        if self.bar.is_hidden()
            && self.start.elapsed().as_secs_f64() > 1.0
            && std::io::IsTerminal::is_terminal(&std::io::stderr())
        {
            self.bar
                .set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        self.bar
            .set_message(format!("{name} ({}/{})", run + 1, self.runs));
        self.bar
            .set_position(1000 * run + 1000 * done / total.max(1));
    }
    pub(crate) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
