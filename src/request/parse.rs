//! Parsers of option values and the limits they are checked against: every message names
//! the option as the command line spells it (`--max-path-length: ...`, `-r: ...`).

use std::ops::Range;

use crate::error::{quote, Error, Result};
use crate::render::Budget;

/// Parses an unsigned integer option.
pub fn parse_count(name: &str, v: &str, min: u64) -> Result<u64> {
    let n: u64 = v.trim().parse().map_err(|_| {
        Error::usage(format!(
            "{name}: '{}' is not a non-negative integer",
            quote(v)
        ))
    })?;
    if n < min {
        return Err(Error::usage(format!(
            "{name}: must be at least {min}, got {n}"
        )));
    }
    Ok(n)
}

/// Parses a finite floating-point option within [lo, hi] (`lo_open`: excluding lo).
pub fn parse_float(name: &str, v: &str, lo: f64, hi: f64, lo_open: bool) -> Result<f64> {
    let x: f64 = v
        .trim()
        .parse()
        .map_err(|_| Error::usage(format!("{name}: '{}' is not a number", quote(v))))?;
    if !x.is_finite() {
        return Err(Error::usage(format!(
            "{name}: must be finite, got '{}'",
            quote(v)
        )));
    }
    if x < lo || (lo_open && x == lo) || x > hi {
        let range = if lo_open {
            format!("> {lo}")
        } else {
            format!(">= {lo}")
        };
        let hi_s = if hi.is_finite() {
            format!(" and <= {hi}")
        } else {
            String::new()
        };
        return Err(Error::usage(format!(
            "{name}: must be {range}{hi_s}, got '{}'",
            quote(v.trim())
        )));
    }
    Ok(x)
}

/// Most pixels any image may have, whatever the memory (the render also needs about
/// 0.5 KB per pixel for light vertices and accumulation).
const MAX_PIXELS: u64 = 1 << 26;
/// Approximate bytes a render needs per pixel (accumulator, iteration buffer, light
/// vertices of the bidirectional algorithms).
const BYTES_PER_PIXEL: u64 = 512;

/// Parses `WxH`, refusing zero, malformed and too large resolutions.
pub fn parse_resolution(v: &str) -> Result<(u32, u32)> {
    let bad = || {
        Error::usage(format!(
            "-r: '{}' is not a resolution WxH (e.g. 512x512)",
            quote(v)
        ))
    };
    let (w, h) = v.trim().split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u64 = w.trim().parse().map_err(|_| bad())?;
    let h: u64 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(Error::usage(format!(
            "-r: resolution must be at least 1x1, got {}",
            quote(v)
        )));
    }
    check_resolution(w, h)
}

/// Refuses an image too large for the fixed limit or the available memory.
pub(crate) fn check_resolution(w: u64, h: u64) -> Result<(u32, u32)> {
    let pixels = w.saturating_mul(h);
    check_memory(
        &format!("-r: {w}x{h}"),
        pixels > MAX_PIXELS,
        pixels.saturating_mul(BYTES_PER_PIXEL),
    )?;
    Ok((w as u32, h as u32))
}

/// A scene file's film size, checked as `-r`'s is.
pub(crate) fn parse_resolution_typed(w: u32, h: u32) -> Result<(u32, u32)> {
    parse_resolution(&format!("{w}x{h}"))
}

/// Most light sub-paths an iteration may trace (as many as the largest image has pixels).
const MAX_LIGHT_PATHS: u64 = MAX_PIXELS;
/// Vertices the light pass makes room for per light sub-path, each with its BSDF and its
/// range-search record ([`crate::transport::vcm::bytes_per_stored_vertex`]).
const LIGHT_VERTICES_PER_PATH: u64 = 4;

/// Approximate bytes `n` light sub-paths an iteration need.
pub(crate) fn light_path_bytes(n: u64) -> u64 {
    let per_path =
        LIGHT_VERTICES_PER_PATH * crate::transport::vcm::bytes_per_stored_vertex() as u64;
    n.saturating_mul(per_path)
}

/// Refuses what `what` asks for when it is over its fixed limit (`over_limit`) or needs
/// more than the available memory, before anything is allocated: the error says both.
pub(crate) fn check_memory(what: &str, over_limit: bool, need: u64) -> Result<()> {
    let available = available_memory();
    if over_limit || available.is_some_and(|a| need > a) {
        return Err(Error::usage(format!(
            "{what} is too large: it needs about {} MiB{}",
            need / (1 << 20),
            available
                .map(|a| format!(", {} MiB are available", a / (1 << 20)))
                .unwrap_or_default()
        )));
    }
    Ok(())
}

/// Checks the memory of `n` light sub-paths as `-r`'s is (together with the image's:
/// both are allocated for the render).
pub(crate) fn parse_light_paths(n: u64, pixels: u64) -> Result<u32> {
    check_memory(
        &format!("--light-paths {n}"),
        n > MAX_LIGHT_PATHS,
        light_path_bytes(n).saturating_add(pixels.saturating_mul(BYTES_PER_PIXEL)),
    )?;
    Ok(n as u32)
}

/// Available memory in bytes (Linux `MemAvailable`), if known.
pub fn available_memory() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Parses `-D NAME=VALUE` options.
pub fn parse_defines(defs: &[String]) -> Result<Vec<(String, String)>> {
    defs.iter()
        .map(|d| {
            let (name, value) = d
                .split_once('=')
                .ok_or_else(|| Error::usage(format!("-D: '{}' is not NAME=VALUE", quote(d))))?;
            let name = name.trim();
            if name.is_empty() || name.contains(['$', ',']) || name.chars().any(char::is_whitespace)
            {
                return Err(Error::usage(format!(
                    "-D: '{}' is not a parameter name",
                    quote(name)
                )));
            }
            Ok((name.to_string(), value.to_string()))
        })
        .collect()
}

/// The default thread count: all cores.
pub fn all_cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// Threads per logical core that `--threads` may ask for (see [`max_threads`]).
pub const THREADS_PER_CORE: usize = 4;
/// Threads `--threads` may always ask for, whatever the core count (see [`max_threads`]).
pub const MIN_THREAD_LIMIT: usize = 64;

/// Most threads a render may start: [`THREADS_PER_CORE`] per logical core, and at least
/// [`MIN_THREAD_LIMIT`]. More only costs: each thread is started and joined every
/// iteration's parallel pass, so that 100,000 threads make a tiny image take a minute.
pub fn max_threads() -> usize {
    (THREADS_PER_CORE * all_cores()).max(MIN_THREAD_LIMIT)
}

/// `n` threads of `--threads`, or an error above [`max_threads`].
pub fn check_threads(n: u64) -> Result<usize> {
    let max = max_threads();
    if n > max as u64 {
        return Err(Error::usage(format!(
            "--threads: at most {max} threads on this machine ({THREADS_PER_CORE} per logical core, at least {MIN_THREAD_LIMIT}), got {n}"
        )));
    }
    Ok(n as usize)
}

/// Parses `--threads` [default: all cores] (at most [`max_threads`]).
pub fn parse_threads(v: Option<&String>) -> Result<usize> {
    match v {
        None => Ok(all_cores()),
        Some(v) => check_threads(parse_count("--threads", v, 1)?),
    }
}

/// Parses `-i` / `-t` into a budget (time wins when both are given).
pub fn parse_budget(
    iterations: Option<&String>,
    time: Option<&String>,
    default_iterations: u64,
) -> Result<Budget> {
    let its = iterations.map(|v| parse_count("-i", v, 1)).transpose()?;
    let t = time
        .map(|v| parse_float("-t", v, 0.0, 1e9, true))
        .transpose()?;
    Ok(parse_budget_typed(its, t, default_iterations))
}

/// The budget of `-i` / `-t` values (time wins when both are given).
pub fn parse_budget_typed(
    iterations: Option<u64>,
    time: Option<f64>,
    default_iterations: u64,
) -> Budget {
    match (time, iterations) {
        (Some(t), _) => Budget::Time(t),
        (None, Some(n)) => Budget::Iterations(n),
        (None, None) => Budget::Iterations(default_iterations),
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
