//! The progress bar of long runs.

use std::time::Instant;

/// A progress bar over a run's steps (every model's together), shown on a terminal once the run
/// has lasted a second.
pub(crate) struct Progress {
    bar: indicatif::ProgressBar,
    start: Instant,
}

impl Progress {
    pub(crate) fn new() -> Self {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(1),
            indicatif::ProgressDrawTarget::hidden(),
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} run [{bar:40}] {percent:>3}% eta {eta}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Self {
            bar,
            start: Instant::now(),
        }
    }

    /// `done` of `total` steps are taken.
    pub(crate) fn update(&self, done: u64, total: u64) {
        if self.bar.is_hidden()
            && self.start.elapsed().as_secs_f64() > 1.0
            && std::io::IsTerminal::is_terminal(&std::io::stderr())
        {
            self.bar
                .set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        self.bar.set_length(total.max(1));
        self.bar.set_position(done);
    }

    pub(crate) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
