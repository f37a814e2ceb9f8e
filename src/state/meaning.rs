//! The checks of a state's meaning, beyond its integrity: sums that a render can have
//! made. A file whose checksum matches may still have been written by hand; what it
//! holds reaches an image only when:
//! - the header's resolution is the fingerprint's;
//! - the radiance sums are not negative (unless the fingerprint's reconstruction filter
//!   has negative lobes, whose weights make negative estimates valid), the sums of squares
//!   never are, and the two agree ((sum x)^2 <= n sum x^2, as for any n values);
//! - every channel's mean over the iterations is within f32, the precision of the images
//!   made from it (the squares' mean within the square of f32's largest value), and the
//!   sample counts are between 0 and the iterations;
//! - a state of no iteration holds no sums.

use crate::film::{Accumulator, RADIANCE, RADIANCE_SQUARED};

pub use super::fingerprint::{FILTER_SIGNED, FILTER_WEIGHTS};
use super::Fingerprint;

/// The channel of per-pixel sample counts (summed, not averaged: [`crate::aov`]).
const SAMPLES: &str = "aov.samples";

/// Relative slack of the test (sum x)^2 <= n sum x^2, for the rounding of the test itself.
const CAUCHY_SCHWARZ_SLACK: f64 = 1e-9;

/// `Ok` when the fingerprint's resolution is `width` x `height`.
pub fn check_resolution(fp: &Fingerprint, width: u64, height: u64) -> Result<(), String> {
    let header = format!("{width}x{height}");
    match fp.get("resolution") {
        Some(r) if r == header => Ok(()),
        Some(r) => Err(format!(
            "the header says {width} x {height} pixels, the fingerprint's resolution is '{}'",
            crate::error::quote(r)
        )),
        None => Err("the fingerprint has no resolution".into()),
    }
}

/// `Ok` when the sums of `acc` are sums a render of the fingerprint `fp` can make (see
/// the module docs); the error names the channel and the pixel.
pub fn check_sums(acc: &Accumulator, fp: &Fingerprint) -> Result<(), String> {
    let n = acc.iterations();
    let channels = acc.channels();
    if n == 0 {
        if let Some(c) = channels
            .iter()
            .find(|c| c.data.iter().any(|s| s.value() != 0.0))
        {
            return Err(format!(
                "channel {}: non-zero sums in a state of no iteration",
                c.name
            ));
        }
        return Ok(());
    }
    let nf = n as f64;
    let max = f64::from(f32::MAX);
    let signed = fp.get(FILTER_WEIGHTS) == Some(FILTER_SIGNED);
    for c in channels {
        let pixel = |i: usize| i / c.components.max(1);
        let (limit, what) = match c.name.as_str() {
            RADIANCE_SQUARED => (max * max, "the square of f32's largest value"),
            _ => (max, "f32's largest value"),
        };
        for (i, s) in c.data.iter().enumerate() {
            let v = s.value();
            if c.name == SAMPLES {
                if !(0.0..=nf).contains(&v) {
                    return Err(format!(
                        "channel {}: pixel {} counts {v:e} samples in {n} iterations",
                        c.name,
                        pixel(i)
                    ));
                }
                continue;
            }
            if (v / nf).abs() > limit {
                return Err(format!(
                    "channel {}: the mean of pixel {} ({:e}) is beyond {what}",
                    c.name,
                    pixel(i),
                    v / nf
                ));
            }
            let must_be_positive = c.name == RADIANCE_SQUARED || (c.name == RADIANCE && !signed);
            if must_be_positive && v < 0.0 {
                return Err(format!(
                    "channel {}: the sum of pixel {} is negative ({v:e})",
                    c.name,
                    pixel(i)
                ));
            }
        }
    }
    // Sums of values and of their squares: (sum x)^2 <= n sum x^2 for any values.
    if let (Some(sum), Some(sq)) = (acc.channel(RADIANCE), acc.channel(RADIANCE_SQUARED)) {
        for (i, (s, q)) in sum.data.iter().zip(&sq.data).enumerate() {
            let (s, q) = (s.value(), q.value());
            if s * s > nf * q * (1.0 + CAUCHY_SCHWARZ_SLACK) {
                return Err(format!(
                    "channel {RADIANCE}: the sum of pixel {} ({s:e}) does not fit its sum of squares ({q:e}) over {n} iterations",
                    i / 3
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::Sum;
    use crate::math::Rgb;

    fn fp(extra: &str) -> Fingerprint {
        Fingerprint::from_text(&format!("resolution=2x1\n{extra}")).unwrap()
    }

    fn acc(values: &[f32]) -> Accumulator {
        let mut a = Accumulator::new(2, 1);
        for &v in values {
            a.add_iteration(&[Rgb::splat(v), Rgb::splat(0.5)]);
        }
        a
    }

    /// Sets pixel 0's first component of `channel` to `v`.
    fn with(mut a: Accumulator, channel: &str, v: f64) -> Accumulator {
        a.channel_mut(channel).unwrap().data[0] = Sum { hi: v, lo: 0.0 };
        a
    }

    #[test]
    fn sums_a_render_makes_pass_and_others_are_named() {
        let plain = fp("");
        assert!(check_sums(&acc(&[1.0, 3.0, f32::MAX]), &plain).is_ok());
        assert!(check_sums(&Accumulator::new(2, 1), &plain).is_ok());
        let e = check_sums(&with(acc(&[1.0]), RADIANCE, -6.6), &plain).unwrap_err();
        assert!(e.contains("negative") && e.contains("radiance"), "{e}");
        let e = check_sums(&with(acc(&[1.0, 1.0]), RADIANCE, 1e39), &plain).unwrap_err();
        assert!(e.contains("beyond f32"), "{e}");
        let e = check_sums(&with(acc(&[1.0]), RADIANCE_SQUARED, -1.0), &plain).unwrap_err();
        assert!(e.contains("radiance_sq") && e.contains("negative"), "{e}");
        let e = check_sums(&with(acc(&[1.0, 1.0]), RADIANCE, 5.0), &plain).unwrap_err();
        assert!(e.contains("does not fit its sum of squares"), "{e}");
        let e = check_sums(&with(Accumulator::new(2, 1), RADIANCE, 1.0), &plain).unwrap_err();
        assert!(e.contains("no iteration"), "{e}");
        // A signed filter's negative sums are valid; their squares still are not negative.
        let signed = fp(&format!("{FILTER_WEIGHTS}={FILTER_SIGNED}"));
        let mut a = acc(&[-1.0, -2.0]);
        assert!(check_sums(&a, &signed).is_ok());
        assert!(check_sums(&a, &plain).is_err());
        a = with(a, RADIANCE_SQUARED, -1.0);
        assert!(check_sums(&a, &signed).is_err());
        // Sample counts between 0 and the iterations.
        let mut a = acc(&[1.0, 1.0]);
        a.add_channel(SAMPLES, 1);
        a = with(a, SAMPLES, 2.0);
        assert!(check_sums(&a, &plain).is_ok());
        let e = check_sums(&with(a, SAMPLES, 3.0), &plain).unwrap_err();
        assert!(e.contains("samples"), "{e}");
    }

    #[test]
    fn the_resolution_must_be_the_fingerprints() {
        assert!(check_resolution(&fp(""), 2, 1).is_ok());
        let e = check_resolution(&fp(""), 1, 2).unwrap_err();
        assert!(e.contains("1 x 2") && e.contains("2x1"), "{e}");
        let none = Fingerprint::from_text("a=b").unwrap();
        assert!(check_resolution(&none, 2, 1).is_err());
    }
}
