//! SIGINT and SIGTERM: the first stops the run at the next step (outputs completed, exit 130 or
//! 143), a second one exits at once.

use signal_hook::consts::{SIGINT, SIGTERM};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Which stop signals have arrived.
#[derive(Clone)]
pub(crate) struct Interrupts {
    any: Arc<AtomicBool>,
    term: Arc<AtomicBool>,
}

impl Interrupts {
    /// Installs the handlers (once, at start-up).
    pub(crate) fn install() -> std::io::Result<Self> {
        let any = Arc::new(AtomicBool::new(false));
        let term = Arc::new(AtomicBool::new(false));
        // The conditional exits first: they fire only when a signal has already been seen.
        signal_hook::flag::register_conditional_shutdown(SIGINT, 130, Arc::clone(&any))?;
        signal_hook::flag::register_conditional_shutdown(SIGTERM, 143, Arc::clone(&any))?;
        signal_hook::flag::register(SIGINT, Arc::clone(&any))?;
        signal_hook::flag::register(SIGTERM, Arc::clone(&any))?;
        signal_hook::flag::register(SIGTERM, Arc::clone(&term))?;
        Ok(Self { any, term })
    }

    /// Whether a stop signal has arrived.
    pub(crate) fn requested(&self) -> bool {
        self.any.load(Ordering::Relaxed)
    }

    /// The exit code of an interrupted run: 143 after SIGTERM, 130 after SIGINT.
    pub(crate) fn exit_code(&self) -> i32 {
        if self.term.load(Ordering::Relaxed) {
            143
        } else {
            130
        }
    }
}
