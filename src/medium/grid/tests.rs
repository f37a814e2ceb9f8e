//! Tests of the grid medium: the `.vol` format and its hostile inputs, Mitsuba's lookup
//! and placement, the majorants, and the trackers' expectations against closed forms.

use std::path::PathBuf;
use std::sync::Arc;

use glam::{DMat4, DVec3};

use super::*;
use crate::medium::{Homogeneous, Medium};

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("weld-grid-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A grid in the unit cube of the world (identity `to_world`).
fn unit(grid: GridVolume) -> Volume {
    Volume::placed(Arc::new(grid), DMat4::IDENTITY, false).unwrap()
}

/// Per-channel mean and standard error of samples.
#[derive(Default)]
struct Stats {
    n: f64,
    sum: [f64; 3],
    sq: [f64; 3],
}

impl Stats {
    fn add(&mut self, v: Rgb) {
        self.n += 1.0;
        for c in 0..3 {
            self.sum[c] += v[c] as f64;
            self.sq[c] += (v[c] as f64).powi(2);
        }
    }
    fn mean(&self, c: usize) -> f64 {
        self.sum[c] / self.n
    }
    fn se(&self, c: usize) -> f64 {
        let m = self.mean(c);
        ((self.sq[c] / self.n - m * m).max(0.0) / self.n).sqrt()
    }
    /// Whether every channel's mean is within 5 standard errors (plus a rounding slack)
    /// of `want`; the message says where not.
    fn agrees(&self, want: [f64; 3], what: &str) -> Result<(), String> {
        for (c, w) in want.iter().enumerate() {
            let (m, se) = (self.mean(c), self.se(c));
            if (m - w).abs() > 5.0 * se + 1e-4 {
                return Err(format!("{what} channel {c}: {m} +- {se}, want {w}"));
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// The .vol format

#[test]
fn vol_files_round_trip() {
    let dir = temp_dir("round");
    let mut g = GridVolume::cloud(7);
    g.bbox_min = Vec3::new(-1.0, 0.5, 2.0);
    g.bbox_max = Vec3::new(3.0, 1.5, 2.25);
    let p = dir.join("cloud.vol");
    g.write(&p).unwrap();
    let r = GridVolume::read(&p).unwrap();
    assert_eq!(r.resolution, [7, 7, 7]);
    assert_eq!(r.channels, 1);
    assert_eq!(r.data, g.data);
    assert_eq!((r.bbox_min, r.bbox_max), (g.bbox_min, g.bbox_max));
    assert!(g.data.iter().any(|&v| v > 0.5) && g.data.contains(&0.0));
    let c = GridVolume::from_fn([2, 3, 4], 3, |p| p);
    let r = GridVolume::from_bytes(&c.to_bytes()).unwrap();
    assert_eq!(
        (r.resolution, r.channels, r.data),
        ([2, 3, 4], 3, c.data.clone())
    );
    // x fastest, channels interleaved: voxel (1, 2, 3) holds its centre.
    let i = 3 * ((3 * 3 + 2) * 2 + 1);
    assert_eq!(&c.data[i..i + 3], &[0.75, 2.5 / 3.0, 0.875]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn hostile_vol_headers_are_refused_with_a_reason() {
    let good = GridVolume::from_fn([3, 2, 2], 1, |p| Rgb::splat(p.x)).to_bytes();
    assert!(GridVolume::from_bytes(&good).is_ok());
    let set_int =
        |b: &mut Vec<u8>, at: usize, v: i32| b[at..at + 4].copy_from_slice(&v.to_le_bytes());
    let set_float =
        |b: &mut Vec<u8>, at: usize, v: f32| b[at..at + 4].copy_from_slice(&v.to_le_bytes());
    let mut cases: Vec<(&str, Vec<u8>, &str)> = Vec::new();
    cases.push(("short header", good[..20].to_vec(), "truncated: 20 bytes"));
    cases.push((
        "truncated data",
        good[..good.len() - 4].to_vec(),
        "truncated: the header's 3 x 2 x 2",
    ));
    let mut long = good.clone();
    long.extend_from_slice(&[0; 4]);
    cases.push(("tail", long, "too long"));
    let mut b = good.clone();
    b[0] = b'P';
    cases.push(("magic", b, "not a .vol file (it starts with POL"));
    let mut b = good.clone();
    b[3] = 2;
    cases.push(("version", b, "version 2"));
    let mut b = good.clone();
    set_int(&mut b, 4, 2);
    cases.push(("encoding", b, "encoding 2"));
    let mut b = good.clone();
    set_int(&mut b, 20, 2);
    cases.push(("channels", b, "2 channels"));
    let mut b = good.clone();
    set_int(&mut b, 8, 1 << 20);
    cases.push(("oversize", b, "resolution 1048576 x 2 x 2"));
    let mut b = good.clone();
    set_int(&mut b, 12, 0);
    cases.push(("zero", b, "resolution 3 x 0 x 2"));
    let mut b = good.clone();
    set_int(&mut b, 16, -5);
    cases.push(("negative resolution", b, "resolution 3 x 2 x -5"));
    let mut b = good.clone();
    for at in [8, 12, 16] {
        set_int(&mut b, at, 1 << 14);
    }
    set_int(&mut b, 20, 3);
    cases.push((
        "huge product",
        b,
        "need 52776558133296 bytes, the file has 96",
    ));
    let mut b = good.clone();
    set_float(&mut b, 48 + 4 * 7, f32::NAN);
    cases.push(("NaN", b, "voxel (1, 0, 1) channel 0 is NaN"));
    let mut b = good.clone();
    set_float(&mut b, 48 + 4 * 11, -0.5);
    cases.push(("negative", b, "voxel (2, 1, 1) channel 0 is -0.5"));
    let mut b = good.clone();
    set_float(&mut b, 48, f32::INFINITY);
    cases.push(("infinite", b, "voxel (0, 0, 0) channel 0 is inf"));
    let mut b = good.clone();
    set_float(&mut b, 28, f32::NAN);
    cases.push(("bbox", b, "bounding box"));
    for (what, bytes, want) in &cases {
        let e = GridVolume::from_bytes(bytes).unwrap_err();
        assert!(e.contains(want), "{what}: {e}");
    }
    // Through a file: the message names it.
    let dir = temp_dir("hostile");
    let p = dir.join("bad.vol");
    std::fs::write(&p, &cases[1].1).unwrap();
    let e = GridVolume::read(&p).unwrap_err().to_string();
    assert!(
        e.contains("bad.vol") && e.contains("invalid .vol grid: truncated"),
        "{e}"
    );
    let e = GridVolume::read(&dir.join("missing.vol"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("missing.vol") && e.contains("cannot open"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------------------------------
// Lookup and placement

#[test]
fn trilinear_lookup_places_samples_at_voxel_centres_and_clamps() {
    let g = GridVolume::from_fn([2, 1, 1], 1, |p| {
        Rgb::splat(if p.x < 0.5 { 1.0 } else { 3.0 })
    });
    let at = |x: f32| g.eval_unit(Vec3::new(x, 0.3, 0.9)).x;
    assert_eq!(at(0.25), 1.0);
    assert_eq!(at(0.75), 3.0);
    assert_eq!(at(0.5), 2.0);
    assert_eq!(at(0.375), 1.5);
    assert_eq!(at(0.1), 1.0);
    assert_eq!(at(0.9), 3.0);
    assert_eq!(at(-7.0), 1.0);
    assert_eq!(at(f32::NAN), 1.0);
    // 2 x 2 x 2, v = x + 2 y + 4 z at the voxel indices; 3 channels.
    let g = GridVolume::from_fn([2, 2, 2], 3, |p| {
        let i = (p * 2.0 - 0.5).round();
        let v = i.x + 2.0 * i.y + 4.0 * i.z;
        Rgb::new(v, 2.0 * v, 10.0)
    });
    let v = g.eval_unit(Vec3::new(0.375, 0.625, 0.25));
    // f = u n - 0.5 = (0.25, 0.75, 0): 0.25 + 2 * 0.75 + 0.
    assert!(
        (v - Rgb::new(1.75, 3.5, 10.0)).abs().max_element() < 1e-6,
        "{v}"
    );
    let v = g.eval_unit(Vec3::splat(0.5));
    assert!((v.x - 3.5).abs() < 1e-6, "{v}");
    // One voxel: a constant everywhere.
    let c = GridVolume::constant(Rgb::new(0.1, 0.2, 0.3));
    assert_eq!(
        c.eval_unit(Vec3::new(5.0, -1.0, 0.5)),
        Rgb::new(0.1, 0.2, 0.3)
    );
}

#[test]
fn placement_composes_to_world_and_the_grid_bbox_as_mitsuba() {
    let mut g = GridVolume::from_fn([4, 1, 1], 1, |p| Rgb::splat(p.x));
    g.bbox_min = Vec3::splat(-1.0);
    g.bbox_max = Vec3::splat(1.0);
    let g = Arc::new(g);
    let to_world =
        DMat4::from_translation(DVec3::new(1.0, 2.0, 3.0)) * DMat4::from_scale(DVec3::splat(2.0));
    // Without use_grid_bbox the file's box is ignored: the unit cube goes to [1, 3] x ...
    let v = Volume::placed(g.clone(), to_world, false).unwrap();
    let world = |u: f32| Vec3::new(1.0 + 2.0 * u, 2.5, 3.5);
    assert!((v.eval(world(0.375)).x - 0.375).abs() < 1e-6);
    assert!((v.eval(world(0.625)).x - 0.625).abs() < 1e-6);
    // With it, the box [-1, 1]^3 of local space maps onto the unit cube: world x = 1 + 2
    // local x, local x = 2 u - 1.
    let v = Volume::placed(g.clone(), to_world, true).unwrap();
    let world = |u: f32| Vec3::new(1.0 + 2.0 * (2.0 * u - 1.0), 2.0, 3.0);
    assert!((v.eval(world(0.375)).x - 0.375).abs() < 1e-6);
    let Volume::Grid { to_unit, .. } = &v else {
        panic!()
    };
    // Row-major: the x row is (1/4, 0, 0, -1/4 + 1/2).
    assert_eq!(to_unit[0], [0.25, 0.0, 0.0, 0.25]);
    // The medium's box is the world box of the unit cube.
    let m = GridMedium::new(v, Volume::Constant(Rgb::ONE), 1.0, Phase::Isotropic).unwrap();
    assert!(m.sigma_t(Vec3::new(-0.9, 0.0, 2.0)).x > 0.0);
    assert_eq!(m.sigma_t(Vec3::new(-1.1, 0.0, 2.0)), Rgb::ZERO);
    // Refusals.
    let mut flat = (*g).clone();
    flat.bbox_max.y = -1.0;
    let e = Volume::placed(Arc::new(flat.clone()), DMat4::IDENTITY, true).unwrap_err();
    assert!(e.to_string().contains("use_grid_bbox"), "{e}");
    assert!(Volume::placed(Arc::new(flat), DMat4::IDENTITY, false).is_ok());
    let singular = DMat4::from_scale(DVec3::new(1.0, 0.0, 1.0));
    assert!(Volume::placed(g.clone(), singular, false).is_err());
    let mut projective = DMat4::IDENTITY;
    projective.x_axis.w = 0.5;
    assert!(Volume::placed(g, projective, false).is_err());
}

#[test]
fn bad_media_are_refused() {
    let p = Phase::Isotropic;
    let ok = || unit(GridVolume::cloud(4));
    let c = Volume::Constant;
    assert!(GridMedium::new(ok(), c(Rgb::splat(0.5)), 1.0, p).is_ok());
    let e = GridMedium::new(ok(), c(Rgb::splat(1.5)), 1.0, p).unwrap_err();
    assert!(e.to_string().contains("albedo"), "{e}");
    let e = GridMedium::new(
        ok(),
        unit(GridVolume::from_fn([2, 2, 2], 3, |_| {
            Rgb::new(0.5, 1.01, 0.0)
        })),
        1.0,
        p,
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("albedo: values must lie in [0, 1]"),
        "{e}"
    );
    assert!(GridMedium::new(c(Rgb::splat(-1.0)), c(Rgb::ONE), 1.0, p).is_err());
    assert!(GridMedium::new(ok(), c(Rgb::ONE), f32::NAN, p).is_err());
    assert!(GridMedium::new(ok(), c(Rgb::ONE), -2.0, p).is_err());
    let ten = unit(GridVolume::from_fn([2, 2, 2], 1, |_| Rgb::splat(10.0)));
    let e = GridMedium::new(ten, c(Rgb::ONE), 1e38, p).unwrap_err();
    assert!(e.to_string().contains("overflows"), "{e}");
    assert!(GridMedium::new(ok(), c(Rgb::ONE), 1.0, Phase::HenyeyGreenstein { g: 1.0 }).is_err());
    // A grid built by hand with inconsistent or negative data.
    let mut g = GridVolume::cloud(4);
    g.data.pop();
    assert!(GridMedium::new(unit(g), c(Rgb::ONE), 1.0, p).is_err());
    let mut g = GridVolume::cloud(4);
    g.data[3] = -1.0;
    let e = GridMedium::new(unit(g), c(Rgb::ONE), 1.0, p).unwrap_err();
    assert!(e.to_string().contains("sigma_t: voxel (3, 0, 0)"), "{e}");
}

// ---------------------------------------------------------------------------------------
// Majorants

/// Along random rays through a cloud, the grid majorant's pieces tile the span in order
/// and bound sigma_t at every point of their piece.
#[test]
fn majorant_grid_pieces_tile_the_ray_and_bound_sigma_t() {
    let mut g = GridVolume::cloud(37);
    // A lone spike in a thin region: its cells' bounds must cover its trilinear support.
    g.data[(20 * 37 + 3) * 37 + 33] = 40.0;
    let rot = DMat4::from_rotation_y(0.4) * DMat4::from_translation(DVec3::splat(-0.5));
    let v = Volume::placed(Arc::new(g), rot, false).unwrap();
    let m = GridMedium::new(v, Volume::Constant(Rgb::ONE), 3.0, Phase::Isotropic).unwrap();
    let Field::Grid { to_unit, .. } = &m.sigma_t else {
        panic!()
    };
    let grid = m.grid.clone().unwrap();
    let mut rng = Rng::new(7, 0, 0);
    let mut checked = 0;
    for _ in 0..3000 {
        let o = (rng.next_vec3() - 0.5) * 3.0;
        let d = (rng.next_vec3() - 0.5).normalize();
        let (ou, du) = (to_unit.transform_point3(o), to_unit.transform_vector3(d));
        let Some((ta, tb)) = majorant::clip(ou, du, Vec3::ZERO, Vec3::ONE, 0.0, 10.0) else {
            continue;
        };
        let mut t = ta;
        grid.walk(ou, du, ta, tb, |a, b, mu| {
            assert!((a - t).abs() < 1e-5 && b > a, "{a} {b} after {t}");
            t = b;
            for k in 0..8 {
                let s = a + (b - a) * (k as f32 + 0.5) / 8.0;
                let sigma = m.sigma_t(o + d * s);
                assert!(sigma.max_element() <= mu * (1.0 + 1e-5), "{sigma} > {mu}");
                checked += 1;
            }
            true
        });
        assert!((t - tb).abs() < 1e-4, "{t} {tb}");
    }
    assert!(checked > 10_000, "{checked}");
    assert!(m.global >= 40.0 * 3.0);
}

/// Hostile majorants cannot hang a call: it stops after MAX_STEPS, with finite results.
#[test]
fn step_cap_bounds_the_work() {
    let g = GridVolume::from_fn([4, 4, 4], 1, |p| {
        Rgb::splat(if p.x < 0.25 { 1.0 } else { 0.0 })
    });
    let m = GridMedium::new(
        unit(g),
        Volume::Constant(Rgb::splat(0.5)),
        3e37,
        Phase::Isotropic,
    )
    .unwrap()
    .with_majorant(MajorantKind::Global);
    let mut rng = Rng::new(1, 1, 1);
    let start = std::time::Instant::now();
    let (o, d) = (Vec3::new(-1.0, 0.5, 0.5), Vec3::X);
    let tr = m.transmittance(o, d, 3.0, &mut rng);
    assert!(tr.is_finite(), "{tr}");
    let mut steps = 0;
    let end = m.track(o, d, 3.0, &mut rng, |_, _, _| {
        steps += 1;
        true
    });
    assert_eq!((end, steps), (tracking::Track::Capped, MAX_STEPS));
    let f = m.sample_flight(o + Vec3::X * 1.6, -d, 3.0, &mut rng);
    assert!(f.weight.is_finite());
    assert!(start.elapsed().as_secs() < 5);
    // NaN rays give finite answers.
    let m = GridMedium::new(
        unit(GridVolume::cloud(8)),
        Volume::Constant(Rgb::ONE),
        5.0,
        Phase::Isotropic,
    )
    .unwrap();
    let nan = Vec3::splat(f32::NAN);
    assert!(m.transmittance(nan, d, 1.0, &mut rng).is_finite());
    assert!(m.sample_flight(o, nan, 3.0, &mut rng).weight.is_finite());
}

// ---------------------------------------------------------------------------------------
// Tracking against closed forms

/// What a flight sampler's weights integrate to along one ray: E[weight sigma_s] and
/// E[weight sigma_s t] over scattering flights, E[weight] over passes.
fn flight_moments(
    n: usize,
    seed: u64,
    mut flight: impl FnMut(&mut Rng) -> Flight,
) -> (Stats, Stats, Stats) {
    let (mut scat, mut scat_t, mut pass) = (Stats::default(), Stats::default(), Stats::default());
    let mut rng = Rng::new(seed, 0, 0);
    for _ in 0..n {
        let f = flight(&mut rng);
        assert!(
            f.weight.is_finite() && f.weight.min_element() >= 0.0,
            "{:?}",
            f
        );
        let (s, p) = match f.scatter {
            Some(mp) => (f.weight * mp.sigma_s, Rgb::ZERO),
            None => (Rgb::ZERO, f.weight),
        };
        scat.add(s);
        scat_t.add(s * if f.scatter.is_some() { f.t } else { 0.0 });
        pass.add(p);
    }
    (scat, scat_t, pass)
}

/// A medium along a ray, in closed form: sigma_t(t) per channel and the albedo.
struct Analytic {
    sigma: Box<dyn Fn(f64) -> [f64; 3]>,
    albedo: [f64; 3],
    t_max: f64,
}

impl Analytic {
    /// (T(t_max), int_0^t_max T sigma_s dt, int_0^t_max T sigma_s t dt) by the midpoint
    /// rule on a fine grid.
    fn moments(&self) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let steps = 40_000;
        let dt = self.t_max / steps as f64;
        let (mut tau, mut s1, mut st) = ([0f64; 3], [0f64; 3], [0f64; 3]);
        for i in 0..steps {
            let t = (i as f64 + 0.5) * dt;
            let sigma = (self.sigma)(t);
            for c in 0..3 {
                let tr = (-(tau[c] + 0.5 * sigma[c] * dt)).exp();
                s1[c] += tr * sigma[c] * self.albedo[c] * dt;
                st[c] += tr * sigma[c] * self.albedo[c] * t * dt;
                tau[c] += sigma[c] * dt;
            }
        }
        (tau.map(|x| (-x).exp()), s1, st)
    }

    fn check(&self, (scat, scat_t, pass): &(Stats, Stats, Stats)) -> Result<(), String> {
        let (tr, s1, st) = self.moments();
        pass.agrees(tr, "pass weight")?;
        scat.agrees(s1, "weight sigma_s")?;
        scat_t.agrees(st, "weight sigma_s t")
    }
}

/// A chromatic ramp along x: channel c is a_c + b_c x at the voxel centres, so the
/// lookup is linear between the outer centres and constant beyond (clamped).
const RAMP_A: [f32; 3] = [0.4, 1.0, 0.1];
const RAMP_B: [f32; 3] = [2.0, 0.5, 5.0];
const RAMP_N: u32 = 8;

fn ramp_medium(albedo: Rgb) -> GridMedium {
    let g = GridVolume::from_fn([RAMP_N, 3, 2], 3, |p| {
        Rgb::from_array(std::array::from_fn(|c| RAMP_A[c] + RAMP_B[c] * p.x))
    });
    GridMedium::new(unit(g), Volume::Constant(albedo), 1.5, Phase::Isotropic).unwrap()
}

/// sigma_t of [`ramp_medium`] along the ray from x = -0.3 along +x.
fn ramp_analytic(albedo: Rgb, t_max: f64) -> Analytic {
    let h = 0.5 / RAMP_N as f64;
    Analytic {
        sigma: Box::new(move |t| {
            let x = t - 0.3;
            if !(0.0..=1.0).contains(&x) {
                return [0.0; 3];
            }
            let u = x.clamp(h, 1.0 - h);
            std::array::from_fn(|c| 1.5 * (RAMP_A[c] as f64 + RAMP_B[c] as f64 * u))
        }),
        albedo: albedo.to_array().map(|a| a as f64),
        t_max,
    }
}

const RAMP_ORIGIN: Vec3 = Vec3::new(-0.3, 0.4, 0.7);

#[test]
fn ratio_tracking_matches_the_ramps_optical_depth() {
    for kind in [MajorantKind::Global, MajorantKind::Grid] {
        let m = ramp_medium(Rgb::splat(0.5)).with_majorant(kind);
        for t_max in [0.2f32, 0.75, 1.1, 5.0] {
            let mut rng = Rng::new(3, t_max.to_bits() as u64, 0);
            let mut s = Stats::default();
            for _ in 0..100_000 {
                let tr = m.transmittance(RAMP_ORIGIN, Vec3::X, t_max, &mut rng);
                assert!(tr.is_finite() && tr.min_element() >= 0.0);
                s.add(tr);
            }
            let (want, _, _) = ramp_analytic(Rgb::ONE, t_max as f64).moments();
            s.agrees(want, &format!("{kind:?} T({t_max})")).unwrap();
            if t_max == 0.2 {
                // Before the box: exactly 1.
                assert_eq!((s.mean(0), s.se(0)), (1.0, 0.0));
            }
        }
    }
}

#[test]
fn spectral_tracking_integrates_like_the_closed_form() {
    let albedo = Rgb::new(0.9, 0.5, 0.2);
    for kind in [MajorantKind::Global, MajorantKind::Grid] {
        let m = ramp_medium(albedo).with_majorant(kind);
        for t_max in [0.9f32, 1.6] {
            let got = flight_moments(200_000, 5, |rng| {
                m.sample_flight(RAMP_ORIGIN, Vec3::X, t_max, rng)
            });
            ramp_analytic(albedo, t_max as f64)
                .check(&got)
                .unwrap_or_else(|e| panic!("{kind:?} t_max {t_max}: {e}"));
        }
        // Scatter points carry the local coefficients and the albedo's roulette.
        let mut rng = Rng::new(9, 9, 9);
        let f = (0..100)
            .map(|_| m.sample_flight(RAMP_ORIGIN, Vec3::X, 1.6, &mut rng))
            .find(|f| f.scatter.is_some())
            .unwrap();
        let p = f.scatter.unwrap();
        let x = RAMP_ORIGIN + Vec3::X * f.t;
        assert!((p.sigma_s - albedo * m.sigma_t(x)).abs().max_element() < 1e-5);
        assert_eq!(p.continuation, 0.9);
    }
}

/// The test above can fail: spectral tracking with the null weight left without its
/// 1 / (1 - P_r) (a plausible slip) does not integrate to the closed form.
#[test]
fn a_wrong_null_weight_fails_the_flight_check() {
    let albedo = Rgb::new(0.9, 0.5, 0.2);
    let m = ramp_medium(albedo).with_majorant(MajorantKind::Global);
    let wrong = |rng: &mut Rng| {
        let (mut w, mut hit) = (Rgb::ONE, None);
        m.track(RAMP_ORIGIN, Vec3::X, 1.6, rng, |t, mu, rng| {
            let sigma = m.sigma_t(RAMP_ORIGIN + Vec3::X * t);
            let avg = sigma.element_sum() / 3.0;
            if rng.next_f32() < avg / mu {
                hit = Some((t, sigma, avg));
                return false;
            }
            w *= (Rgb::splat(mu) - sigma) / mu;
            true
        });
        match hit {
            Some((t, sigma, avg)) => Flight::scatter(t, w / avg, albedo * sigma, 0.9),
            None => Flight::pass(1.6, w),
        }
    };
    let got = flight_moments(200_000, 5, wrong);
    let e = ramp_analytic(albedo, 1.6).check(&got).unwrap_err();
    println!("the wrong null weight is caught: {e}");
}

/// A grid of constant value behaves as the homogeneous medium inside its box
/// (Beer-Lambert), and a constant sigma_t is sampled in closed form.
#[test]
fn constant_grids_match_the_homogeneous_medium() {
    let sigma = Rgb::new(0.5, 1.0, 2.0);
    let albedo = Rgb::new(0.9, 0.5, 0.2);
    let g = GridVolume::from_fn([3, 4, 5], 3, |_| sigma);
    let m = GridMedium::new(unit(g), Volume::Constant(albedo), 1.0, Phase::Isotropic).unwrap();
    let h = Medium::Homogeneous(Homogeneous::new(sigma, albedo, Phase::Isotropic).unwrap());
    // From inside the box (x = 0.2) to x = 1.0: 0.8 in the medium, then vacuum.
    let o = Vec3::new(0.2, 0.5, 0.5);
    let mut s = Stats::default();
    let mut rng = Rng::new(11, 0, 0);
    for _ in 0..100_000 {
        s.add(m.transmittance(o, Vec3::X, 1.3, &mut rng));
    }
    let want = (-sigma * 0.8).exp();
    s.agrees(want.to_array().map(|v| v as f64), "T").unwrap();
    // Grid flights have the homogeneous flights' expectations (up to the box's end).
    let grid = flight_moments(200_000, 13, |rng| m.sample_flight(o, Vec3::X, 0.8, rng));
    let homo = flight_moments(200_000, 17, |rng| h.sample_flight(o, Vec3::X, 0.8, rng));
    let analytic = Analytic {
        sigma: Box::new(move |_| sigma.to_array().map(|v| v as f64)),
        albedo: albedo.to_array().map(|v| v as f64),
        t_max: 0.8,
    };
    analytic.check(&grid).unwrap();
    analytic.check(&homo).unwrap();
    assert_eq!(m.mis_sigma(), sigma);
    // A constant sigma_t with a grid albedo: exact transmittance, closed-form sampling.
    let a = GridVolume::from_fn([4, 1, 1], 1, |p| Rgb::splat(p.x));
    let m = GridMedium::new(Volume::Constant(sigma), unit(a), 2.0, Phase::Isotropic).unwrap();
    let mut rng = Rng::new(1, 2, 3);
    let tr = m.transmittance(Vec3::ZERO, Vec3::X, 0.7, &mut rng);
    assert!((tr - (-sigma * 1.4).exp()).abs().max_element() < 1e-6);
    assert_eq!(
        m.transmittance(Vec3::ZERO, Vec3::X, f32::INFINITY, &mut rng),
        Rgb::ZERO
    );
    let along = Analytic {
        sigma: Box::new(move |_| (sigma * 2.0).to_array().map(|v| v as f64)),
        albedo: [0.0; 3],
        t_max: 0.9,
    };
    let got = flight_moments(200_000, 19, |rng| {
        m.sample_flight(Vec3::ZERO, Vec3::X, 0.9, rng)
    });
    // The albedo varies: check the pass weights (T / p_pass) against Beer-Lambert.
    let (tr, _, _) = along.moments();
    got.2.agrees(tr, "pass").unwrap();
    assert_eq!(m.mis_sigma(), sigma * 2.0);
}

#[test]
fn media_that_cannot_scatter_pass_with_the_transmittance() {
    let zero_albedo = GridMedium::new(
        unit(GridVolume::cloud(8)),
        Volume::Constant(Rgb::ZERO),
        4.0,
        Phase::Isotropic,
    )
    .unwrap();
    let empty = GridMedium::new(
        unit(GridVolume::from_fn([2, 2, 2], 1, |_| Rgb::ZERO)),
        Volume::Constant(Rgb::ONE),
        4.0,
        Phase::Isotropic,
    )
    .unwrap();
    let mut rng = Rng::new(4, 4, 4);
    for m in [&zero_albedo, &empty] {
        assert!(!m.scatters());
        assert_eq!(m.mis_sigma(), Rgb::ZERO);
        let f = m.sample_flight(Vec3::new(-1.0, 0.5, 0.5), Vec3::X, 3.0, &mut rng);
        assert!(f.scatter.is_none() && f.t == 3.0);
    }
    assert_eq!(
        empty
            .sample_flight(Vec3::new(-1.0, 0.5, 0.5), Vec3::X, 3.0, &mut rng)
            .weight,
        Rgb::ONE
    );
    // The MIS extinction is the voxels' mean times the scale.
    let g = GridVolume::from_fn([2, 1, 1], 1, |p| {
        Rgb::splat(if p.x < 0.5 { 1.0 } else { 2.0 })
    });
    let m = GridMedium::new(unit(g), Volume::Constant(Rgb::ONE), 3.0, Phase::Isotropic).unwrap();
    assert_eq!(m.mis_sigma(), Rgb::splat(4.5));
}

/// The two majorants give the same expectations on a cloud, and (printed, not asserted)
/// the time each takes on a sparse one.
#[test]
fn global_and_grid_majorants_agree_and_their_cost() {
    // Rotated, with non-zero faces: the corners of its world box outside the grid's cube
    // hold the clamped edge values (the global bound's pieces of the grid walk).
    let mut g = GridVolume::cloud(48);
    g.data.iter_mut().for_each(|v| *v += 0.3);
    let c = DVec3::splat(0.5);
    let to_world =
        DMat4::from_translation(c) * DMat4::from_rotation_y(0.5) * DMat4::from_translation(-c);
    let v = Volume::placed(Arc::new(g), to_world, false).unwrap();
    let albedo = Rgb::new(0.95, 0.8, 0.6);
    let base = GridMedium::new(v, Volume::Constant(albedo), 20.0, Phase::Isotropic).unwrap();
    let rays: Vec<(Vec3, Vec3)> = {
        let mut rng = Rng::new(21, 0, 0);
        (0..6)
            .map(|_| {
                let o = Vec3::new(-0.5, 0.2, 0.2) + rng.next_vec3() * Vec3::new(0.0, 0.6, 0.6);
                let target = Vec3::new(1.5, 0.2, 0.2) + rng.next_vec3() * Vec3::new(0.0, 0.6, 0.6);
                (o, (target - o).normalize())
            })
            .collect()
    };
    for (i, &(o, d)) in rays.iter().enumerate() {
        let mut got = Vec::new();
        for kind in [MajorantKind::Global, MajorantKind::Grid] {
            let m = base.clone().with_majorant(kind);
            let mut t = Stats::default();
            let mut rng = Rng::new(23, i as u64, kind as u64);
            for _ in 0..40_000 {
                t.add(m.transmittance(o, d, 2.5, &mut rng));
            }
            let f = flight_moments(40_000, 29 + kind as u64, |rng| {
                m.sample_flight(o, d, 2.5, rng)
            });
            got.push((t, f));
        }
        let (a, b) = (&got[0], &got[1]);
        for c in 0..3 {
            let pairs = [
                (&a.0, &b.0),
                (&a.1 .0, &b.1 .0),
                (&a.1 .1, &b.1 .1),
                (&a.1 .2, &b.1 .2),
            ];
            for (k, (x, y)) in pairs.into_iter().enumerate() {
                let se = (x.se(c).powi(2) + y.se(c).powi(2)).sqrt();
                let diff = (x.mean(c) - y.mean(c)).abs();
                assert!(
                    diff <= 5.0 * se + 1e-4,
                    "ray {i} moment {k} channel {c}: {} vs {}",
                    x.mean(c),
                    y.mean(c)
                );
            }
        }
    }
    // Timing on a sparse cloud (a small dense core in a large box).
    let sparse = GridVolume::from_fn([64, 64, 64], 1, |p| {
        let r2 = (p - Vec3::new(0.3, 0.6, 0.5)).length_squared();
        Rgb::splat((1.0 - r2 / 0.01).max(0.0) * 30.0 + 0.01)
    });
    let base = GridMedium::new(
        unit(sparse),
        Volume::Constant(albedo),
        4.0,
        Phase::Isotropic,
    )
    .unwrap();
    for kind in [MajorantKind::Global, MajorantKind::Grid] {
        let m = base.clone().with_majorant(kind);
        let mut rng = Rng::new(31, 0, 0);
        let start = std::time::Instant::now();
        let mut acc = 0.0;
        let n = 20_000;
        for _ in 0..n {
            let o = Vec3::new(-0.1, rng.next_f32(), rng.next_f32());
            acc += m.transmittance(o, Vec3::X, 2.0, &mut rng).x;
            acc += m.sample_flight(o, Vec3::X, 2.0, &mut rng).weight.x;
        }
        println!(
            "sparse cloud, {kind:?} majorant: {:.2} us per transmittance + flight ({acc:.1})",
            start.elapsed().as_secs_f64() * 1e6 / n as f64
        );
    }
}
