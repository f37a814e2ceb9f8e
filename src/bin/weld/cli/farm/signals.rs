//! SIGINT and SIGTERM during `weld render`: the first asks the render to stop after the
//! iteration in progress (and to abandon it if that takes more than [`GRACE`]), so that
//! the finished iterations are written; a second exits at once, removing the temporary
//! files of the writes in progress ([`weld::fs::remove_pending_temporaries`]).

use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::Arc;
use std::time::Duration;

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::{Handle, Signals};

use weld::error::{Error, Result};
use weld::render::Control;

/// How long the iteration in progress may still run after the first signal.
pub const GRACE: Duration = Duration::from_secs(1);

/// The signal handling of one render, from [`Interrupts::install`] until dropped.
pub struct Interrupts {
    first: Arc<AtomicI32>,
    handle: Handle,
}

impl Interrupts {
    /// Routes SIGINT and SIGTERM to `control` (see the module docs).
    pub fn install(control: Control) -> Result<Interrupts> {
        let mut signals = Signals::new([SIGINT, SIGTERM])
            .map_err(|e| Error::usage(format!("cannot handle SIGINT and SIGTERM: {e}")))?;
        let handle = signals.handle();
        let first = Arc::new(AtomicI32::new(0));
        let seen = first.clone();
        std::thread::spawn(move || {
            for signal in signals.forever() {
                if seen.load(Ordering::SeqCst) != 0 {
                    weld::fs::remove_pending_temporaries();
                    eprintln!(
                        "weld: {}: stopped at once, nothing more written",
                        name(signal)
                    );
                    std::process::exit(128 + signal);
                }
                seen.store(signal, Ordering::SeqCst);
                control.request_stop();
                let c = control.clone();
                std::thread::spawn(move || {
                    std::thread::sleep(GRACE);
                    c.request_abandon();
                });
            }
        });
        Ok(Interrupts { first, handle })
    }

    /// The first signal received, if any.
    pub fn received(&self) -> Option<i32> {
        match self.first.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s),
        }
    }
}

impl Drop for Interrupts {
    fn drop(&mut self) {
        self.handle.close();
    }
}

/// The signal's name.
pub fn name(signal: i32) -> &'static str {
    match signal {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}
