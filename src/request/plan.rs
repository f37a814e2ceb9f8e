//! Which iterations a render does and where its state goes: iteration ranges
//! (`-i FIRST..END`), parts (`--part K/N`, `--part auto`), checkpoints and resumes. A
//! state file that exists is written only when it is the one resumed or `--overwrite`
//! is given ([`super::outputs::check_fresh_state`]).

use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::render::Budget;
use crate::state::{auto_part, part_range, PartSpec};

use super::options::Options;
use super::outputs::{check_fresh_state, state_option, StateFrom};

/// Seconds between checkpoints by default.
pub const DEFAULT_CHECKPOINT_EVERY: f64 = 60.0;

/// Which iterations a render does and where its state goes.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Global iterations to render; `None` with a time budget (from [`Plan::start`]).
    pub range: Option<Range<u64>>,
    /// The global index of the first iteration with a time budget (0 unless a library
    /// client asks for another, [`super::RenderRequest::starting_at`]).
    pub start: u64,
    /// Where the state is written (periodically, at the end and at interruption).
    pub checkpoint: Option<PathBuf>,
    /// Where the path of `checkpoint` came from (for messages).
    pub checkpoint_from: StateFrom,
    /// Seconds between checkpoints.
    pub every: f64,
    /// The state to continue.
    pub resume: Option<PathBuf>,
}

impl Plan {
    /// A plan of `budget` from iteration 0, without state files.
    pub fn of(budget: Budget) -> Plan {
        Plan {
            range: match budget {
                Budget::Iterations(n) => Some(0..n),
                Budget::Time(_) => None,
            },
            start: 0,
            checkpoint: None,
            checkpoint_from: StateFrom::Checkpoint,
            every: DEFAULT_CHECKPOINT_EVERY,
            resume: None,
        }
    }

    /// The global index of the first iteration the state's sums hold.
    pub fn first(&self) -> u64 {
        self.range.as_ref().map_or(self.start, |r| r.start)
    }

    /// The budget of the render loop: the whole range (the count includes a resumed
    /// state's iterations), or the time.
    pub fn budget(&self, budget: Budget) -> Budget {
        match &self.range {
            Some(r) => Budget::Iterations(r.end - r.start),
            None => budget,
        }
    }
}

/// The output path with `.state` appended: where a part's state goes by default.
pub fn default_state_path(output: &Path) -> PathBuf {
    let mut s = output.as_os_str().to_owned();
    s.push(".state");
    PathBuf::from(s)
}

/// Resolves the plan of `o`: `range` from `-i FIRST..END`, `budget` from `-i N` / `-t`.
pub fn resolve_plan(
    o: &Options,
    range: Option<Range<u64>>,
    budget: Budget,
    output: &Path,
) -> Result<Plan> {
    if o.time.is_some() && (range.is_some() || o.part.is_some()) {
        return Err(Error::usage(
            "-t: a time budget cannot be combined with -i FIRST..END or --part",
        ));
    }
    if o.parts.is_some() && o.part != Some(PartSpec::Auto) {
        return Err(Error::usage(
            "--parts: only valid together with --part auto",
        ));
    }
    let part = match &o.part {
        None => None,
        Some(p) => {
            if range.is_some() {
                return Err(Error::usage(
                    "--part and -i FIRST..END both choose the iterations: give one",
                ));
            }
            let Budget::Iterations(total) = budget else {
                return Err(Error::usage("--part: needs a count of iterations"));
            };
            let (k, n) = match *p {
                PartSpec::Index { k, n } => (k, n),
                PartSpec::Auto => auto_part(&|name| std::env::var(name).ok(), o.parts)
                    .map_err(|e| Error::usage(format!("--part auto: {e}")))?,
            };
            Some(part_range(total, k, n).map_err(|e| Error::usage(format!("--part: {e}")))?)
        }
    };
    let split = range.is_some() || part.is_some();
    let range = range.or(part).or(match budget {
        Budget::Iterations(n) => Some(0..n),
        Budget::Time(_) => None,
    });
    let (checkpoint, checkpoint_from) = match (&o.checkpoint, &o.resume) {
        (Some(c), _) => (Some(c.clone()), StateFrom::Checkpoint),
        (None, Some(r)) => (Some(r.clone()), StateFrom::Resume),
        (None, None) if split => (Some(default_state_path(output)), StateFrom::Default),
        (None, None) => (None, StateFrom::Checkpoint),
    };
    if o.overwrite && checkpoint.is_none() {
        return Err(Error::usage(
            "--overwrite: only valid together with a state file (--checkpoint FILE, a range or a part)",
        ));
    }
    if o.checkpoint_every.is_some() && checkpoint.is_none() {
        return Err(Error::usage(
            "--checkpoint-every: only valid together with --checkpoint FILE (or a range, a part or --resume)",
        ));
    }
    if let Some(c) = &checkpoint {
        check_fresh_state(
            state_option(checkpoint_from),
            c,
            o.resume.as_deref(),
            o.overwrite,
        )?;
    }
    let plan = Plan {
        range,
        start: 0,
        checkpoint,
        checkpoint_from,
        every: o.checkpoint_every.unwrap_or(DEFAULT_CHECKPOINT_EVERY),
        resume: o.resume.clone(),
    };
    if o.technique_images.is_some() && (plan.checkpoint.is_some() || plan.resume.is_some()) {
        return Err(Error::usage(
            "--technique-images: per-technique images cannot be checkpointed, resumed or split into parts",
        ));
    }
    Ok(plan)
}
