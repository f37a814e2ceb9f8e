//! What the light and the camera walks share: the state of a walk, its scattering step
//! (with Russian roulette and the MIS update), the recorded form of its vertices for
//! observers that record paths, and the counted shadow ray.

use crate::bsdf::{Bsdf, Transport};
use crate::camera::Camera;
use crate::math::rng::Rng;
use crate::math::{Rgb, Vec3};
use crate::scene::Scene;
use crate::transport::mis::{MisFactors, SubPathMis};
use crate::transport::observer::{Event, Observer, PathVertex, VertexKind};
use crate::transport::scatter::{medium_towards, Scatter, SideMedia};
use crate::transport::segment::{Arrival, Traced};
use crate::transport::Roulette;

/// The state of a random walk (light or camera sub-path).
#[derive(Clone, Copy, Debug)]
pub(super) struct Walk {
    pub(super) origin: Vec3,
    /// Geometric normal at `origin` (zero where no offset is needed: at the camera and at
    /// lights without a surface).
    pub(super) origin_normal: Vec3,
    pub(super) dir: Vec3,
    pub(super) throughput: Rgb,
    /// Segments so far, including the one being traced.
    pub(super) length: u32,
    pub(super) mis: SubPathMis,
    /// The first segment's pdf has a distance factor (finite light or camera).
    pub(super) finite_start: bool,
    /// Every scattering so far was specular.
    pub(super) specular_path: bool,
    /// The roulette, and 1 / the largest channel of the starting throughput (what the
    /// throughput-driven roulette measures the throughput against).
    pub(super) roulette: Roulette,
    pub(super) rr_scale: f32,
    /// The medium the walk travels in (scenes with media; `None`: vacuum).
    pub(super) medium: Option<u32>,
    /// The vertex at `origin` is a medium vertex (its reverse distance pdf stops there).
    pub(super) at_medium: bool,
}

impl Walk {
    /// Completes the MIS quantities at a vertex a segment through media reached
    /// (`transport::mis`, "Media"), and takes its medium.
    #[inline]
    pub(super) fn arrive_media(&mut self, f: &MisFactors, traced: &Traced, cos_fix: f32) {
        let in_medium = matches!(traced.arrival, Arrival::Medium { .. });
        self.mis.arrive_media(
            f,
            traced.dist,
            cos_fix,
            self.length > 1 || self.finite_start,
            traced.pdfs.forward(in_medium),
            traced.pdfs.reverse(self.at_medium),
        );
        self.throughput *= traced.weight;
        self.medium = traced.medium;
    }
}

/// Samples the next direction, applies Russian roulette and advances the MIS quantities
/// [tech. rep. (34)-(36), (53)-(55)]. With `delta_only` the walk continues only through
/// the specular lobes (progressive photon mapping). Returns whether the walk goes on, and
/// whether it scattered through a delta lobe.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn scatter(
    f: &MisFactors,
    bsdf: &Scatter,
    sides: SideMedia,
    position: Vec3,
    walk: &mut Walk,
    rng: &mut Rng,
    delta_only: bool,
) -> (bool, bool) {
    let mut rnd = rng.next_vec3();
    let mut selection = 1.0;
    if delta_only {
        // Delta lobes come last in the selection order: map rnd.z into their range.
        let pd = bsdf.delta_probability();
        if pd <= 0.0 {
            return (false, false);
        }
        rnd.z = (1.0 - pd) + rnd.z * pd;
        selection = pd;
    }
    // Russian roulette before sampling (its probability does not depend on the sampled
    // direction), so that a walk that stops draws no direction. The random numbers are
    // drawn in the same order either way: the same paths as sampling first. The MIS
    // quantities carry the albedo-based continuation `cont` whichever roulette plays
    // (`transport::mis`, "Russian roulette"); the throughput divides by the one that
    // played, `q`.
    let cont = bsdf.continuation_prob();
    let q = match walk.roulette {
        Roulette::SmallVcm => cont,
        r => r.continuation(
            cont,
            walk.length,
            walk.throughput.max_element() * walk.rr_scale,
        ),
    };
    if rng.next_f32() > q {
        return (false, false);
    }
    let Some(s) = bsdf.sample(rnd) else {
        return (false, false);
    };
    // Divided by the selection only where there is one (a division is slow and sits on
    // the walk's critical path; by 1 it is exact, so this is the same arithmetic).
    let (pdf_fwd_w, pdf_rev_w) = if delta_only {
        (s.pdf_fwd_w / selection, s.pdf_rev_w / selection)
    } else {
        (s.pdf_fwd_w, s.pdf_rev_w)
    };
    let raw_fwd_w = pdf_fwd_w;
    let pdf_fwd_w = pdf_fwd_w * cont;
    let pdf_rev_w = pdf_rev_w * s.continuation_rev;
    let inv_pdf_fwd_w = 1.0 / pdf_fwd_w; // the one division of the step
    if let Scatter::Medium(_) = bsdf {
        walk.mis.scatter_medium(f, inv_pdf_fwd_w, pdf_rev_w);
        walk.specular_path = false;
    } else if s.lobe.is_delta() {
        walk.mis.scatter_specular(f, s.cos_gen);
    } else {
        walk.mis.scatter(f, s.cos_gen, inv_pdf_fwd_w, pdf_rev_w);
        walk.specular_path = false;
    }
    if q == cont {
        walk.throughput *= s.f * (s.cos_gen * inv_pdf_fwd_w);
    } else {
        walk.throughput *= s.f * (s.cos_gen / (raw_fwd_w * q));
    }
    walk.origin = position;
    walk.origin_normal = bsdf.normal();
    walk.medium = medium_towards(sides, walk.origin_normal, s.dir);
    walk.at_medium = matches!(bsdf, Scatter::Medium(_));
    walk.dir = s.dir;
    walk.length += 1;
    (true, s.lobe.is_delta())
}

/// The BSDF at surface hit `hit` for a walk travelling along `ray_dir`, with the
/// iteration's material terms (`None` at grazing directions).
#[inline(always)]
pub(super) fn surface_bsdf<'s>(
    it: &super::Iteration<'s>,
    hit: &crate::scene::Intersection,
    ray_dir: Vec3,
    transport: Transport,
) -> Option<Bsdf<'s>> {
    let m = hit.material as usize;
    let (material, terms) = (&it.scene.materials[m], &it.material_terms[m]);
    Bsdf::at_with(material, terms, ray_dir, &hit.shading(), transport)
}

/// The recorded form of a surface hit the walk reached along `in_dir` over `in_dist`.
#[inline(always)]
pub(super) fn surface_vertex(
    hit: &crate::scene::Intersection,
    in_dir: Vec3,
    in_dist: f32,
) -> PathVertex {
    PathVertex {
        kind: match hit.light {
            Some(light) => VertexKind::Light { light },
            None => VertexKind::Surface {
                material: hit.material,
            },
        },
        position: hit.point.position,
        normal: hit.point.normal,
        dir: Vec3::ZERO,
        delta: false,
        in_dir,
        in_dist,
    }
}

/// The recorded form of a medium vertex.
pub(super) fn medium_vertex(position: Vec3, medium: u32, in_dir: Vec3, in_dist: f32) -> PathVertex {
    PathVertex {
        kind: VertexKind::Medium { medium },
        position,
        normal: Vec3::ZERO,
        dir: Vec3::ZERO,
        delta: false,
        in_dir,
        in_dist,
    }
}

/// The recorded camera vertex z_0 for a connection from `p`.
pub(super) fn camera_vertex(camera: &Camera, p: Vec3) -> PathVertex {
    let position = match camera.projection {
        crate::camera::Projection::Perspective => camera.position,
        crate::camera::Projection::Orthographic => {
            p - camera.forward * (p - camera.position).dot(camera.forward)
        }
    };
    PathVertex {
        kind: VertexKind::Camera,
        position,
        normal: camera.forward,
        dir: camera.forward,
        delta: false,
        in_dir: Vec3::ZERO,
        in_dist: 0.0,
    }
}

/// [`Scene::occluded`], counted for observers that count events.
#[inline(always)]
pub(super) fn counted_occluded<O: Observer>(
    obs: &O,
    scene: &Scene,
    p: Vec3,
    n: Vec3,
    dir: Vec3,
    distance: f32,
) -> bool {
    if O::COUNT_EVENTS {
        obs.event(Event::ShadowRay);
    }
    scene.occluded(p, n, dir, distance)
}
