//! Operations on [`LANES`] floats at once, the kernels of the packet tests: [`Portable`]
//! defines each in scalar code; [`Avx`] computes the same bits with AVX instructions.
//! The packet tests are generic over [`Lanes`], and [`super::Flat`] picks the
//! implementation once a query from the selected instruction set
//! ([`crate::platform::isa`]). The test below ties the two to each other and to the
//! scalar definitions.

use super::LANES;

/// The lane operations of the packet tests. Every implementation gives the bits of the
/// [`Portable`] definitions (NaN lanes included).
pub(super) trait Lanes {
    /// Per lane `(p - o) * inv * scale`, rounded in that order (`scale == 1` exactly:
    /// no multiplication).
    fn scaled_distance(p: &[f32; LANES], o: f32, inv: f32, scale: f32) -> [f32; LANES];
    /// Per lane `if x > y { x } else { y }` (`y` where either is NaN).
    fn larger(x: [f32; LANES], y: [f32; LANES]) -> [f32; LANES];
    /// Per lane `if x < y { x } else { y }` (`y` where either is NaN).
    fn smaller(x: [f32; LANES], y: [f32; LANES]) -> [f32; LANES];
    /// Bit `j` set where `x[j] <= y[j]` (clear where either is NaN).
    fn le_mask(x: [f32; LANES], y: [f32; LANES]) -> u32;
    /// Bit `j` set where `x[j] < y[j]` (clear where either is NaN).
    fn lt_mask(x: [f32; LANES], y: [f32; LANES]) -> u32;
    /// Bit `j` set where `x[j] == y`.
    fn eq_mask(x: [f32; LANES], y: f32) -> u32;
    /// Per lane `if mask[j] has its sign bit set { x[j] } else { y[j] }` (masks are all
    /// bits set or none).
    fn select(mask: &[f32; LANES], x: [f32; LANES], y: [f32; LANES]) -> [f32; LANES];
    /// Per lane `plane[j]` where `t0[j] <= t1[j]` and `0 < plane[j] < t_max`, `+inf`
    /// elsewhere (and where any is NaN).
    fn hits_within(
        t0: [f32; LANES],
        t1: [f32; LANES],
        plane: [f32; LANES],
        t_max: f32,
    ) -> [f32; LANES];

    /// The smallest of the lanes, where none is NaN.
    #[inline(always)]
    fn min_lane(x: [f32; LANES]) -> f32 {
        let h: [f32; LANES] = std::array::from_fn(|j| x[(j + LANES / 2) % LANES]);
        let m = Self::smaller(x, h);
        let q: [f32; LANES] = std::array::from_fn(|j| m[(j + LANES / 4) % LANES]);
        let m = Self::smaller(m, q);
        let e: [f32; LANES] = std::array::from_fn(|j| m[(j + 1) % LANES]);
        Self::smaller(m, e)[0]
    }
}

/// The definitions, in scalar code (which LLVM vectorises for the instruction set the
/// calling copy is compiled for).
pub(super) struct Portable;

impl Lanes for Portable {
    #[inline(always)]
    fn scaled_distance(p: &[f32; LANES], o: f32, inv: f32, scale: f32) -> [f32; LANES] {
        std::array::from_fn(|j| {
            let t = (p[j] - o) * inv;
            if scale == 1.0 {
                t
            } else {
                t * scale
            }
        })
    }

    #[inline(always)]
    fn larger(x: [f32; LANES], y: [f32; LANES]) -> [f32; LANES] {
        std::array::from_fn(|j| if x[j] > y[j] { x[j] } else { y[j] })
    }

    #[inline(always)]
    fn smaller(x: [f32; LANES], y: [f32; LANES]) -> [f32; LANES] {
        std::array::from_fn(|j| if x[j] < y[j] { x[j] } else { y[j] })
    }

    #[inline(always)]
    fn le_mask(x: [f32; LANES], y: [f32; LANES]) -> u32 {
        (0..LANES).fold(0, |m, j| m | u32::from(x[j] <= y[j]) << j)
    }

    #[inline(always)]
    fn lt_mask(x: [f32; LANES], y: [f32; LANES]) -> u32 {
        (0..LANES).fold(0, |m, j| m | u32::from(x[j] < y[j]) << j)
    }

    #[inline(always)]
    fn eq_mask(x: [f32; LANES], y: f32) -> u32 {
        (0..LANES).fold(0, |m, j| m | u32::from(x[j] == y) << j)
    }

    #[inline(always)]
    fn select(mask: &[f32; LANES], x: [f32; LANES], y: [f32; LANES]) -> [f32; LANES] {
        std::array::from_fn(|j| {
            if mask[j].is_sign_negative() {
                x[j]
            } else {
                y[j]
            }
        })
    }

    #[inline(always)]
    fn hits_within(
        t0: [f32; LANES],
        t1: [f32; LANES],
        plane: [f32; LANES],
        t_max: f32,
    ) -> [f32; LANES] {
        std::array::from_fn(|j| {
            let ok = (t0[j] <= t1[j]) & (0.0 < plane[j]) & (plane[j] < t_max);
            if ok {
                plane[j]
            } else {
                f32::INFINITY
            }
        })
    }
}

/// The same operations as AVX instructions (one register of eight floats each).
///
/// Used only where the processor has AVX: [`super::Flat`]'s queries take it where
/// x86-64-v3 is selected ([`crate::platform::isa::has_x86_64_v3`]). Everything here is
/// `#[inline(always)]`, so in the walks' x86-64-v3 copies ([`crate::platform::isa::dispatch`])
/// the intrinsics become single instructions; elsewhere they stay calls, correct but
/// slower.
#[cfg(target_arch = "x86_64")]
pub(super) struct Avx;

#[cfg(target_arch = "x86_64")]
mod avx {
    use super::{Avx, Lanes, LANES};
    use std::arch::x86_64::{
        __m256, _mm256_and_ps, _mm256_blendv_ps, _mm256_cmp_ps, _mm256_max_ps, _mm256_min_ps,
        _mm256_movemask_ps, _mm256_mul_ps, _mm256_set1_ps, _mm256_setzero_ps, _mm256_sub_ps,
        _CMP_EQ_OQ, _CMP_LE_OQ, _CMP_LT_OQ,
    };

    #[inline(always)]
    fn v(a: [f32; LANES]) -> __m256 {
        // SAFETY: both are 32 bytes of plain floats; every bit pattern is valid in either.
        unsafe { std::mem::transmute::<[f32; LANES], __m256>(a) }
    }

    #[inline(always)]
    fn a(v: __m256) -> [f32; LANES] {
        // SAFETY: as in `v`.
        unsafe { std::mem::transmute::<__m256, [f32; LANES]>(v) }
    }

    // SAFETY (every `unsafe` block below): `Avx` is used only in code compiled with AVX
    // and run where the processor has it (see `Avx`).
    impl Lanes for Avx {
        #[inline(always)]
        fn scaled_distance(p: &[f32; LANES], o: f32, inv: f32, scale: f32) -> [f32; LANES] {
            unsafe {
                let t = _mm256_mul_ps(_mm256_sub_ps(v(*p), _mm256_set1_ps(o)), _mm256_set1_ps(inv));
                if scale == 1.0 {
                    a(t)
                } else {
                    a(_mm256_mul_ps(t, _mm256_set1_ps(scale)))
                }
            }
        }

        #[inline(always)]
        fn larger(x: [f32; LANES], y: [f32; LANES]) -> [f32; LANES] {
            // maxps returns its second operand unless the first is greater.
            a(unsafe { _mm256_max_ps(v(x), v(y)) })
        }

        #[inline(always)]
        fn smaller(x: [f32; LANES], y: [f32; LANES]) -> [f32; LANES] {
            a(unsafe { _mm256_min_ps(v(x), v(y)) })
        }

        #[inline(always)]
        fn le_mask(x: [f32; LANES], y: [f32; LANES]) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(v(x), v(y))) as u32 }
        }

        #[inline(always)]
        fn lt_mask(x: [f32; LANES], y: [f32; LANES]) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(v(x), v(y))) as u32 }
        }

        #[inline(always)]
        fn eq_mask(x: [f32; LANES], y: f32) -> u32 {
            unsafe { _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_EQ_OQ>(v(x), v([y; LANES]))) as u32 }
        }

        #[inline(always)]
        fn select(mask: &[f32; LANES], x: [f32; LANES], y: [f32; LANES]) -> [f32; LANES] {
            a(unsafe { _mm256_blendv_ps(v(y), v(x), v(*mask)) })
        }

        #[inline(always)]
        fn hits_within(
            t0: [f32; LANES],
            t1: [f32; LANES],
            plane: [f32; LANES],
            t_max: f32,
        ) -> [f32; LANES] {
            unsafe {
                let p = v(plane);
                let ok = _mm256_and_ps(
                    _mm256_and_ps(
                        _mm256_cmp_ps::<_CMP_LE_OQ>(v(t0), v(t1)),
                        _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_setzero_ps(), p),
                    ),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(p, _mm256_set1_ps(t_max)),
                );
                a(_mm256_blendv_ps(_mm256_set1_ps(f32::INFINITY), p, ok))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;

    /// Random lanes, a third of them special values (signed zeros, infinities, NaN).
    fn value(rng: &mut Rng) -> f32 {
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        let u = rng.next_f32();
        if u < 0.3 {
            special[(rng.next_f32() * special.len() as f32) as usize % special.len()]
        } else {
            (u - 0.65) * 8.0
        }
    }

    fn same(a: f32, b: f32) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    /// Every operation of `L` against its documented scalar meaning, lane by lane.
    fn check_definitions<L: Lanes>() {
        let mut rng = Rng::new(23, 0, 0);
        for _ in 0..20_000 {
            let x: [f32; LANES] = std::array::from_fn(|_| value(&mut rng));
            let y: [f32; LANES] = std::array::from_fn(|_| value(&mut rng));
            let (o, inv, scale) = (value(&mut rng), value(&mut rng), 1.0 + rng.next_f32());
            let (big, small) = (L::larger(x, y), L::smaller(x, y));
            let le = L::le_mask(x, y);
            let lt = L::lt_mask(x, y);
            let eq = L::eq_mask(x, y[0]);
            let mask: [f32; LANES] = std::array::from_fn(|j| {
                f32::from_bits(if le >> j & 1 == 1 { u32::MAX } else { 0 })
            });
            let sel = L::select(&mask, x, y);
            let z: [f32; LANES] = std::array::from_fn(|_| value(&mut rng));
            let within = L::hits_within(x, y, z, o);
            for j in 0..LANES {
                assert!(
                    same(big[j], if x[j] > y[j] { x[j] } else { y[j] }),
                    "{x:?} {y:?}"
                );
                assert!(
                    same(small[j], if x[j] < y[j] { x[j] } else { y[j] }),
                    "{x:?} {y:?}"
                );
                assert_eq!(le >> j & 1 == 1, x[j] <= y[j], "{x:?} {y:?}");
                assert_eq!(lt >> j & 1 == 1, x[j] < y[j], "{x:?} {y:?}");
                let want = if x[j] <= y[j] { x[j] } else { y[j] };
                assert!(same(sel[j], want), "{x:?} {y:?}");
                let ok = x[j] <= y[j] && 0.0 < z[j] && z[j] < o;
                let want = if ok { z[j] } else { f32::INFINITY };
                assert!(same(within[j], want), "{x:?} {y:?} {z:?} {o}");
                assert_eq!(eq >> j & 1 == 1, x[j] == y[0], "{x:?} {y:?}");
                for sc in [1.0, scale] {
                    let d = L::scaled_distance(&x, o, inv, sc)[j];
                    let want = if sc == 1.0 {
                        (x[j] - o) * inv
                    } else {
                        (x[j] - o) * inv * sc
                    };
                    assert!(same(d, want), "{x:?} {o} {inv} {sc}");
                }
            }
            if x.iter().all(|v| !v.is_nan()) {
                let m = x
                    .iter()
                    .copied()
                    .fold(f32::INFINITY, |a, b| if b < a { b } else { a });
                assert_eq!(L::min_lane(x), m, "{x:?}");
            }
        }
    }

    #[test]
    fn portable_lanes_match_their_scalar_definitions() {
        check_definitions::<Portable>();
    }

    /// The AVX twin against the same definitions (so against [`Portable`]), where the
    /// processor has AVX; compiled with AVX enabled, as the queries use it.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_lanes_match_their_scalar_definitions() {
        #[target_feature(enable = "avx")]
        unsafe fn check() {
            check_definitions::<Avx>();
        }
        if !std::arch::is_x86_feature_detected!("avx") {
            eprintln!("skipping: this processor has no AVX");
            return;
        }
        // SAFETY: the processor has AVX (checked above).
        unsafe { check() };
    }
}
