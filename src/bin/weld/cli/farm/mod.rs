//! Renders that survive interruption and are split across machines: iteration ranges
//! (`-i FIRST..END`, `--part K/N`, `--part auto`), checkpoints (`--checkpoint`,
//! `--checkpoint-every`, `--resume`), signal handling ([`signals`]) and `weld merge`
//! ([`merge`]). The state files are the library's ([`weld::state`]).

pub mod checkpoint;
pub mod merge;
pub mod signals;

use std::ops::Range;
use std::path::{Path, PathBuf};

use weld::error::{quote, Error, Result};
use weld::render::Budget;
use weld::state::{auto_part, part_range, PartSpec};

use super::options::{parse_count, parse_float, RenderArgs};

/// Seconds between checkpoints by default.
pub const DEFAULT_CHECKPOINT_EVERY: f64 = 60.0;

/// Which iterations a render does and where its state goes.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Global iterations to render; `None` with a time budget (from iteration 0).
    pub range: Option<Range<u64>>,
    /// Where the state is written (periodically, at the end and at interruption).
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    pub every: f64,
    /// The state to continue.
    pub resume: Option<PathBuf>,
}

impl Plan {
    /// The global index of the first iteration the state's sums hold.
    pub fn first(&self) -> u64 {
        self.range.as_ref().map_or(0, |r| r.start)
    }

    /// The budget of the library's job: the whole range (the count includes a resumed
    /// state's iterations), or the time.
    pub fn budget(&self, budget: Budget) -> Budget {
        match &self.range {
            Some(r) => Budget::Iterations(r.end - r.start),
            None => budget,
        }
    }
}

/// `FIRST..END` of `-i`, if it is one.
pub fn parse_range(v: &str) -> Result<Option<Range<u64>>> {
    let Some((a, b)) = v.trim().split_once("..") else {
        return Ok(None);
    };
    let first = parse_count("-i FIRST..END", a, 0)?;
    let end = parse_count("-i FIRST..END", b, 0)?;
    if end <= first {
        return Err(Error::usage(format!(
            "-i: the range '{}' is empty (END must be greater than FIRST)",
            quote(v)
        )));
    }
    Ok(Some(first..end))
}

/// The output path with `.state` appended: where a part's state goes by default.
pub fn default_state_path(output: &Path) -> PathBuf {
    let mut s = output.as_os_str().to_owned();
    s.push(".state");
    PathBuf::from(s)
}

/// Resolves the options of this module: `range` from `-i FIRST..END`, `budget` from `-i N`
/// / `-t`, `time_given` whether `-t` was.
pub fn resolve(
    a: &RenderArgs,
    range: Option<Range<u64>>,
    budget: Budget,
    time_given: bool,
    output: &Path,
) -> Result<Plan> {
    if time_given && (range.is_some() || a.part.is_some()) {
        return Err(Error::usage(
            "-t: a time budget cannot be combined with -i FIRST..END or --part",
        ));
    }
    if a.parts.is_some() && a.part.as_deref().map(str::trim) != Some("auto") {
        return Err(Error::usage(
            "--parts: only valid together with --part auto",
        ));
    }
    let part = match a.part.as_deref() {
        None => None,
        Some(p) => {
            if range.is_some() {
                return Err(Error::usage(
                    "--part and -i FIRST..END both choose the iterations: give one",
                ));
            }
            let total = match budget {
                Budget::Iterations(n) => n,
                Budget::Time(_) => unreachable!("refused above"),
            };
            let (k, n) =
                match PartSpec::parse(p).map_err(|e| Error::usage(format!("--part: {e}")))? {
                    PartSpec::Index { k, n } => (k, n),
                    PartSpec::Auto => {
                        let parts = a
                            .parts
                            .as_ref()
                            .map(|v| parse_count("--parts", v, 1))
                            .transpose()?;
                        auto_part(&|name| std::env::var(name).ok(), parts)
                            .map_err(|e| Error::usage(format!("--part auto: {e}")))?
                    }
                };
            Some(part_range(total, k, n).map_err(|e| Error::usage(format!("--part: {e}")))?)
        }
    };
    let split = range.is_some() || part.is_some();
    let range = range.or(part).or(match budget {
        Budget::Iterations(n) => Some(0..n),
        Budget::Time(_) => None,
    });
    let every = match &a.checkpoint_every {
        None => DEFAULT_CHECKPOINT_EVERY,
        Some(v) => parse_float("--checkpoint-every", v, 0.0, 1e9, true)?,
    };
    let checkpoint = match (&a.checkpoint, &a.resume) {
        (Some(c), _) => Some(c.clone()),
        (None, Some(r)) => Some(r.clone()),
        (None, None) if split => Some(default_state_path(output)),
        (None, None) => None,
    };
    if a.checkpoint_every.is_some() && checkpoint.is_none() {
        return Err(Error::usage(
            "--checkpoint-every: only valid together with --checkpoint FILE (or a range, a part or --resume)",
        ));
    }
    let plan = Plan {
        range,
        checkpoint,
        every,
        resume: a.resume.clone(),
    };
    if a.technique_images.is_some() && (plan.checkpoint.is_some() || plan.resume.is_some()) {
        return Err(Error::usage(
            "--technique-images: per-technique images cannot be checkpointed, resumed or split into parts",
        ));
    }
    Ok(plan)
}
