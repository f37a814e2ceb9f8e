//! The state of a render: everything needed to continue it, or to add it to other parts
//! of the same render rendered elsewhere. A state file is what `--checkpoint` writes,
//! `--resume` reads and `weld merge` adds.
//!
//! A state holds the accumulator's channels (every channel of
//! [`Accumulator::channels`], as two-sum pairs), the ranges of global iterations it
//! covers, the global index of the next iteration and the [`Fingerprint`] of the scene
//! and of the settings that change the image. The memory-efficient VCM also hands each
//! iteration's light vertices to the next; a state does not store them: a render that
//! starts at iteration i > 0 re-traces iteration i - 1's light pass (the restart rule,
//! [`crate::request::RenderRequest::run`]).
//!
//! # File format (version 1)
//! Little-endian throughout:
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `WELDSTAT` |
//! | 4 | version (u32) = 1 |
//! | 4, 4 | width, height in pixels (u32; at most [`MAX_PIXELS`] pixels) |
//! | 8 | iterations in the sums (u64) = the total length of the ranges |
//! | 8 | the next global iteration (u64) = the end of the last range |
//! | 4 | R, the number of ranges (u32, at most [`MAX_RANGES`]) |
//! | 4 | C, the number of channels (u32, 2 to [`MAX_CHANNELS`]) |
//! | 4 | F, the fingerprint's length in bytes (u32, at most [`MAX_FINGERPRINT_BYTES`]) |
//! | 16 R | the ranges: first and end (u64 each; iterations first to end - 1), sorted, disjoint |
//! | F | the fingerprint: UTF-8 `key=value` lines ([`Fingerprint::to_text`]) |
//! | per channel | name length (u32, 1 to [`MAX_NAME_BYTES`]), name (UTF-8), components per pixel (u32, 1 to [`MAX_COMPONENTS`]) |
//! | per channel | width x height x components sums, pixels in rows top to bottom, each as hi, lo (f64 each; the sum is hi + lo) |
//! | 32 | SHA-256 of every byte before it |
//!
//! Reading checks the header's sizes against their limits and against the file's length
//! before allocating anything, then the checksum, then that every sum is finite and the
//! ranges are consistent, then the meaning of the sums ([`meaning`]: not negative, means
//! within f32, the resolution the fingerprint's); each failure is a one-line error naming
//! the file. A merge's result is checked for meaning too.

pub mod fingerprint;
pub mod meaning;
pub mod parts;

use std::ops::Range;
use std::path::Path;

use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::film::{Accumulator, Channel, Sum};

pub use fingerprint::Fingerprint;
pub use parts::{auto_part, part_range, PartSpec};

/// The first bytes of every state file.
pub const MAGIC: &[u8; 8] = b"WELDSTAT";
/// The version of the format this code writes and reads.
pub const VERSION: u32 = 1;
/// Most pixels a state may hold (as the command line's largest image).
pub const MAX_PIXELS: u64 = 1 << 26;
/// Most iteration ranges in one state.
pub const MAX_RANGES: u32 = 1 << 20;
/// Most channels in one state.
pub const MAX_CHANNELS: u32 = 64;
/// Most components a channel has per pixel.
pub const MAX_COMPONENTS: u32 = 64;
/// Longest channel name, in bytes.
pub const MAX_NAME_BYTES: u32 = 256;
/// Longest fingerprint, in bytes.
pub const MAX_FINGERPRINT_BYTES: u32 = 1 << 16;
/// Largest state file read.
pub const MAX_STATE_FILE_BYTES: u64 = 1 << 38;

const HEADER_BYTES: usize = 48;
const CHECKSUM_BYTES: usize = 32;

/// A render's state (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub fingerprint: Fingerprint,
    /// The global iterations in the sums: sorted, disjoint, non-empty ranges.
    ranges: Vec<Range<u64>>,
    /// The global index of the next iteration: the end of the last range (0 if none).
    next_iteration: u64,
    accumulator: Accumulator,
}

impl State {
    /// A state of `accumulator` holding the iterations `ranges` (sorted, disjoint and
    /// non-empty, as many iterations as the accumulator counts).
    pub fn new(
        fingerprint: Fingerprint,
        ranges: Vec<Range<u64>>,
        accumulator: Accumulator,
    ) -> Result<State, String> {
        let ranges: Vec<Range<u64>> = ranges.into_iter().filter(|r| r.end > r.start).collect();
        if let Some(w) = ranges.windows(2).find(|w| w[1].start < w[0].end) {
            return Err(format!(
                "the iteration ranges {} and {} are unsorted or overlap",
                show(&w[0]),
                show(&w[1])
            ));
        }
        let total: u64 = ranges.iter().map(|r| r.end - r.start).sum();
        if total != accumulator.iterations() {
            return Err(format!(
                "the ranges hold {total} iterations, the sums {}",
                accumulator.iterations()
            ));
        }
        Ok(State {
            fingerprint,
            next_iteration: ranges.last().map_or(0, |r| r.end),
            ranges: coalesce(ranges),
            accumulator,
        })
    }

    pub fn ranges(&self) -> &[Range<u64>] {
        &self.ranges
    }

    pub fn next_iteration(&self) -> u64 {
        self.next_iteration
    }

    pub fn accumulator(&self) -> &Accumulator {
        &self.accumulator
    }

    pub fn into_accumulator(self) -> Accumulator {
        self.accumulator
    }

    /// Where a render of the iterations from `first` on continues this state: the end of
    /// its one range, which must start at `first` (0 for a whole render), or `first` for
    /// an empty state.
    pub fn resume_point(&self, first: u64) -> Result<u64, String> {
        match &self.ranges[..] {
            [] => Ok(first),
            [r] if r.start == first => Ok(r.end),
            [r] => Err(format!(
                "it holds iterations {}, not a range starting at {first}",
                show(r)
            )),
            _ => Err(format!(
                "it holds the separate ranges {}: only a contiguous range continues",
                show_all(&self.ranges)
            )),
        }
    }

    /// The state file's bytes (see the module docs).
    pub fn to_bytes(&self) -> Vec<u8> {
        let acc = &self.accumulator;
        let fp = self.fingerprint.to_text();
        let values: usize = acc.channels().iter().map(|c| c.data.len()).sum();
        let mut b = Vec::with_capacity(HEADER_BYTES + 16 * values + fp.len() + 1024);
        b.extend_from_slice(MAGIC);
        let u32s = |b: &mut Vec<u8>, v: u32| b.extend_from_slice(&v.to_le_bytes());
        let u64s = |b: &mut Vec<u8>, v: u64| b.extend_from_slice(&v.to_le_bytes());
        u32s(&mut b, VERSION);
        u32s(&mut b, acc.width as u32);
        u32s(&mut b, acc.height as u32);
        u64s(&mut b, acc.iterations());
        u64s(&mut b, self.next_iteration);
        u32s(&mut b, self.ranges.len() as u32);
        u32s(&mut b, acc.channels().len() as u32);
        u32s(&mut b, fp.len() as u32);
        for r in &self.ranges {
            u64s(&mut b, r.start);
            u64s(&mut b, r.end);
        }
        b.extend_from_slice(fp.as_bytes());
        for c in acc.channels() {
            u32s(&mut b, c.name.len() as u32);
            b.extend_from_slice(c.name.as_bytes());
            u32s(&mut b, c.components as u32);
        }
        for c in acc.channels() {
            for s in &c.data {
                b.extend_from_slice(&s.hi.to_le_bytes());
                b.extend_from_slice(&s.lo.to_le_bytes());
            }
        }
        let sum = Sha256::digest(&b);
        b.extend_from_slice(&sum);
        b
    }

    /// Parses a state file's bytes; the error says what is wrong (without the file name).
    pub fn from_bytes(bytes: &[u8]) -> Result<State, String> {
        let mut r = Reader { bytes, pos: 0 };
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err("not a Weld state file (no WELDSTAT magic)".into());
        }
        r.pos = MAGIC.len();
        let version = r.u32()?;
        if version != VERSION {
            return Err(format!(
                "state format version {version}, this Weld reads version {VERSION}"
            ));
        }
        let (width, height) = (r.u32()? as u64, r.u32()? as u64);
        let iterations = r.u64()?;
        let next = r.u64()?;
        let n_ranges = r.u32()?;
        let n_channels = r.u32()?;
        let fp_len = r.u32()?;
        // The header's sizes, against their limits, before anything is allocated.
        if width == 0 || height == 0 || width * height > MAX_PIXELS {
            return Err(format!(
                "{width} x {height} pixels (at least 1 x 1, at most {MAX_PIXELS} pixels)"
            ));
        }
        limit("iteration ranges", n_ranges, 0, MAX_RANGES)?;
        limit("channels", n_channels, 2, MAX_CHANNELS)?;
        limit("fingerprint bytes", fp_len, 1, MAX_FINGERPRINT_BYTES)?;
        let mut ranges = Vec::with_capacity(n_ranges as usize);
        for _ in 0..n_ranges {
            let (start, end) = (r.u64()?, r.u64()?);
            ranges.push(start..end);
        }
        let fp_text = std::str::from_utf8(r.take(fp_len as usize)?)
            .map_err(|_| "the fingerprint is not UTF-8".to_string())?
            .to_string();
        let mut headers = Vec::with_capacity(n_channels as usize);
        for _ in 0..n_channels {
            let len = r.u32()?;
            limit("bytes in a channel name", len, 1, MAX_NAME_BYTES)?;
            let name = std::str::from_utf8(r.take(len as usize)?)
                .map_err(|_| "a channel name is not UTF-8".to_string())?
                .to_string();
            let components = r.u32()?;
            limit(
                &format!("components of channel {name}"),
                components,
                1,
                MAX_COMPONENTS,
            )?;
            headers.push((name, components as u64));
        }
        // The file's length against the header's.
        let pixels = width * height;
        let values: u64 = headers.iter().map(|(_, c)| pixels * c).sum();
        let expected = r.pos as u64 + 16 * values + CHECKSUM_BYTES as u64;
        let len = bytes.len() as u64;
        if len < expected {
            return Err(format!(
                "truncated: {len} bytes, the header describes {expected}"
            ));
        }
        if len > expected {
            return Err(format!(
                "{} bytes after the end the header describes ({expected} bytes)",
                len - expected
            ));
        }
        let body = &bytes[..bytes.len() - CHECKSUM_BYTES];
        if Sha256::digest(body)[..] != bytes[bytes.len() - CHECKSUM_BYTES..] {
            return Err("checksum mismatch: the file is corrupted".into());
        }
        let mut channels = Vec::with_capacity(headers.len());
        for (name, components) in headers {
            let n = (pixels * components) as usize;
            let raw = r.take(16 * n)?;
            let data: Vec<Sum> = raw
                .chunks_exact(16)
                .map(|c| Sum {
                    hi: f64::from_le_bytes(c[..8].try_into().unwrap_or_default()),
                    lo: f64::from_le_bytes(c[8..].try_into().unwrap_or_default()),
                })
                .collect();
            if let Some(i) = data.iter().position(|s| !s.is_finite()) {
                return Err(format!(
                    "channel {name}: the sum of pixel {} is not finite",
                    i / components as usize
                ));
            }
            channels.push(Channel {
                name,
                components: components as usize,
                data,
            });
        }
        let acc = Accumulator::from_parts(width as usize, height as usize, iterations, channels)?;
        let fingerprint = Fingerprint::from_text(&fp_text)?;
        meaning::check_resolution(&fingerprint, width, height)?;
        meaning::check_sums(&acc, &fingerprint)?;
        let state = State::new(fingerprint, ranges, acc)?;
        if state.next_iteration != next {
            return Err(format!(
                "the next iteration is {next}, the ranges end at {}",
                state.next_iteration
            ));
        }
        Ok(state)
    }

    /// Reads a state file, bounded like every input ([`crate::input::read_bounded_replaceable`]);
    /// errors name the file.
    pub fn read(path: &Path) -> Result<State> {
        let bytes = crate::input::read_bounded_replaceable(path, MAX_STATE_FILE_BYTES)
            .map_err(|e| Error::io(path, e))?;
        State::from_bytes(&bytes).map_err(|e| Error::io(path, format!("state file: {e}")))
    }

    /// Writes the state file atomically ([`crate::fs::write_file_atomic`]).
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::fs::write_file_atomic(path, &self.to_bytes())
    }
}

/// The result of [`merge`]: the sum of the states, and the gaps between their ranges.
#[derive(Clone, Debug)]
pub struct Merged {
    pub state: State,
    /// Iterations below the end of the last range that no state holds (from 0 on).
    pub gaps: Vec<Range<u64>>,
}

/// Adds states of parts of one render (`names` name them in errors): their fingerprints
/// must be equal and their ranges disjoint. The states are added in the order of their
/// first iterations, whatever their order here; the result's image equals that of one
/// render of the union of the ranges (bit for bit: [`crate::film::Sum`]).
pub fn merge(states: &[State], names: &[String]) -> Result<Merged, String> {
    let name = |i: usize| {
        names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("state {i}"))
    };
    let first = states.first().ok_or("no state to merge")?;
    for (i, s) in states.iter().enumerate().skip(1) {
        first
            .fingerprint
            .check(&name(0), &s.fingerprint, &name(i))?;
    }
    // Overlaps, between any two inputs.
    let mut all: Vec<(Range<u64>, usize)> = states
        .iter()
        .enumerate()
        .flat_map(|(i, s)| s.ranges.iter().map(move |r| (r.clone(), i)))
        .collect();
    all.sort_by_key(|(r, _)| (r.start, r.end));
    if let Some(w) = all.windows(2).find(|w| w[1].0.start < w[0].0.end) {
        return Err(format!(
            "iterations {} of {} overlap iterations {} of {}",
            show(&w[0].0),
            name(w[0].1),
            show(&w[1].0),
            name(w[1].1)
        ));
    }
    let mut order: Vec<usize> = (0..states.len()).collect();
    order.sort_by_key(|&i| states[i].ranges.first().map_or(u64::MAX, |r| r.start));
    let mut acc = states[order[0]].accumulator.clone();
    for &i in &order[1..] {
        acc.merge(&states[i].accumulator)
            .map_err(|e| format!("{} against {}: {e}", name(i), name(order[0])))?;
    }
    let ranges = coalesce(all.into_iter().map(|(r, _)| r).collect());
    let mut gaps = Vec::new();
    let mut at = 0;
    for r in &ranges {
        if r.start > at {
            gaps.push(at..r.start);
        }
        at = r.end;
    }
    meaning::check_sums(&acc, &first.fingerprint)?;
    let state = State::new(first.fingerprint.clone(), ranges, acc)?;
    Ok(Merged { state, gaps })
}

/// `a..b` as the command line writes ranges.
pub fn show(r: &Range<u64>) -> String {
    format!("{}..{}", r.start, r.end)
}

fn show_all(rs: &[Range<u64>]) -> String {
    rs.iter().map(show).collect::<Vec<_>>().join(", ")
}

/// Sorted, disjoint ranges with adjacent ones joined.
fn coalesce(ranges: Vec<Range<u64>>) -> Vec<Range<u64>> {
    let mut out: Vec<Range<u64>> = Vec::with_capacity(ranges.len());
    for r in ranges {
        match out.last_mut() {
            Some(last) if last.end == r.start => last.end = r.end,
            _ => out.push(r),
        }
    }
    out
}

fn limit(what: &str, v: u32, lo: u32, hi: u32) -> Result<(), String> {
    if v < lo || v > hi {
        return Err(format!("{v} {what} (from {lo} to {hi})"));
    }
    Ok(())
}

/// Reads the header fields in order, refusing to read past the end.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| {
            format!(
                "truncated: {} bytes, the header needs more than {}",
                self.bytes.len(),
                self.pos
            )
        })?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn u32(&mut self) -> Result<u32, String> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u64(&mut self) -> Result<u64, String> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
}

#[cfg(test)]
mod tests;
