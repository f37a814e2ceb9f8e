//! Writing a render's state while it runs (`--checkpoint FILE --checkpoint-every S`): in
//! a background thread from a copy of the sums, so that rendering goes on while the file
//! is written; a checkpoint falls due again while the previous one is still being written
//! waits for the next iteration.

use std::ops::Range;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use crate::film::Accumulator;
use crate::state::{Fingerprint, State};

/// The checkpoints of one render.
pub struct Checkpointer {
    path: PathBuf,
    every: Duration,
    fingerprint: Fingerprint,
    /// The global index of the first iteration in the sums.
    first: u64,
    last: Instant,
    writer: Option<JoinHandle<()>>,
    /// The first error of a background write (reported, the render goes on).
    failed: Arc<Mutex<Option<Error>>>,
}

impl Checkpointer {
    pub fn new(path: PathBuf, every: f64, fingerprint: Fingerprint, first: u64) -> Checkpointer {
        Checkpointer {
            path,
            every: Duration::from_secs_f64(every),
            fingerprint,
            first,
            last: Instant::now(),
            writer: None,
            failed: Arc::default(),
        }
    }

    fn state(&self, acc: Accumulator, next: u64) -> Result<State> {
        let ranges: Vec<Range<u64>> = std::iter::once(self.first..next).collect();
        State::new(self.fingerprint.clone(), ranges, acc)
            .map_err(|e| Error::io(&self.path, format!("state: {e}")))
    }

    /// After an iteration: writes a checkpoint in the background if one is due and the
    /// previous one is written.
    pub fn after_iteration(&mut self, acc: &Accumulator, next: u64) {
        if self.last.elapsed() < self.every {
            return;
        }
        if self.writer.as_ref().is_some_and(|w| !w.is_finished()) {
            return;
        }
        if let Some(w) = self.writer.take() {
            let _ = w.join();
        }
        self.last = Instant::now();
        let state = self.state(acc.clone(), next);
        let (path, failed) = (self.path.clone(), self.failed.clone());
        self.writer = Some(std::thread::spawn(move || {
            if let Err(e) = state.and_then(|s| s.write(&path)) {
                if let Ok(mut f) = failed.lock() {
                    if f.is_none() {
                        eprintln!("weld: warning: checkpoint not written: {e}");
                        *f = Some(e);
                    }
                }
            }
        }));
    }

    /// The final state, written now (after any background write).
    pub fn finish(mut self, acc: Accumulator, next: u64) -> Result<()> {
        if let Some(w) = self.writer.take() {
            let _ = w.join();
        }
        self.state(acc, next)?.write(&self.path)
    }
}
