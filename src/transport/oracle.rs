//! The brute-force MIS oracle (tests only).
//!
//! For full paths produced by the real walks (recorded through the [`Observer`] sink),
//! the oracle computes the pdf of *every* technique that could have produced the path
//! explicitly, Veach style [tech. rep. (10), (12)], from the recorded vertices:
//! `p_VC,j = prod_{i<j} pl[i] * prod_{i>=j} pc[i]` and
//! `p_VM,j = prod_{i<=j-1} pl[i] * prod_{i>=j-1} pc[i] * pi r^2`, where `pl[i]` (`pc[i]`)
//! is the area density with which a light (camera) walk generates vertex x_i. The light
//! emission pdfs, lobe selection and Russian roulette are re-derived here from the spec,
//! independently of the renderer; only the non-delta BSDF pdfs (checked separately by
//! chi-square tests) are shared.
//!
//! It checks, for the VC-only (bpt), VM-only (bpm) and full (vcm) technique sets:
//! (a) the recursive weight the renderer used equals the explicit one, and
//! (b) re-running the renderer's recursive weight functions for every technique of the
//!     path gives the explicit weights, which sum to one.
//!
//! A merged path's two merged vertices are one vertex of the explicit path, with the
//! light walk arriving at the light vertex and the camera walk at the camera vertex, and
//! the camera vertex's BSDF scattering between the two [tech. rep. 4.3, Figure 3].

use std::sync::Mutex;

use crate::bsdf::{
    fresnel_conductor, fresnel_dielectric, Bsdf, Material, MicrofacetKind, Transport,
};
use crate::camera::{Camera, Projection};
use crate::light::Light;
use crate::math::{luminance, max_channel, Frame, Rgb, Vec3, EPS_COSINE};
use crate::scene::{CameraSettings, Scene, SceneSpec};
use crate::transport::mis::{self, MisFactors, SubPathMis};
use crate::transport::observer::{Contribution, Observer, PathVertex, Technique, VertexKind};
use crate::transport::techniques::{EmitterHit, Techniques};
use crate::transport::vcm::{self, Iteration};
use crate::transport::{Algorithm, Settings};

/// An owned copy of a contribution with its path.
#[derive(Clone, Debug)]
struct Record {
    technique: Technique,
    s: u32,
    t: u32,
    weight: f32,
    light_path: Vec<PathVertex>,
    camera_path: Vec<PathVertex>,
}

/// Keeps the first `cap` records per (technique, path length).
struct Recorder {
    cap: usize,
    records: Mutex<Vec<Record>>,
    counts: Mutex<std::collections::HashMap<(Technique, u32), usize>>,
}

impl Observer for Recorder {
    const RECORD_PATHS: bool = true;

    fn contribution(&self, c: &Contribution) {
        let k = c.s + c.t - if c.technique.is_merge() { 2 } else { 1 };
        let mut counts = self.counts.lock().unwrap();
        let n = counts.entry((c.technique, k)).or_insert(0);
        if *n >= self.cap {
            return;
        }
        *n += 1;
        self.records.lock().unwrap().push(Record {
            technique: c.technique,
            s: c.s,
            t: c.t,
            weight: c.weight,
            light_path: c.light_path.to_vec(),
            camera_path: c.camera_path.to_vec(),
        });
    }
}

/// A vertex of the explicit full path.
#[derive(Clone, Copy, Debug)]
struct Ov {
    kind: VertexKind,
    position: Vec3,
    /// Normal seen by the walk arriving from the light side (lower index) and from the
    /// camera side; they differ only at a merged vertex.
    n_l: Vec3,
    n_c: Vec3,
    /// Scattering here is through a delta lobe.
    delta: bool,
    /// Material (and normal) whose BSDF scatters here.
    material: Option<u32>,
    n_scatter: Vec3,
}

/// Geometry of the segment from x_i to x_{i+1}: unit direction from x_i to x_{i+1} and
/// distance (infinite at lights at infinity).
#[derive(Clone, Copy, Debug)]
struct Seg {
    dir: Vec3,
    dist: f32,
}

/// A full path x_0 (light) .. x_k (camera).
struct FullPath {
    v: Vec<Ov>,
    seg: Vec<Seg>,
}

fn ov(p: &PathVertex) -> Ov {
    let material = match p.kind {
        VertexKind::Surface { material } => Some(material),
        _ => None,
    };
    Ov {
        kind: p.kind,
        position: p.position,
        n_l: p.normal,
        n_c: p.normal,
        delta: p.delta,
        material,
        n_scatter: p.normal,
    }
}

/// Segment between two recorded vertices, from positions (or, for vertices at infinity,
/// the recorded direction).
fn seg_between(scene: &Scene, a: &PathVertex, b: &PathVertex) -> Seg {
    let at_infinity = |p: &PathVertex| matches!(p.kind, VertexKind::Light { light } if !scene.lights[light as usize].is_finite());
    if at_infinity(a) {
        return Seg {
            dir: a.dir,
            dist: f32::INFINITY,
        };
    }
    if at_infinity(b) {
        return Seg {
            dir: -b.dir,
            dist: f32::INFINITY,
        };
    }
    if a.kind == VertexKind::Camera && scene.camera.projection == Projection::Orthographic {
        return Seg {
            dir: scene.camera.forward,
            dist: (b.position - a.position).dot(scene.camera.forward),
        };
    }
    if b.kind == VertexKind::Camera && scene.camera.projection == Projection::Orthographic {
        return Seg {
            dir: -scene.camera.forward,
            dist: (a.position - b.position).dot(scene.camera.forward),
        };
    }
    let d = b.position - a.position;
    let dist = d.length();
    Seg {
        dir: d / dist,
        dist,
    }
}

/// Builds the explicit full path of a record.
fn full_path(scene: &Scene, r: &Record) -> FullPath {
    let mut v: Vec<Ov> = r.light_path.iter().map(ov).collect();
    // Segments a walk traced: the direction and distance it used.
    let mut seg: Vec<Seg> = r
        .light_path
        .iter()
        .skip(1)
        .map(|b| Seg {
            dir: b.in_dir,
            dist: b.in_dist,
        })
        .collect();
    let cam: Vec<&PathVertex> = r.camera_path.iter().rev().collect();
    let camera_segs: Vec<Seg> = cam
        .windows(2)
        .map(|w| Seg {
            dir: -w[0].in_dir,
            dist: w[0].in_dist,
        })
        .collect();
    if r.technique.is_merge() {
        // The merged vertex: light side from y_{s-1}, camera side and BSDF from z_{t-1}.
        let z = ov(cam[0]);
        let m = v.last_mut().unwrap();
        m.n_c = z.n_c;
        m.material = z.material;
        m.n_scatter = z.n_scatter;
        m.delta = false;
    } else {
        if let (Some(y), Some(z)) = (r.light_path.last(), cam.first()) {
            seg.push(seg_between(scene, y, z));
        }
        v.push(ov(cam[0]));
    }
    v.extend(cam[1..].iter().map(|p| ov(p)));
    seg.extend(camera_segs);
    // The ends of the two sub-paths are joined by evaluating their non-delta parts (a walk
    // may have scattered specularly there later, in another path).
    if let Some(i) = r.light_path.len().checked_sub(1) {
        v[i].delta = false;
    }
    let zi = v.len() - r.camera_path.len();
    v[zi].delta = false;
    FullPath { v, seg }
}

/// Lobes in the order the oracle indexes them.
const DIFFUSE: usize = 0;
const PHONG: usize = 1;
const GLOSSY: usize = 2;
const REFLECT: usize = 3;
const REFRACT: usize = 4;

/// Lobe selection probabilities (diffuse, Phong, microfacet, mirror reflection, smooth
/// refraction) and Russian-roulette continuation, re-derived from the spec (and for the
/// microfacet lobe from `bsdf.rs`'s documented rule, not from its code) for a walk whose
/// fixed direction makes signed cosine `cos_fix` with the (front-facing) normal.
///
/// Albedos: diffuse `lum(diffuse)`, times the coat transmission `1 - F_coat(|cos_fix|)`
/// for a rough plastic; Phong `lum(phong)`; microfacet `lum(specular F_c(|cos_fix|))` for a
/// conductor, `lum(specular) F_coat(|cos_fix|)` for a plastic's coat and
/// `lum(specular) F(cos_fix) + 1 - F(cos_fix)` for a rough dielectric; mirror
/// `F lum(mirror)`; refraction `1 - F`. Continuation: the maximum channel of the reflected
/// albedos (the microfacet reflectance counted like the mirror's) plus the transmitted
/// ones, clamped to 1.
fn lobes(m: &Material, cos_fix: f32) -> ([f32; 5], f32) {
    let f = fresnel_dielectric(cos_fix, m.ior);
    let refr = if m.ior.is_some() { 1.0 - f } else { 0.0 };
    let (mf_reflect, mf_transmit, coat) = match &m.rough {
        None => (Rgb::ZERO, 0.0, 1.0),
        Some(mf) => {
            let c = cos_fix.abs();
            match mf.kind {
                MicrofacetKind::Conductor { eta, k } => (
                    mf.specular
                        * Rgb::new(
                            fresnel_conductor(c, eta.x, k.x),
                            fresnel_conductor(c, eta.y, k.y),
                            fresnel_conductor(c, eta.z, k.z),
                        ),
                    0.0,
                    1.0,
                ),
                MicrofacetKind::Plastic { ior } => {
                    let fc = fresnel_dielectric(c, Some(ior));
                    (mf.specular * fc, 0.0, 1.0 - fc)
                }
                MicrofacetKind::Dielectric { ior } => {
                    let fd = fresnel_dielectric(cos_fix, Some(ior));
                    (mf.specular * fd, 1.0 - fd, 1.0)
                }
            }
        }
    };
    let mut a = [0.0f32; 5];
    a[DIFFUSE] = luminance(m.diffuse) * coat;
    a[PHONG] = luminance(m.phong);
    a[GLOSSY] = luminance(mf_reflect) + mf_transmit;
    a[REFLECT] = f * luminance(m.mirror);
    a[REFRACT] = refr;
    let total: f32 = a.iter().sum();
    if total < 1e-9 {
        return ([0.0; 5], 0.0);
    }
    let cont =
        (max_channel(m.diffuse * coat + m.phong + m.mirror * f + mf_reflect) + refr + mf_transmit)
            .clamp(0.0, 1.0);
    (a.map(|x| x / total), cont)
}

/// Solid-angle pdfs, without selection probability, of the non-delta lobes (diffuse,
/// Phong, microfacet) generating the local direction `gen` from the local fixed direction
/// `fix`. Diffuse and Phong are re-derived (cosine-weighted hemisphere; the normalised
/// Phong lobe around the mirror direction, front side only); the microfacet density (the
/// half-vector Jacobians, chi-square tested in `bsdf.rs`) is shared with the renderer.
fn lobe_pdfs(m: &Material, fix: Vec3, gen: Vec3) -> [f64; 3] {
    let mut p = [0.0f64; 3];
    if fix.z >= EPS_COSINE && gen.z >= EPS_COSINE {
        p[DIFFUSE] = gen.z as f64 / std::f64::consts::PI;
        let cos_r = Vec3::new(-fix.x, -fix.y, fix.z).dot(gen) as f64;
        if cos_r > 0.0 {
            let n = m.phong_exponent as f64;
            p[PHONG] = (n + 1.0) / (2.0 * std::f64::consts::PI) * cos_r.powf(n);
        }
    }
    if let Some(mf) = &m.rough {
        p[GLOSSY] = mf.eval(fix, gen, Transport::Radiance).1 as f64;
    }
    p
}

/// The normal a two-sided material scatters with for a walk arriving along `in_dir`.
fn facing_normal(m: &Material, n: Vec3, in_dir: Vec3) -> Vec3 {
    if m.two_sided && n.dot(in_dir) > 0.0 {
        -n
    } else {
        n
    }
}

/// Solid-angle pdf (with Russian roulette) of a walk at vertex `x` that arrived along
/// `in_dir` (direction of travel) sampling `out_dir`: the re-derived selection
/// probabilities of the lobes seen from the fixed direction times each lobe's density.
fn scatter_pdf_w(scene: &Scene, x: &Ov, in_dir: Vec3, out_dir: Vec3) -> f64 {
    let Some(mi) = x.material else { return 0.0 };
    let m = &scene.materials[mi as usize];
    let n = facing_normal(m, x.n_scatter, in_dir);
    let frame = Frame::from_z(n);
    let (fix, gen) = (frame.to_local(-in_dir), frame.to_local(out_dir));
    if fix.z.abs() < EPS_COSINE {
        return 0.0; // the walk stops at grazing directions
    }
    let (probs, cont) = lobes(m, fix.z);
    if x.delta {
        // reflection keeps the side of the fixed direction, refraction changes it
        let p = if fix.z * gen.z > 0.0 {
            probs[REFLECT]
        } else {
            probs[REFRACT]
        };
        return (p * cont) as f64;
    }
    let pdfs = lobe_pdfs(m, fix, gen);
    let sum: f64 = (0..3).map(|l| probs[l] as f64 * pdfs[l]).sum();
    sum * cont as f64
}

/// Explicit oracle for one iteration's constants.
struct Oracle<'a> {
    scene: &'a Scene,
    it: &'a Iteration<'a>,
    /// The merging radius every technique of the current path uses, and its constants.
    radius: f32,
    f: MisFactors,
}

impl Oracle<'_> {
    fn light_of(&self, x: &Ov) -> Option<&Light> {
        match x.kind {
            VertexKind::Light { light } => Some(&self.scene.lights[light as usize]),
            _ => None,
        }
    }

    /// pl[i] for every vertex, with pl[0] = p0_trace, and p0_connect separately.
    fn light_pdfs(&self, p: &FullPath) -> (Vec<f64>, f64) {
        let k = p.v.len() - 1;
        let pick = match p.v[0].kind {
            VertexKind::Light { light } => self.scene.light_pick_prob(light) as f64,
            _ => 0.0,
        };
        let r = self.scene.sphere.radius as f64;
        let disc = 1.0 / (std::f64::consts::PI * r * r);
        let mut pl = vec![0.0f64; k + 1];
        let light = self.light_of(&p.v[0]).expect("x_0 is on a light");
        let s0 = p.seg[0];
        let cos1 = p.v[1].n_l.dot(-s0.dir).abs() as f64;
        let (p0_trace, p0_connect, p1) = match light {
            Light::Area {
                inv_area, frame, ..
            } => {
                let cos_l = frame.z.dot(s0.dir).max(0.0) as f64;
                let d = s0.dist as f64;
                let a = pick * *inv_area as f64;
                (a, a, cos_l / std::f64::consts::PI * cos1 / (d * d))
            }
            Light::Point { .. } => {
                let d = s0.dist as f64;
                (pick, pick, 0.25 / std::f64::consts::PI * cos1 / (d * d))
            }
            Light::Directional { .. } => (pick, pick, disc * cos1),
            Light::Background { .. } => {
                let u = 0.25 / std::f64::consts::PI;
                (pick * u, pick * u, disc * cos1)
            }
            Light::Spot { cos_cutoff, .. } => {
                // directions uniform in the cone
                let d = s0.dist as f64;
                let cone = 1.0 / (2.0 * std::f64::consts::PI * (1.0 - *cos_cutoff as f64));
                (pick, pick, cone * cos1 / (d * d))
            }
            Light::EnvMap(map) => {
                // the map's direction pdf (tested on its own in light.rs), disc position
                let u = map.pdf_w(-s0.dir) as f64;
                (pick * u, pick * u, disc * cos1)
            }
        };
        pl[0] = p0_trace;
        if k >= 1 {
            pl[1] = if p.v[1].kind == VertexKind::Camera {
                0.0
            } else {
                p1
            };
        }
        for i in 2..=k {
            if p.v[i].kind == VertexKind::Camera {
                pl[i] = 0.0; // the camera cannot be hit
                continue;
            }
            let pdf = scatter_pdf_w(self.scene, &p.v[i - 1], p.seg[i - 2].dir, p.seg[i - 1].dir);
            let cos = p.v[i].n_l.dot(p.seg[i - 1].dir).abs() as f64;
            let d = p.seg[i - 1].dist as f64;
            pl[i] = pdf * cos / (d * d);
        }
        (pl, p0_connect)
    }

    /// pc[i] for every vertex (pc[k] = 1 for the camera itself).
    fn camera_pdfs(&self, p: &FullPath) -> Vec<f64> {
        let k = p.v.len() - 1;
        let cam: &Camera = &self.scene.camera;
        let mut pc = vec![0.0f64; k + 1];
        pc[k] = 1.0;
        // Area density of the camera generating x_{k-1}.
        let s = p.seg[k - 1];
        let cos = p.v[k - 1].n_c.dot(s.dir).abs() as f64;
        pc[k - 1] = match cam.projection {
            Projection::Perspective => {
                let d = s.dist as f64;
                cam.pdf_w(-s.dir) as f64 * cos / (d * d)
            }
            Projection::Orthographic => cos / (cam.pixel_size as f64 * cam.pixel_size as f64),
        };
        match self.light_of(&p.v[k - 1]) {
            Some(l) if !self.can_hit(l) => pc[k - 1] = 0.0,
            Some(l) if !l.is_finite() => pc[k - 1] = cam.pdf_w(-s.dir) as f64, // solid angle
            _ => {}
        }
        for i in (0..k.saturating_sub(1)).rev() {
            let pdf = scatter_pdf_w(self.scene, &p.v[i + 1], -p.seg[i + 1].dir, -p.seg[i].dir);
            let x = &p.v[i];
            pc[i] = match self.light_of(x) {
                Some(l) if !self.can_hit(l) => 0.0,
                Some(l) if !l.is_finite() => pdf, // solid angle [tech. rep. 5.1]
                _ => {
                    let cos = x.n_c.dot(p.seg[i].dir).abs() as f64;
                    let d = p.seg[i].dist as f64;
                    pdf * cos / (d * d)
                }
            };
        }
        pc
    }

    fn can_hit(&self, l: &Light) -> bool {
        !l.is_delta()
    }

    /// (technique, s, pdf) of every technique of the set that can sample the path.
    fn technique_pdfs(&self, p: &FullPath) -> Vec<(Technique, usize, f64)> {
        let k = p.v.len() - 1;
        let (pl, p0_connect) = self.light_pdfs(p);
        let pc = self.camera_pdfs(p);
        let t: &Techniques = &self.it.techniques;
        let n_light = self.it.n_light as f64;
        let r = self.radius as f64;
        let nd = |i: usize| !p.v[i].delta && p.v[i].material.is_some();
        let prod = |a: &[f64]| a.iter().product::<f64>();
        let mut out = Vec::new();
        let vc = t.vertex_connection();
        if vc || t.emitter_hit == EmitterHit::SpecularPathsOnly {
            // s = 0
            if self.can_hit(self.light_of(&p.v[0]).unwrap()) {
                out.push((Technique::EmitterHit, 0, prod(&pc)));
            }
        }
        if vc {
            // s = 1 (k >= 2: s = 1, t = 1 is not a technique)
            if k >= 2 && nd(1) {
                out.push((Technique::NextEvent, 1, p0_connect * prod(&pc[1..])));
            }
            for j in 2..k {
                if nd(j - 1) && nd(j) {
                    out.push((Technique::Connection, j, prod(&pl[..j]) * prod(&pc[j..])));
                }
            }
            if k >= 2 && nd(k - 1) {
                out.push((
                    Technique::LightToCamera,
                    k,
                    n_light * prod(&pl[..k]) * pc[k],
                ));
            }
        }
        if t.vertex_merging() {
            for j in 2..=k {
                if nd(j - 1) {
                    let pdf = prod(&pl[..j]) * prod(&pc[j - 1..]) * std::f64::consts::PI * r * r;
                    out.push((Technique::Merge, j, n_light * pdf));
                }
            }
        }
        if t.emitter_hit == EmitterHit::SpecularPathsOnly {
            // s = 0 counts only for paths no merging technique can sample.
            if out
                .iter()
                .any(|(tech, _, pdf)| *tech == Technique::Merge && *pdf > 0.0)
            {
                out.retain(|(tech, _, _)| *tech != Technique::EmitterHit);
            }
        }
        out.retain(|(_, _, pdf)| *pdf > 0.0);
        out
    }

    /// Explicit weight of technique (tech, s) [tech. rep. (12)].
    fn explicit_weight(
        &self,
        pdfs: &[(Technique, usize, f64)],
        tech: Technique,
        s: usize,
    ) -> Option<f64> {
        let beta = self.it.settings.mis_power as f64;
        let own = pdfs.iter().find(|(t, j, _)| *t == tech && *j == s)?.2;
        let sum: f64 = pdfs.iter().map(|(_, _, q)| (q / own).powf(beta)).sum();
        Some(1.0 / sum)
    }

    /// The renderer's recursive MIS quantities for the light walk over x_0 .. x_{s-1}.
    fn replay_light(&self, p: &FullPath, s: usize) -> SubPathMis {
        let f = &self.f;
        let pick = match p.v[0].kind {
            VertexKind::Light { light } => self.scene.light_pick_prob(light),
            _ => 0.0,
        };
        let light = self.light_of(&p.v[0]).unwrap();
        let s0 = p.seg[0];
        let (direct, emission, cos_l) = light_pdfs_for(self.scene, light, s0.dir, p.v[1].position);
        let mut m = SubPathMis::light_start(
            f,
            direct * pick,
            emission * pick,
            cos_l,
            light.is_delta(),
            light.is_finite(),
        );
        for i in 1..s {
            let cos_fix = p.v[i].n_l.dot(-p.seg[i - 1].dir);
            m.arrive(f, p.seg[i - 1].dist, cos_fix, i > 1 || light.is_finite());
            if i + 1 < s {
                self.replay_scatter(
                    &mut m,
                    p,
                    i,
                    p.seg[i - 1].dir,
                    p.seg[i].dir,
                    Transport::Importance,
                );
            }
        }
        m
    }

    /// The renderer's recursive MIS quantities for the camera walk over x_k .. x_{k-t+1}.
    fn replay_camera(&self, p: &FullPath, t: usize) -> SubPathMis {
        let f = &self.f;
        let k = p.v.len() - 1;
        let cam = &self.scene.camera;
        let mut m = SubPathMis::camera_start(f, cam.pdf_w(-p.seg[k - 1].dir));
        for n in 1..t {
            let i = k - n;
            let in_dir = -p.seg[i].dir;
            if self.light_of(&p.v[i]).is_some_and(|l| !l.is_finite()) {
                break; // escaped to a light at infinity: nothing to convert [tech. rep. 5.1]
            }
            m.arrive(
                f,
                p.seg[i].dist,
                p.v[i].n_c.dot(-in_dir),
                n > 1 || cam.is_finite(),
            );
            if n + 1 < t {
                self.replay_scatter(&mut m, p, i, in_dir, -p.seg[i - 1].dir, Transport::Radiance);
            }
        }
        m
    }

    fn replay_scatter(
        &self,
        m: &mut SubPathMis,
        p: &FullPath,
        i: usize,
        in_dir: Vec3,
        out_dir: Vec3,
        tr: Transport,
    ) {
        let f = &self.f;
        let x = &p.v[i];
        let mat = &self.scene.materials[x.material.unwrap() as usize];
        let cos_out = x.n_scatter.dot(out_dir).abs();
        if x.delta {
            m.scatter_specular(f, cos_out);
        } else {
            let b = Bsdf::new(mat, in_dir, x.n_scatter, tr).unwrap();
            let e = b.evaluate(out_dir).unwrap();
            let c = b.continuation_prob();
            m.scatter(
                f,
                cos_out,
                1.0 / (e.pdf_fwd_w * c),
                e.pdf_rev_w * e.continuation_rev,
            );
        }
    }

    /// The renderer's recursive weight for technique (tech, s) on path `p`: its weight
    /// functions fed as the walks feed them, except that every reverse pdf carries the
    /// reverse walk's Russian-roulette probability (`continuation_rev`, the BSDF seen
    /// from the generated direction), as the explicit pdfs do.
    fn recursive_weight(&self, p: &FullPath, tech: Technique, s: usize) -> f64 {
        let f = &self.f;
        let k = p.v.len() - 1;
        let pick = match p.v[0].kind {
            VertexKind::Light { light } => self.scene.light_pick_prob(light),
            _ => 0.0,
        };
        let t = k + 1 - s + usize::from(tech.is_merge());
        let w = match tech {
            Technique::EmitterHit => {
                if k == 1 {
                    1.0
                } else if self.it.techniques.emitter_hit == EmitterHit::SpecularPathsOnly {
                    1.0
                } else {
                    let cam = self.replay_camera(p, t);
                    let light = self.light_of(&p.v[0]).unwrap();
                    let r = light.radiance(&self.scene.sphere, -p.seg[0].dir).unwrap();
                    mis::emitter_hit_weight(f, &cam, r.direct_pdf_a * pick, r.emission_pdf_w * pick)
                }
            }
            Technique::NextEvent => {
                let cam = self.replay_camera(p, t);
                let light = self.light_of(&p.v[0]).unwrap();
                let x1 = &p.v[1];
                let b = self.camera_bsdf(p, 1);
                let to_light = -p.seg[0].dir;
                let e = b.evaluate(to_light).unwrap();
                let c = b.continuation_prob();
                let (direct_pdf_w, emission, cos_l) =
                    illuminate_pdfs_for(self.scene, light, p.seg[0], x1.position);
                let fwd = if light.is_delta() {
                    0.0
                } else {
                    e.pdf_fwd_w * c
                };
                mis::next_event_weight(
                    f,
                    &cam,
                    fwd,
                    e.pdf_rev_w * e.continuation_rev,
                    1.0 / (direct_pdf_w * pick),
                    emission * pick,
                    cos_l,
                    e.cos_gen,
                )
            }
            Technique::Connection => {
                let lm = self.replay_light(p, s);
                let cm = self.replay_camera(p, t);
                let lb = self.light_bsdf(p, s - 1);
                let cb = self.camera_bsdf(p, s);
                let sg = p.seg[s - 1];
                let ce = cb.evaluate(-sg.dir).unwrap();
                let le = lb.evaluate(sg.dir).unwrap();
                let (lc, cc) = (lb.continuation_prob(), cb.continuation_prob());
                let camera_fwd_a = crate::math::pdf_w_to_a(ce.pdf_fwd_w * cc, sg.dist, le.cos_gen);
                let light_fwd_a = crate::math::pdf_w_to_a(le.pdf_fwd_w * lc, sg.dist, ce.cos_gen);
                mis::connection_weight(
                    f,
                    &lm,
                    &cm,
                    camera_fwd_a,
                    light_fwd_a,
                    le.pdf_rev_w * le.continuation_rev,
                    ce.pdf_rev_w * ce.continuation_rev,
                )
            }
            Technique::LightToCamera => {
                let lm = self.replay_light(p, s);
                let lb = self.light_bsdf(p, s - 1);
                let sg = p.seg[k - 1];
                let le = lb.evaluate(sg.dir).unwrap();
                let cam = &self.scene.camera;
                let cos = le.cos_gen;
                let camera_pdf_a = match cam.projection {
                    Projection::Perspective => cam.pdf_w(-sg.dir) * cos / (sg.dist * sg.dist),
                    Projection::Orthographic => cos / (cam.pixel_size * cam.pixel_size),
                };
                mis::light_to_camera_weight(
                    f,
                    &lm,
                    camera_pdf_a,
                    le.pdf_rev_w * le.continuation_rev,
                )
            }
            Technique::Merge => {
                let lm = self.replay_light(p, s);
                let cm = self.replay_camera(p, t);
                let lb = self.light_bsdf(p, s - 1);
                let cb = self.camera_bsdf(p, s - 1);
                let e = cb.evaluate(lb.world_dir_fix()).unwrap();
                mis::merge_weight(
                    f,
                    &lm,
                    &cm,
                    e.pdf_fwd_w * cb.continuation_prob(),
                    e.pdf_rev_w * lb.continuation_prob(),
                )
            }
        };
        w as f64
    }

    /// The light walk's BSDF at x_i (arrived along seg[i-1]).
    fn light_bsdf(&self, p: &FullPath, i: usize) -> Bsdf<'_> {
        let x = &p.v[i];
        let m = &self.scene.materials[x.material.unwrap() as usize];
        Bsdf::new(m, p.seg[i - 1].dir, x.n_l, Transport::Importance).unwrap()
    }

    /// The camera walk's BSDF at x_i (arrived along -seg[i]).
    fn camera_bsdf(&self, p: &FullPath, i: usize) -> Bsdf<'_> {
        let x = &p.v[i];
        let m = &self.scene.materials[x.material.unwrap() as usize];
        Bsdf::new(m, -p.seg[i].dir, x.n_c, Transport::Radiance).unwrap()
    }
}

/// The renderer's light pdfs for emission along `dir` towards `receiver`:
/// (direct pdf, emission pdf, cosine at the light), without selection probability.
fn light_pdfs_for(scene: &Scene, light: &Light, dir: Vec3, receiver: Vec3) -> (f32, f32, f32) {
    match light {
        Light::Area { .. } | Light::Background { .. } | Light::EnvMap(_) => {
            let r = light.radiance(&scene.sphere, -dir).unwrap();
            let cos = match light {
                Light::Area { frame, .. } => frame.z.dot(dir),
                _ => 1.0,
            };
            (r.direct_pdf_a, r.emission_pdf_w, cos)
        }
        Light::Spot { cos_cutoff, .. } => (1.0, crate::light::cone_pdf_w(*cos_cutoff), 1.0),
        Light::Point { .. } | Light::Directional { .. } => {
            let ill = light
                .illuminate(&scene.sphere, receiver, crate::math::Vec2::ZERO)
                .unwrap();
            (1.0, ill.emission_pdf_w, 1.0)
        }
    }
}

/// The renderer's next-event pdfs for the light vertex at the start of `seg`:
/// (direct pdf w.r.t. solid angle, emission pdf, cosine at the light).
fn illuminate_pdfs_for(scene: &Scene, light: &Light, seg: Seg, receiver: Vec3) -> (f32, f32, f32) {
    match light {
        Light::Area {
            inv_area, frame, ..
        } => {
            let cos = frame.z.dot(seg.dir);
            let d2 = seg.dist * seg.dist;
            (
                inv_area * d2 / cos,
                inv_area * cos * crate::math::INV_PI,
                cos,
            )
        }
        Light::Spot { cos_cutoff, .. } => (
            seg.dist * seg.dist,
            crate::light::cone_pdf_w(*cos_cutoff),
            1.0,
        ),
        Light::EnvMap(_) => {
            let r = light.radiance(&scene.sphere, -seg.dir).unwrap();
            (r.direct_pdf_a, r.emission_pdf_w, 1.0)
        }
        _ => {
            let ill = light
                .illuminate(&scene.sphere, receiver, crate::math::Vec2::ZERO)
                .unwrap();
            (ill.direct_pdf_w, ill.emission_pdf_w, ill.cos_at_light)
        }
    }
}

/// The merging radius of a path [tech. rep. 6.1]: the global one, or the pixel footprint
/// after the camera-side distance to the first vertex whose material has a non-specular
/// part, re-derived here from the path.
fn path_radius(scene: &Scene, it: &Iteration, p: &FullPath) -> f32 {
    if it.settings.radius_mode == crate::transport::RadiusMode::Global {
        return it.radius;
    }
    let k = p.v.len() - 1;
    let cam = &scene.camera;
    let primary = -p.seg[k - 1].dir;
    let mut distance = 0.0f32;
    for i in (0..k).rev() {
        distance += p.seg[i].dist;
        // the camera walk arrives at x_i along -seg[i]
        let non_specular = p.v[i].material.is_some_and(|m| {
            let m = &scene.materials[m as usize];
            let in_dir = -p.seg[i].dir;
            let n = facing_normal(m, p.v[i].n_c, in_dir);
            let (probs, _) = lobes(m, n.dot(-in_dir));
            probs[DIFFUSE] + probs[PHONG] + probs[GLOSSY] > 0.0
        });
        if non_specular {
            let footprint = match cam.projection {
                Projection::Perspective => distance / cam.pdf_w(primary).sqrt(),
                Projection::Orthographic => cam.pixel_size,
            };
            return it.pixel_radius(footprint);
        }
    }
    it.radius // no non-specular vertex: no technique depends on the radius
}

/// What the checks saw, for coverage assertions.
#[derive(Default, Debug)]
struct Coverage {
    checked: usize,
    skipped_merges: usize,
    max_length: usize,
    through_specular: usize,
    techniques: std::collections::HashSet<(Technique, usize)>,
    /// Checked paths starting on a spot light and on an environment map.
    spot_paths: usize,
    envmap_paths: usize,
    /// Checked paths that scatter non-specularly at a rough conductor, rough plastic and
    /// rough dielectric vertex, and paths refracted through a rough dielectric.
    microfacet_paths: [usize; 3],
    rough_refractions: usize,
    /// Techniques of checked paths whose replay overflowed f32, with an explicit weight
    /// below [`NEGLIGIBLE_WEIGHT`].
    negligible_replays: usize,
}

/// A technique whose replayed recursive weight is not finite is accepted only when its
/// explicit weight is below this: its sub-path pdfs are then below f32's range (a
/// Beckmann lobe far from its peak), so no walk could have sampled the path that way,
/// and the replayed f32 quantities overflow (the renderer never computes them: it only
/// weighs paths it sampled). Its explicit weight still counts in the sum.
const NEGLIGIBLE_WEIGHT: f64 = 1e-30;

/// Which microfacet kinds the path scatters at (non-delta interior vertices), and whether
/// it is refracted through a rough dielectric.
fn microfacet_coverage(scene: &Scene, p: &FullPath) -> ([bool; 3], bool) {
    let mut kinds = [false; 3];
    let mut refracted = false;
    let k = p.v.len() - 1;
    for i in 1..k {
        let x = &p.v[i];
        if x.delta {
            continue;
        }
        let Some(mf) = x.material.and_then(|m| scene.materials[m as usize].rough) else {
            continue;
        };
        match mf.kind {
            MicrofacetKind::Conductor { .. } => kinds[0] = true,
            MicrofacetKind::Plastic { .. } => kinds[1] = true,
            MicrofacetKind::Dielectric { .. } => {
                kinds[2] = true;
                let (a, b) = (p.seg[i - 1].dir, p.seg[i].dir);
                refracted |= x.n_scatter.dot(a) * x.n_scatter.dot(b) > 0.0;
            }
        }
    }
    (kinds, refracted)
}

/// Diagnostics for a failed check: at each interior vertex, the oracle's scatter pdf (with
/// roulette) and the renderer's, for both walks.
fn print_vertex_pdfs(scene: &Scene, p: &FullPath) {
    let k = p.v.len() - 1;
    for i in 1..k {
        let x = &p.v[i];
        let Some(mi) = x.material else { continue };
        let m = &scene.materials[mi as usize];
        for (tr, a, b) in [
            (Transport::Importance, p.seg[i - 1].dir, p.seg[i].dir),
            (Transport::Radiance, -p.seg[i].dir, -p.seg[i - 1].dir),
        ] {
            let o = scatter_pdf_w(scene, x, a, b);
            let r = Bsdf::new(m, a, x.n_scatter, tr).map(|bs| {
                (
                    bs.pdf(b, false) * bs.continuation_prob(),
                    bs.continuation_prob(),
                )
            });
            eprintln!(
                "v{i} mat {mi} delta {} {tr:?}: oracle {o} renderer {r:?} cos_fix {} cos_gen {}",
                x.delta,
                x.n_scatter.dot(-a),
                x.n_scatter.dot(b)
            );
        }
    }
}

fn check_scene(scene: &Scene, algorithm: Algorithm, settings: &Settings, cap: usize) -> Coverage {
    let rec = Recorder {
        cap,
        records: Mutex::new(Vec::new()),
        counts: Mutex::new(Default::default()),
    };
    let n = (scene.camera.width * scene.camera.height) as usize;
    let mut pixels = vec![Rgb::ZERO; n];
    vcm::render_iteration_observed(scene, algorithm, settings, 0, &mut pixels, &rec);
    let it = Iteration::new(scene, algorithm, settings, 0).unwrap();
    let mut oracle = Oracle {
        scene,
        it: &it,
        radius: it.radius,
        f: it.factors,
    };
    let mut cov = Coverage::default();
    let records = rec.records.into_inner().unwrap();
    for r in &records {
        if r.technique.is_merge() {
            let (y, z) = (r.light_path.last().unwrap(), r.camera_path.last().unwrap());
            if y.kind != z.kind || y.normal.dot(z.normal) < 0.9999 {
                // merged across two materials or two faces: no single explicit path
                cov.skipped_merges += 1;
                continue;
            }
        }
        let p = full_path(scene, r);
        let k = p.v.len() - 1;
        // The path's merging radius: with per-pixel radii, the footprint at the first
        // camera-side vertex whose material is not purely specular.
        oracle.radius = path_radius(scene, &it, &p);
        oracle.f = it.factors_for(oracle.radius);
        let pdfs = oracle.technique_pdfs(&p);
        let s = r.s as usize;
        let explicit = oracle
            .explicit_weight(&pdfs, r.technique, s)
            .unwrap_or_else(|| panic!("{algorithm:?}: the oracle finds no pdf for the technique that made the path: {r:?}"));
        // (a) the weight the renderer used equals the explicit one
        let w = r.weight as f64;
        if (w - explicit).abs() > 1e-4 * explicit.max(1e-3) {
            print_vertex_pdfs(scene, &p);
        }
        assert!(
            (w - explicit).abs() <= 1e-4 * explicit.max(1e-3),
            "{} {algorithm:?} {:?} s={} t={} k={k}: renderer weight {w} vs explicit {explicit}; techniques {pdfs:?}",
            scene.name,
            r.technique,
            r.s,
            r.t
        );
        // (b) every technique's recursive weight equals its explicit weight; they sum to one
        let mut sum_recursive = 0.0;
        let mut sum_explicit = 0.0;
        for &(tech, j, _) in &pdfs {
            let e = oracle.explicit_weight(&pdfs, tech, j).unwrap();
            let rw = oracle.recursive_weight(&p, tech, j);
            if !rw.is_finite() && e < NEGLIGIBLE_WEIGHT && !(tech == r.technique && j == s) {
                cov.negligible_replays += 1;
                sum_recursive += e;
                sum_explicit += e;
                continue;
            }
            assert!(
                (rw - e).abs() <= 1e-4 * e.max(1e-3),
                "{algorithm:?} replay {tech:?} s={j} k={k}: recursive {rw} vs explicit {e} (path made by {:?} s={})\n{pdfs:?}\n{:#?}\n{r:#?}",
                r.technique,
                r.s,
                p.v
            );
            sum_recursive += rw;
            sum_explicit += e;
        }
        assert!(
            (sum_recursive - 1.0).abs() < 1e-4,
            "{algorithm:?}: recursive weights sum to {sum_recursive}"
        );
        assert!((sum_explicit - 1.0).abs() < 1e-9);
        cov.checked += 1;
        match oracle.light_of(&p.v[0]) {
            Some(Light::Spot { .. }) => cov.spot_paths += 1,
            Some(Light::EnvMap(_)) => cov.envmap_paths += 1,
            _ => {}
        }
        let (kinds, refracted) = microfacet_coverage(scene, &p);
        for (c, hit) in cov.microfacet_paths.iter_mut().zip(kinds) {
            *c += hit as usize;
        }
        cov.rough_refractions += refracted as usize;
        cov.max_length = cov.max_length.max(k);
        if p.v.iter().any(|x| x.delta) {
            cov.through_specular += 1;
        }
        cov.techniques.insert((r.technique, k));
    }
    cov
}

fn settings(beta: f32) -> Settings {
    Settings {
        max_path_length: 8,
        radius_factor: 0.05,
        mis_power: beta,
        ..Settings::default()
    }
}

fn pixel_settings() -> Settings {
    Settings {
        radius_mode: crate::transport::RadiusMode::Pixel,
        // the footprint of a 12 x 10 image is large: scale it so that the clamp to
        // [r/2, 2r] is not reached and radii vary from camera sub-path to camera sub-path
        radius_scale: 0.25,
        ..settings(1.0)
    }
}

/// Oracle scene variant: the constant background replaced by a small synthetic
/// environment map and a spot light added.
const SPOT_ENVMAP: &str = "cornell:light-ceiling+light-background+small-glass+glossy-floor";

fn spot_envmap_scene(projection: Projection) -> Scene {
    spot_envmap_variant(SPOT_ENVMAP, projection)
}

/// `name` with its constant background replaced by a small synthetic environment map and a
/// spot light added.
fn spot_envmap_variant(name: &str, projection: Projection) -> Scene {
    let s = scene(name, projection, false);
    let (w, h) = (8, 4);
    let pixels: Vec<Rgb> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if (x, y) == (5, 1) {
                Rgb::new(20.0, 15.0, 8.0)
            } else {
                Rgb::new(0.2 + 0.1 * x as f32, 0.3, 0.1 + 0.2 * y as f32)
            }
        })
        .collect();
    let frame = crate::math::Frame::from_z(Vec3::new(0.3, 0.2, 1.0).normalize());
    let map = crate::light::EnvMap::new(w, h, pixels, 0.5, frame).unwrap();
    let mut lights: Vec<Light> = s
        .lights
        .iter()
        .map(|l| match l {
            Light::Background { .. } => Light::EnvMap(std::sync::Arc::new(map.clone())),
            l => l.clone(),
        })
        .collect();
    lights.push(Light::spot(
        Vec3::new(0.3, 0.2, 1.1),
        Vec3::new(-0.2, -0.1, -1.0),
        Rgb::new(8.0, 6.0, 4.0),
        35.0,
        20.0,
    ));
    Scene::new(s.name, s.primitives, s.materials, lights, s.camera).unwrap()
}

/// Oracle scene with microfacet materials, a spot light and an environment map.
const MICROFACET: &str =
    "cornell:light-ceiling+light-background+small-mirror+small-glass+glossy-floor";

/// [`MICROFACET`]: the constant background becomes an environment map and a spot light is
/// added; the floor is a rough gold conductor (Beckmann) with a mirror part (microfacet
/// and delta lobes mixed), the back wall a rough plastic (GGX), the left wall a two-sided
/// rough aluminium (GGX) over a diffuse part, the glass sphere a rough dielectric (GGX).
/// Lobe selection depends on the direction for all four (Fresnel terms).
///
/// With `direction_dependent_roulette` false, each material has a channel whose albedos
/// sum to one (or more) from every direction, so that its Russian-roulette probability is
/// 1 whatever the direction; with true, the rough plastic and conductors have physical
/// albedos and their continuation probabilities depend on the fixed direction.
fn microfacet_scene(projection: Projection, direction_dependent_roulette: bool) -> Scene {
    use crate::bsdf::Distribution;
    let mut s = spot_envmap_variant(MICROFACET, projection);
    let rgb = Rgb::new;
    let (floor_mirror, plastic_base, wall_base) = if direction_dependent_roulette {
        (
            Rgb::ZERO,
            rgb(0.156863, 0.172549, 0.803922),
            rgb(0.1, 0.3, 0.1),
        )
    } else {
        (rgb(1.0, 0.2, 0.1), rgb(0.2, 0.3, 1.0), rgb(0.1, 1.0, 0.1))
    };
    s.materials[4] = Material {
        mirror: floor_mirror,
        ..Material::rough_conductor(
            Distribution::Beckmann,
            0.2,
            rgb(0.143, 0.374, 1.442),
            rgb(3.983, 2.385, 1.603),
        )
    };
    s.materials[3] = Material::rough_plastic(Distribution::Ggx, 0.3, 1.5, plastic_base);
    s.materials[1] = Material {
        diffuse: wall_base,
        two_sided: true,
        ..Material::rough_conductor(
            Distribution::Ggx,
            0.35,
            rgb(1.66, 0.88, 0.52),
            rgb(9.22, 6.27, 4.84),
        )
    };
    s.materials[6] = Material::rough_dielectric(Distribution::Ggx, 0.3, 1.5);
    Scene::new(s.name, s.primitives, s.materials, s.lights, s.camera).unwrap()
}

fn scene(name: &str, projection: Projection, mixed: bool) -> Scene {
    let mut s = SceneSpec::parse(name)
        .unwrap()
        .build(CameraSettings {
            width: 12,
            height: 10,
            projection,
        })
        .unwrap();
    if mixed {
        // white becomes diffuse + mirror, the left wall glossy + mirror
        s.materials[0] = Material {
            mirror: Rgb::splat(0.4),
            ..Material::lambert(Rgb::splat(0.45))
        };
        s.materials[1] = Material {
            mirror: Rgb::splat(0.3),
            ..Material::glossy(Rgb::new(0.1, 0.4, 0.1), Rgb::splat(0.3), 20.0)
        };
    }
    s
}

const SCENES: [(&str, bool); 7] = [
    (
        "cornell:light-ceiling+small-mirror+small-glass+glossy-floor",
        false,
    ),
    ("cornell:light-point+large-glass+glossy-floor", false),
    ("cornell:light-sun+small-mirror+small-glass", false),
    (
        "cornell:light-background+small-mirror+small-glass+glossy-floor",
        false,
    ),
    (
        "cornell:light-ceiling+light-point+light-sun+light-background+large-mirror",
        true,
    ),
    (SPOT_ENVMAP, false),
    (MICROFACET, false),
];

fn run(algorithm: Algorithm, beta: f32) {
    run_with(algorithm, &settings(beta));
}

fn run_with(algorithm: Algorithm, settings: &Settings) {
    let beta = settings.mis_power;
    let mut all = Coverage::default();
    // Paths checked on the microfacet scene per kind, and rough refractions.
    let mut microfacet = ([0usize; 3], 0usize);
    for (name, mixed) in SCENES {
        for projection in [Projection::Perspective, Projection::Orthographic] {
            let s = match name {
                SPOT_ENVMAP => spot_envmap_scene(projection),
                MICROFACET => microfacet_scene(projection, false),
                _ => scene(name, projection, mixed),
            };
            let c = check_scene(&s, algorithm, settings, 40);
            assert!(c.checked > 0, "{name}: nothing checked");
            if name == SPOT_ENVMAP || name == MICROFACET {
                assert!(
                    c.spot_paths > 0 && c.envmap_paths > 0,
                    "{name}: no spot or envmap path checked: {c:?}"
                );
            }
            if name == MICROFACET {
                eprintln!(
                    "{algorithm:?} {projection:?} microfacet scene: {} checked, {} merges skipped, microfacet paths {:?}, {} rough refractions",
                    c.checked, c.skipped_merges, c.microfacet_paths, c.rough_refractions
                );
                microfacet.0 = [0, 1, 2].map(|i| microfacet.0[i] + c.microfacet_paths[i]);
                microfacet.1 += c.rough_refractions;
            }
            all.negligible_replays += c.negligible_replays;
            all.checked += c.checked;
            all.skipped_merges += c.skipped_merges;
            all.max_length = all.max_length.max(c.max_length);
            all.through_specular += c.through_specular;
            all.techniques.extend(c.techniques);
        }
    }
    eprintln!(
        "{algorithm:?} beta {beta}: {} paths checked, {} through specular vertices, {} merges skipped, lengths up to {}, {} replays below f32's range",
        all.checked, all.through_specular, all.skipped_merges, all.max_length, all.negligible_replays
    );
    assert!(
        microfacet.0.iter().all(|&n| n > 0) && microfacet.1 > 0,
        "{algorithm:?}: a microfacet kind (conductor, plastic, dielectric) or a rough refraction not checked: {microfacet:?}"
    );
    assert!(
        all.negligible_replays * 100 <= all.checked,
        "{algorithm:?}: too many techniques not replayed: {all:?}"
    );
    // Coverage: path lengths 1 to 8, specular vertices, every technique of the set.
    assert_eq!(all.max_length, 8, "{algorithm:?}: {all:?}");
    assert!(all.through_specular > 0);
    let t = Techniques::of(algorithm).unwrap();
    let expect: Vec<Technique> = Technique::ALL
        .into_iter()
        .filter(|x| match x {
            Technique::EmitterHit => t.emitter_hit != EmitterHit::Off,
            Technique::NextEvent => t.next_event,
            Technique::LightToCamera => t.light_to_camera,
            Technique::Connection => t.connection,
            Technique::Merge => t.vertex_merging(),
        })
        .collect();
    for x in expect {
        assert!(
            all.techniques.iter().any(|(y, _)| *y == x),
            "{algorithm:?}: no {x:?} path checked"
        );
    }
    assert!(
        all.skipped_merges * 10 <= all.checked,
        "too many merges skipped: {all:?}"
    );
}

#[test]
fn oracle_microfacet_direction_dependent_roulette() {
    // Rough plastics and conductors continue with a probability that depends on the fixed
    // direction: every reverse pdf must carry the reverse walk's probability
    // (`BsdfEval::continuation_rev`).
    for algorithm in [Algorithm::Bpt, Algorithm::Bpm, Algorithm::Vcm] {
        for projection in [Projection::Perspective, Projection::Orthographic] {
            let s = microfacet_scene(projection, true);
            let c = check_scene(&s, algorithm, &settings(1.0), 40);
            assert!(c.checked > 0 && c.microfacet_paths.iter().all(|&n| n > 0));
        }
    }
}

#[test]
fn oracle_vertex_connection_only() {
    run(Algorithm::Bpt, 1.0);
}

#[test]
fn oracle_vertex_merging_only() {
    run(Algorithm::Bpm, 1.0);
}

#[test]
fn oracle_full_vcm() {
    run(Algorithm::Vcm, 1.0);
}

#[test]
fn oracle_full_vcm_power_heuristic() {
    run(Algorithm::Vcm, 2.0);
}

#[test]
fn oracle_per_pixel_radius() {
    // Camera sub-paths carry different radii; every technique of a path uses its radius.
    run_with(Algorithm::Vcm, &pixel_settings());
    run_with(Algorithm::Bpm, &pixel_settings());
}

#[test]
fn per_pixel_radii_differ_between_paths() {
    // The pixel-radius oracle is only meaningful if radii actually vary.
    let s = scene(SCENES[0].0, Projection::Perspective, false);
    let settings = pixel_settings();
    let it = Iteration::new(&s, Algorithm::Vcm, &settings, 0).unwrap();
    let a = it.pixel_radius(0.2);
    let b = it.pixel_radius(0.4);
    assert!(b > a * 1.5, "{a} {b}");
}
