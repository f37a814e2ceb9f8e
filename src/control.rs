//! Stop requests from outside a render: a signal handler, a Python KeyboardInterrupt, a
//! user interface. A [`Control`] is shared (cloned) between the render and whoever may
//! stop it.
//!
//! Two levels: *stop* lets the iteration in progress finish (its estimates are kept) and
//! then ends the render; *abandon* ends it as soon as the passes notice (between rows of
//! the camera pass and between chunks of light sub-paths), and the iteration in progress
//! is discarded, so the result holds only whole iterations.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Debug, Default)]
struct Flags {
    stop: AtomicBool,
    abandon: AtomicBool,
}

/// A shared stop switch for one render (or several); clones share the same flags.
#[derive(Clone, Debug, Default)]
pub struct Control {
    flags: Arc<Flags>,
}

impl Control {
    pub fn new() -> Control {
        Control::default()
    }

    /// Ends the render after the iteration in progress.
    pub fn request_stop(&self) {
        self.flags.stop.store(true, Ordering::SeqCst);
    }

    /// Ends the render now, discarding the iteration in progress (implies a stop).
    pub fn request_abandon(&self) {
        self.flags.stop.store(true, Ordering::SeqCst);
        self.flags.abandon.store(true, Ordering::SeqCst);
    }

    /// Whether a stop (or an abandon) was requested.
    #[inline]
    pub fn stop_requested(&self) -> bool {
        self.flags.stop.load(Ordering::Relaxed)
    }

    /// Whether the iteration in progress is to be abandoned.
    #[inline]
    pub fn abandon_requested(&self) -> bool {
        self.flags.abandon.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_flags_and_abandon_implies_stop() {
        let c = Control::new();
        let d = c.clone();
        assert!(!d.stop_requested() && !d.abandon_requested());
        c.request_stop();
        assert!(d.stop_requested() && !d.abandon_requested());
        let e = Control::new();
        e.clone().request_abandon();
        assert!(e.stop_requested() && e.abandon_requested());
    }
}
