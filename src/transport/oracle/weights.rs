//! The weights of a path: every technique's pdf from the explicit densities, the
//! explicit MIS weight, and the renderer's recursive weight replayed for any technique.

use crate::bsdf::{Bsdf, Transport};
use crate::camera::{Camera, Projection};
use crate::light::{Light, LightSampleContext};
use crate::math::Vec3;
use crate::transport::mis::{self, Site, SubPathMis};
use crate::transport::observer::{Technique, VertexKind};
use crate::transport::scatter::{MediumScatter, Scatter};
use crate::transport::techniques::{EmitterHit, Techniques};

use super::pdfs::{illuminate_pdfs_for, light_pdfs_for, scatter_pdf_w};
use super::{FullPath, Oracle, Ov};

impl Oracle<'_> {
    pub(super) fn light_of(&self, x: &Ov) -> Option<&Light> {
        match x.kind {
            VertexKind::Light { light } => Some(&self.scene.lights[light as usize]),
            _ => None,
        }
    }

    /// The light-selection probabilities of x_0's light: P_emit (a light sub-path's
    /// choice, part of p0_trace) and P_sel(l | x_1, n_1) (next event estimation's from
    /// x_1, part of p0_connect). The selection pdfs are the renderer's, tested on their
    /// own against the frequencies of their sampling (`light/bvh.rs`, `light/sampler.rs`).
    pub(super) fn picks(&self, p: &FullPath) -> (f32, f32) {
        let VertexKind::Light { light } = p.v[0].kind else {
            return (0.0, 0.0);
        };
        let lights = &self.it.lights;
        let x1 = &p.v[1];
        (
            lights.emission.pmf(light),
            lights
                .next_event
                .pmf(LightSampleContext::new(x1.position, x1.n_l), light),
        )
    }

    /// pl[i] for every vertex, with pl[0] = p0_trace, and p0_connect separately.
    pub(super) fn light_pdfs(&self, p: &FullPath) -> (Vec<f64>, f64) {
        let k = p.v.len() - 1;
        let (pick, pick_connect) = self.picks(p);
        let (pick, pick_connect) = (pick as f64, pick_connect as f64);
        let dist = super::media::distance_pdfs(self.scene, p);
        let r = self.scene.sphere.radius as f64;
        let disc = 1.0 / (std::f64::consts::PI * r * r);
        let mut pl = vec![0.0f64; k + 1];
        let light = self.light_of(&p.v[0]).expect("x_0 is on a light");
        let s0 = p.seg[0];
        let cos1 = self.cos(&p.v[1], p.v[1].n_l, s0.dir);
        let (p0_trace, p0_connect, p1) = match light {
            Light::Area {
                inv_area, frame, ..
            } => {
                let cos_l = frame.z.dot(s0.dir).max(0.0) as f64;
                let d = s0.dist as f64;
                let a = *inv_area as f64;
                (
                    pick * a,
                    pick_connect * a,
                    cos_l / std::f64::consts::PI * cos1 / (d * d),
                )
            }
            Light::Disk {
                inv_area, frame, ..
            } => {
                let cos_l = frame.z.dot(s0.dir).max(0.0) as f64;
                let d = s0.dist as f64;
                let a = *inv_area as f64;
                (
                    pick * a,
                    pick_connect * a,
                    cos_l / std::f64::consts::PI * cos1 / (d * d),
                )
            }
            Light::Sphere {
                radius,
                center,
                inward,
                ..
            } => {
                // p0_trace uniform on the sphere; p0_connect as next event estimation from
                // x_1 picks x_0 (cone sampling from outside) [tech. rep. (56)].
                let n = crate::light::sphere::emitting_normal(*center, *inward, p.v[0].position);
                let cos_l = n.dot(s0.dir).max(0.0) as f64;
                let d = s0.dist as f64;
                let r = *radius as f64;
                let a = pick / (4.0 * std::f64::consts::PI * r * r);
                let connect = pick_connect
                    * super::pdfs::sphere_connect_pdf_a(light, p.v[1].position, p.v[0].position);
                (a, connect, cos_l / std::f64::consts::PI * cos1 / (d * d))
            }
            Light::TexturedArea(t) => {
                let cos_l = t.frame.z.dot(s0.dir).max(0.0) as f64;
                let d = s0.dist as f64;
                let a = super::textured::area_pdf_a(t, p.v[0].position);
                let p1 = cos_l / std::f64::consts::PI * cos1 / (d * d);
                (pick * a, pick_connect * a, p1)
            }
            Light::Projector(pr) => {
                let d = s0.dist as f64;
                let u = super::textured::projector_pdf_w(pr, s0.dir);
                (pick, pick_connect, u * cos1 / (d * d))
            }
            Light::Point { .. } => {
                let d = s0.dist as f64;
                (
                    pick,
                    pick_connect,
                    0.25 / std::f64::consts::PI * cos1 / (d * d),
                )
            }
            Light::Directional { .. } => (pick, pick_connect, disc * cos1),
            Light::Background { .. } => {
                let u = 0.25 / std::f64::consts::PI;
                (pick * u, pick_connect * u, disc * cos1)
            }
            Light::Spot { cos_cutoff, .. } => {
                // directions uniform in the cone
                let d = s0.dist as f64;
                let cone = 1.0 / (2.0 * std::f64::consts::PI * (1.0 - *cos_cutoff as f64));
                (pick, pick_connect, cone * cos1 / (d * d))
            }
            Light::EnvMap(map) => {
                // the map's direction pdf (re-derived in oracle/envmap.rs), disc position
                let u = super::envmap::pdf_w(map, -s0.dir);
                (pick * u, pick_connect * u, disc * cos1)
            }
        };
        pl[0] = p0_trace;
        if k >= 1 {
            pl[1] = if p.v[1].kind == VertexKind::Camera {
                0.0
            } else {
                p1 * dist[0].0
            };
        }
        for (i, pl_i) in pl.iter_mut().enumerate().skip(2) {
            if p.v[i].kind == VertexKind::Camera {
                *pl_i = 0.0; // the camera cannot be hit
                continue;
            }
            let pdf = scatter_pdf_w(self.scene, &p.v[i - 1], p.seg[i - 2].dir, p.seg[i - 1].dir);
            let cos = self.cos(&p.v[i], p.v[i].n_l, p.seg[i - 1].dir);
            let d = p.seg[i - 1].dist as f64;
            *pl_i = pdf * cos / (d * d) * dist[i - 1].0;
        }
        (pl, p0_connect)
    }

    /// Area density of the lens point z_0 = x_k as a camera sub-path starts
    /// (p0_trace) and as light tracing connects to the camera (p0_connect): both uniform
    /// on the aperture disk, `1 / (pi r^2)`; 1 for a pinhole or orthographic camera
    /// [tech. rep. (46), (56)]. Derived here from the lens radius, apart from the
    /// renderer; `lens_connect_factor` scales p0_connect (1 but in the test that shows a
    /// wrong factor fails the check).
    pub(super) fn lens_pdfs(&self) -> (f64, f64) {
        match self.scene.camera.lens {
            Some(l) => {
                let r = l.radius as f64;
                let p = 1.0 / (std::f64::consts::PI * r * r);
                (p, p * self.lens_connect_factor)
            }
            None => (1.0, 1.0),
        }
    }

    /// pc[i] for every vertex (pc[k] = p0_trace of the camera itself, [`Self::lens_pdfs`]).
    pub(super) fn camera_pdfs(&self, p: &FullPath) -> Vec<f64> {
        let k = p.v.len() - 1;
        let cam: &Camera = &self.scene.camera;
        let dist = super::media::distance_pdfs(self.scene, p);
        let mut pc = vec![0.0f64; k + 1];
        pc[k] = self.lens_pdfs().0;
        // Area density of the camera generating x_{k-1}.
        let s = p.seg[k - 1];
        let cos = self.cos(&p.v[k - 1], p.v[k - 1].n_c, s.dir);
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
        pc[k - 1] *= dist[k - 1].1;
        for i in (0..k.saturating_sub(1)).rev() {
            let pdf = scatter_pdf_w(self.scene, &p.v[i + 1], -p.seg[i + 1].dir, -p.seg[i].dir);
            let x = &p.v[i];
            pc[i] = match self.light_of(x) {
                Some(l) if !self.can_hit(l) => 0.0,
                Some(l) if !l.is_finite() => pdf * dist[i].1, // solid angle [tech. rep. 5.1]
                _ => {
                    let cos = self.cos(x, x.n_c, p.seg[i].dir);
                    let d = p.seg[i].dist as f64;
                    pdf * cos / (d * d) * dist[i].1
                }
            };
        }
        pc
    }

    /// |cos| at vertex x (normal n) to `dir`: 1 at a medium vertex (volume measure).
    fn cos(&self, x: &Ov, n: Vec3, dir: Vec3) -> f64 {
        if super::media::medium_of(x).is_some() {
            1.0
        } else {
            n.dot(dir).abs() as f64
        }
    }

    /// Which merging acceptance vertex i has.
    fn site(&self, p: &FullPath, i: usize) -> Site {
        match super::media::medium_of(&p.v[i]) {
            Some(_) => Site::Medium,
            None => Site::Surface,
        }
    }

    pub(super) fn can_hit(&self, l: &Light) -> bool {
        !l.is_delta()
    }

    /// Whether a path whose first vertex seen from the camera is `first` merges: the
    /// adaptive mix's mask at the raster position where `first` projects (a pinhole or
    /// orthographic camera; always without a mask), unless a test overrides it
    /// ([`super::mix`]). For a merged path, `first` is the camera walk's own vertex.
    pub(super) fn merges_through(&self, first: crate::math::Vec3) -> bool {
        if !self.it.masks_merging() || super::mix::ignores_mask() {
            return true;
        }
        match self.scene.camera.project(first) {
            Some(proj) => self.it.merges_at(proj.raster),
            None => true,
        }
    }

    /// (technique, s, pdf) of every technique of the set that can sample the path.
    pub(super) fn technique_pdfs(&self, p: &FullPath) -> Vec<(Technique, usize, f64)> {
        let k = p.v.len() - 1;
        let (pl, p0_connect) = self.light_pdfs(p);
        let pc = self.camera_pdfs(p);
        let t: &Techniques = &self.it.techniques;
        let n_light = self.it.n_light as f64;
        let r = self.radius as f64;
        let nd = |i: usize| {
            !p.v[i].delta
                && (p.v[i].material.is_some() || super::media::medium_of(&p.v[i]).is_some())
        };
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
                    n_light * prod(&pl[..k]) * self.lens_pdfs().1,
                ));
            }
        }
        if t.vertex_merging() && self.path_merges {
            for j in 2..=k {
                if nd(j - 1) {
                    // A disk on surfaces, a ball in media.
                    let acceptance = match self.site(p, j - 1) {
                        Site::Surface => std::f64::consts::PI * r * r,
                        Site::Medium => 4.0 / 3.0 * std::f64::consts::PI * r * r * r,
                    };
                    let pdf = prod(&pl[..j]) * prod(&pc[j - 1..]) * acceptance;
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

    /// Explicit weight of technique (tech, s) [tech. rep. (12)], every pdf taken relative
    /// to the largest so that no power overflows (a ratio of 1e7 would overflow f64 at
    /// beta = 50).
    pub(super) fn explicit_weight(
        &self,
        pdfs: &[(Technique, usize, f64)],
        tech: Technique,
        s: usize,
    ) -> Option<f64> {
        let beta = self.it.settings.mis_power as f64;
        let own = pdfs.iter().find(|(t, j, _)| *t == tech && *j == s)?.2;
        let m = pdfs.iter().map(|(_, _, q)| *q).fold(own, f64::max);
        let sum: f64 = pdfs.iter().map(|(_, _, q)| (q / m).powf(beta)).sum();
        Some((own / m).powf(beta) / sum)
    }

    /// The renderer's recursive MIS quantities for the light walk over x_0 .. x_{s-1}.
    pub(super) fn replay_light(&self, p: &FullPath, s: usize) -> SubPathMis {
        let f = &self.f;
        let (pick, pick_connect) = self.picks(p);
        let sampler = &self.it.lights.next_event;
        let light = self.light_of(&p.v[0]).unwrap();
        let s0 = p.seg[0];
        let (x0, x1) = (p.v[0].position, p.v[1].position);
        let (direct, emission, cos_l) = light_pdfs_for(self.scene, light, s0.dir, x0, x1);
        let deferred = light.has_receiver_dependent_pdf() || sampler.depends_on_receiver();
        let mut m = if deferred {
            SubPathMis::light_start_deferred(
                f,
                emission * pick,
                cos_l,
                light.is_delta(),
                light.is_finite(),
            )
        } else {
            SubPathMis::light_start(
                f,
                direct * pick_connect,
                emission * pick,
                cos_l,
                light.is_delta(),
                light.is_finite(),
            )
        };
        let dist = super::media::distance_pdfs(self.scene, p);
        for i in 1..s {
            let cos_fix = self.cos(&p.v[i], p.v[i].n_l, -p.seg[i - 1].dir) as f32;
            let (fwd, rev) = (dist[i - 1].0 as f32, dist[i - 1].1 as f32);
            if self.scene.has_media() {
                let finite = i > 1 || light.is_finite();
                m.arrive_media(f, p.seg[i - 1].dist, cos_fix, finite, fwd, rev);
            } else {
                m.arrive(f, p.seg[i - 1].dist, cos_fix, i > 1 || light.is_finite());
            }
            if i == 1 && deferred {
                let own = if light.has_receiver_dependent_pdf() {
                    light.direct_pdf_a(x1, x0)
                } else {
                    direct
                };
                m.complete_light_start(f, own * pick_connect);
            }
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
    pub(super) fn replay_camera(&self, p: &FullPath, t: usize) -> SubPathMis {
        let f = &self.f;
        let k = p.v.len() - 1;
        let cam = &self.scene.camera;
        let mut m = SubPathMis::camera_start(f, cam.pdf_w(-p.seg[k - 1].dir));
        let dist = super::media::distance_pdfs(self.scene, p);
        let media = self.scene.has_media();
        for n in 1..t {
            let i = k - n;
            let in_dir = -p.seg[i].dir;
            let (fwd, rev) = (dist[i].1 as f32, dist[i].0 as f32);
            if self.light_of(&p.v[i]).is_some_and(|l| !l.is_finite()) {
                // Escaped to a light at infinity: nothing to convert [tech. rep. 5.1] but
                // the media passed.
                if media {
                    m.pass_media(f, fwd, rev);
                }
                break;
            }
            let cos_fix = self.cos(&p.v[i], p.v[i].n_c, -in_dir) as f32;
            if media {
                m.arrive_media(
                    f,
                    p.seg[i].dist,
                    cos_fix,
                    n > 1 || cam.is_finite(),
                    fwd,
                    rev,
                );
            } else {
                m.arrive(
                    f,
                    p.seg[i].dist,
                    p.v[i].n_c.dot(-in_dir),
                    n > 1 || cam.is_finite(),
                );
            }
            if n + 1 < t {
                self.replay_scatter(&mut m, p, i, in_dir, -p.seg[i - 1].dir, Transport::Radiance);
            }
        }
        m
    }

    pub(super) fn replay_scatter(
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
        if let Some(medium) = super::media::medium_of(x) {
            let pdf = |a, b| super::media::medium_scatter_pdf_w(self.scene, x, medium, a, b);
            let (fwd, rev) = (pdf(in_dir, out_dir), pdf(-out_dir, -in_dir));
            m.scatter_medium(f, 1.0 / fwd as f32, rev as f32);
            return;
        }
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
    pub(super) fn recursive_weight(&self, p: &FullPath, tech: Technique, s: usize) -> f64 {
        let f = &self.f;
        let k = p.v.len() - 1;
        let (pick, pick_connect) = self.picks(p);
        let t = k + 1 - s + usize::from(tech.is_merge());
        let dist = super::media::distance_pdfs(self.scene, p);
        let w = match tech {
            Technique::EmitterHit => {
                if k == 1 || self.it.techniques.emitter_hit == EmitterHit::SpecularPathsOnly {
                    1.0
                } else {
                    let cam = self.replay_camera(p, t);
                    let light = self.light_of(&p.v[0]).unwrap();
                    let (x0, x1) = (p.v[0].position, p.v[1].position);
                    let r = light
                        .radiance(&self.scene.sphere, x1, x0, -p.seg[0].dir)
                        .unwrap();
                    mis::emitter_hit_weight(
                        f,
                        &cam,
                        r.direct_pdf_a * pick_connect,
                        r.emission_pdf_w * pick,
                    )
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
                    illuminate_pdfs_for(self.scene, light, p.seg[0], p.v[0].position, x1.position);
                let fwd = if light.is_delta() {
                    0.0
                } else {
                    e.pdf_fwd_w * c
                };
                let (d_light, d_camera) = (dist[0].0 as f32, dist[0].1 as f32);
                mis::next_event_weight(
                    f,
                    &cam,
                    fwd * d_camera,
                    e.pdf_rev_w * e.continuation_rev,
                    1.0 / (direct_pdf_w * pick_connect),
                    emission * pick * d_light,
                    cos_l,
                    e.cos_gen,
                    self.site(p, 1),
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
                let (d_light, d_camera) = (dist[s - 1].0 as f32, dist[s - 1].1 as f32);
                mis::connection_weight(
                    f,
                    &lm,
                    &cm,
                    camera_fwd_a * d_camera,
                    light_fwd_a * d_light,
                    le.pdf_rev_w * le.continuation_rev,
                    ce.pdf_rev_w * ce.continuation_rev,
                    [self.site(p, s - 1), self.site(p, s)],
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
                    camera_pdf_a * dist[k - 1].1 as f32,
                    le.pdf_rev_w * le.continuation_rev,
                    self.site(p, k - 1),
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
                    self.site(p, s - 1),
                )
            }
        };
        w as f64
    }

    /// The light walk's BSDF (or phase function) at x_i (arrived along seg[i-1]).
    pub(super) fn light_bsdf(&self, p: &FullPath, i: usize) -> Scatter<'_> {
        let x = &p.v[i];
        if let Some(m) = self.medium_scatter(x, p.seg[i - 1].dir) {
            return m;
        }
        let m = &self.scene.materials[x.material.unwrap() as usize];
        Scatter::Surface(Bsdf::new(m, p.seg[i - 1].dir, x.n_l, Transport::Importance).unwrap())
    }

    /// The camera walk's BSDF (or phase function) at x_i (arrived along -seg[i]).
    pub(super) fn camera_bsdf(&self, p: &FullPath, i: usize) -> Scatter<'_> {
        let x = &p.v[i];
        if let Some(m) = self.medium_scatter(x, -p.seg[i].dir) {
            return m;
        }
        let m = &self.scene.materials[x.material.unwrap() as usize];
        Scatter::Surface(Bsdf::new(m, -p.seg[i].dir, x.n_c, Transport::Radiance).unwrap())
    }

    /// A medium vertex's phase function for a walk arriving along `in_dir` (the
    /// roulette re-derived: the albedo's largest channel).
    fn medium_scatter(&self, x: &Ov, in_dir: Vec3) -> Option<Scatter<'_>> {
        let medium = super::media::medium_of(x)?;
        let point = crate::medium::MediumPoint {
            sigma_s: crate::math::Rgb::ONE,
            continuation: super::media::medium_continuation(self.scene, medium, x.position),
        };
        let phase = self.scene.media.media[medium as usize].phase();
        Some(Scatter::Medium(MediumScatter::new(
            &point, phase, in_dir, medium,
        )))
    }
}
