//! Stage 2 of an iteration [tech. rep. 2.3]: the camera sub-paths, one per pixel, and
//! the techniques joined to each of their vertices: emitter hits (s = 0), next event
//! estimation (s = 1), connections to the vertices of the pixel's light sub-path
//! (s > 1, t > 1), and merging with the stored light vertices within the radius (handed
//! to a [`Merger`], which runs it at once or later).

use crate::bsdf::Transport;
use crate::light::LightSampleContext;
use crate::math::rng::Rng;
use crate::math::{Rgb, Vec3};
use crate::scene::Scene;
use crate::transport::mis::{self, MisFactors, SubPathMis};
use crate::transport::observer::{
    Contribution, Event, Observer, PathVertex, Technique, VertexKind,
};
use crate::transport::scatter::{
    medium_code, medium_towards, surface_sides, MediumScatter, Scatter, SideMedia, NO_MEDIUM,
};
use crate::transport::segment::{self, Arrival};
use crate::transport::streams;
use crate::transport::techniques::{EmitterHit, Merging};

use super::light_pass::{LightPass, LightVertex};
use super::merging::{MergeSource, Merger, PendingMerge};
use super::walk::{counted_occluded, medium_vertex, scatter, surface_bsdf, surface_vertex, Walk};
use super::Iteration;

/// Stage 2: the camera sub-path of pixel `index` and everything joined to it; returns
/// the pixel's value as far as `merger` knows it (see [`Merger::end_path`]).
/// `connect_to` holds the vertices of the light sub-path assigned to this pixel; `light`
/// (when given) the light pass, for recorded paths; `merge_source` where merging finds
/// light vertices, each camera vertex's merges handed to `merger`.
/// Runs in the copy for the selected instruction set ([`crate::platform::isa`]).
pub fn trace_camera_path<'s, O: Observer, M: Merger<'s>>(
    it: &Iteration<'s>,
    connect_to: &[LightVertex],
    light: Option<&LightPass>,
    merge_source: Option<MergeSource<'_, 's>>,
    index: u32,
    merger: &mut M,
    obs: &O,
) -> Rgb {
    crate::platform::isa::dispatch(
        #[inline(always)]
        || trace_camera_path_in(it, connect_to, light, merge_source, index, merger, obs),
    )
}

/// [`trace_camera_path`] itself.
#[inline(always)]
fn trace_camera_path_in<'s, O: Observer, M: Merger<'s>>(
    it: &Iteration<'s>,
    connect_to: &[LightVertex],
    light: Option<&LightPass>,
    merge_source: Option<MergeSource<'_, 's>>,
    index: u32,
    merger: &mut M,
    obs: &O,
) -> Rgb {
    let scene = it.scene;
    let settings = it.settings;
    // The weight constants: the global radius's, or (per-pixel radius) this sub-path's,
    // fixed at its first non-specular vertex [tech. rep. 6.1].
    let mut factors = it.factors;
    let mut radius = it.radius;
    let mut radius_fixed = it.radii.is_global();
    let mut cone_distance = 0.0f32;
    let f = &mut factors;
    let t = &it.techniques;
    let cam = &scene.camera;
    let mut rng = Rng::new(
        settings.seed ^ streams::CAMERA,
        it.iteration as u64,
        index as u64,
    );
    let (x, y) = (index % cam.width, index / cam.width);
    // The raster position drawn from the reconstruction filter, and the weight of every
    // contribution of this sub-path (1 for the box), applied once each is formed
    // [`crate::filter`]. The MIS weights keep the pinhole pdf below.
    let (raster, filter_weight) = cam.filter.sample_raster(x, y, rng.next_vec2());
    // Whether this sub-path merges: the technique set, and the adaptive mix's mask at its
    // raster position; without, its paths' weights leave merging out.
    let merges = it.merges_at(raster);
    if !merges && it.masks_merging() {
        *f = it.factors_at(radius, false);
    }
    // z_0: the pinhole, or a point of the thin lens drawn here (no draw for a pinhole).
    let primary = cam.sample_ray(raster, || rng.next_vec2());
    let mut walk = Walk {
        origin: primary.origin,
        origin_normal: Vec3::ZERO,
        dir: primary.dir,
        throughput: Rgb::ONE,
        length: 1,
        // A lens point has the same density here as in light tracing's connections:
        // p0_connect / p0_trace = 1 [tech. rep. (56)].
        mis: SubPathMis::camera_start(f, cam.pdf_w(primary.dir)), // [tech. rep. (31)]
        finite_start: cam.is_finite(),
        specular_path: true,
        roulette: settings.roulette,
        rr_scale: 1.0,
        medium: scene.media.camera,
        at_medium: false,
    };
    let media = scene.has_media();
    let mut color = Rgb::ZERO;
    let ppm = t.merging == Merging::FirstNonSpecularUnweighted;
    if O::COUNT_EVENTS {
        obs.event(Event::CameraPath);
    }
    // z_0 .. z_{t-1}, recorded for observers that want whole paths.
    let mut history: Vec<PathVertex> = Vec::new();
    if O::RECORD_PATHS {
        history.push(PathVertex {
            kind: VertexKind::Camera,
            position: primary.origin,
            normal: cam.forward,
            dir: cam.forward,
            delta: false,
            in_dir: Vec3::ZERO,
            in_dist: 0.0,
        });
    }
    // Reports one contribution to the observer.
    let report = |technique,
                  s,
                  t,
                  weight,
                  value: Rgb,
                  light_path: &[PathVertex],
                  camera_path: &[PathVertex]| {
        if value != Rgb::ZERO {
            obs.contribution(&Contribution {
                technique,
                s,
                t,
                pixel: index,
                weight,
                value: value * filter_weight,
                light_path,
                camera_path,
            });
        }
    };

    loop {
        let ray = if walk.length == 1 {
            primary
        } else {
            Scene::spawn_ray(walk.origin, walk.origin_normal, walk.dir)
        };
        if O::COUNT_EVENTS {
            obs.event(Event::ClosestRay);
        }
        let traced = if media {
            Some(segment::trace(
                scene,
                ray,
                walk.origin,
                walk.medium,
                &mut rng,
            ))
        } else {
            None
        };
        let arrival = match &traced {
            Some(t) => t.arrival,
            None => match scene.intersect(&ray) {
                Some(h) => Arrival::Surface(h),
                None => Arrival::Escaped,
            },
        };
        let hit = match arrival {
            Arrival::Surface(h) => Some(h),
            Arrival::Medium { .. } => None,
            Arrival::Escaped => {
                // The environment light: s = 0 in solid-angle measure [tech. rep. 5.1].
                if let (true, Some(tr)) = (scene.background.is_some(), &traced) {
                    // Through media: their transmittance, and the distance pdfs in the
                    // weights (no geometric factor at infinity).
                    walk.throughput *= tr.weight;
                    walk.mis
                        .pass_media(f, tr.pdfs.forward(false), tr.pdfs.reverse(walk.at_medium));
                }
                if let Some(bg) = scene.background {
                    if walk.length >= settings.min_path_length && t.emitter_hit != EmitterHit::Off {
                        let (w, c) = emitter_contribution(it, f, &walk, bg, Vec3::ZERO, ray.dir);
                        let value = walk.throughput * c;
                        color += value;
                        if O::RECORD_PATHS {
                            history.push(PathVertex {
                                kind: VertexKind::Light { light: bg },
                                position: Vec3::ZERO,
                                normal: Vec3::ZERO,
                                dir: -ray.dir,
                                delta: false,
                                in_dir: ray.dir,
                                in_dist: f32::INFINITY,
                            });
                        }
                        report(
                            Technique::EmitterHit,
                            0,
                            walk.length + 1,
                            w,
                            value,
                            &[],
                            &history,
                        );
                    }
                }
                break;
            }
        };
        // The vertex's scattering, the media on its sides, and the distance to it.
        let (position, bsdf, sides, dist) = match (hit, &traced) {
            (Some(hit), None) => {
                let Some(b) = surface_bsdf(it, &hit, ray.dir, Transport::Radiance) else {
                    break;
                };
                walk.mis.arrive(
                    f,
                    hit.t,
                    b.cos_theta_fix(),
                    walk.length > 1 || walk.finite_start,
                );
                (
                    hit.point.position,
                    Scatter::Surface(b),
                    [NO_MEDIUM; 2],
                    hit.t,
                )
            }
            (Some(hit), Some(t)) => {
                let Some(b) = surface_bsdf(it, &hit, ray.dir, Transport::Radiance) else {
                    break;
                };
                walk.arrive_media(f, t, b.cos_theta_fix());
                let transition = scene.transition(hit.material);
                let sides = surface_sides(transition, hit.point.normal, b.normal(), walk.medium);
                (hit.point.position, Scatter::Surface(b), sides, t.dist)
            }
            (None, Some(t)) => {
                let (Arrival::Medium { position, point }, Some(m)) = (t.arrival, t.medium) else {
                    break;
                };
                let phase = scene.media.media[m as usize].phase();
                walk.arrive_media(f, t, 1.0);
                let sc = MediumScatter::new(&point, phase, ray.dir, m);
                (
                    position,
                    Scatter::Medium(sc),
                    [medium_code(Some(m)); 2],
                    t.dist,
                )
            }
            (None, None) => break,
        };
        if walk.throughput == Rgb::ZERO {
            break;
        }
        cone_distance += dist;
        if !radius_fixed && !bsdf.is_delta() {
            radius = it.pixel_radius(it.footprint(primary.dir, cone_distance));
            *f = it.factors_at(radius, merges);
            radius_fixed = true;
        }
        if O::RECORD_PATHS {
            history.push(match (hit, &bsdf) {
                (Some(hit), _) => surface_vertex(&hit, ray.dir, dist),
                (None, Scatter::Medium(m)) => medium_vertex(position, m.medium, ray.dir, dist),
                (None, Scatter::Surface(_)) => unreachable!("a surface vertex has a hit"),
            });
        }

        // s = 0: the camera sub-path hit an emitter.
        if let Some(light_id) = hit.and_then(|h| h.light) {
            if walk.length >= settings.min_path_length && t.emitter_hit != EmitterHit::Off {
                let (w, c) = emitter_contribution(it, f, &walk, light_id, position, ray.dir);
                let value = walk.throughput * c;
                color += value;
                report(
                    Technique::EmitterHit,
                    0,
                    walk.length + 1,
                    w,
                    value,
                    &[],
                    &history,
                );
            }
        }
        if walk.length >= settings.max_path_length {
            break;
        }

        if !bsdf.is_delta() {
            // s = 1: next event estimation.
            if t.next_event && walk.length + 1 >= settings.min_path_length {
                if let Some((w, c, y0)) =
                    next_event(obs, it, f, &walk, (position, sides), &bsdf, &mut rng)
                {
                    let value = walk.throughput * c;
                    color += value;
                    report(
                        Technique::NextEvent,
                        1,
                        walk.length + 1,
                        w,
                        value,
                        &[y0],
                        &history,
                    );
                }
            }
            // s > 1, t > 1: connect to the vertices of this pixel's light sub-path.
            if t.connection {
                for lv in connect_to {
                    let total = lv.length + 1 + walk.length;
                    if total < settings.min_path_length {
                        continue;
                    }
                    if total > settings.max_path_length {
                        break;
                    }
                    if let Some((w, c)) =
                        connect(obs, it, f, &walk, (position, sides), &bsdf, lv, &mut rng)
                    {
                        let value = walk.throughput * lv.throughput * c;
                        color += value;
                        report(
                            Technique::Connection,
                            lv.length + 1,
                            walk.length + 1,
                            w,
                            value,
                            light.map_or(&[][..], |l| l.history(lv)),
                            &history,
                        );
                    }
                }
            }
            // Vertex merging with every stored light vertex within the radius, now or
            // later, as the merger runs it.
            if let Some(source) = merge_source.filter(|_| merges) {
                let vertex = PendingMerge {
                    position,
                    bsdf,
                    throughput: walk.throughput,
                    length: walk.length,
                    mis: walk.mis,
                    radius,
                    factors: *f,
                    pixel: index,
                    filter_weight,
                };
                merger.merge(it, source, vertex, &history, obs);
            }
        }
        let (ok, delta) = scatter(
            f,
            &bsdf,
            sides,
            position,
            &mut walk,
            &mut rng,
            ppm && !bsdf.is_delta(),
        );
        if O::RECORD_PATHS {
            if let Some(v) = history.last_mut() {
                v.delta = delta;
            }
        }
        if !ok {
            break;
        }
    }
    merger.end_path(color * filter_weight)
}

/// Weight and (weighted) emission received by a camera sub-path travelling along `dir`
/// that hit light `light_id` at `hit` [tech. rep. (42), (43)]. The light's p0_connect is
/// the one next event estimation from the previous vertex (`walk.origin`) would have had.
#[inline(always)]
fn emitter_contribution(
    it: &Iteration,
    f: &MisFactors,
    walk: &Walk,
    light_id: u32,
    hit: Vec3,
    dir: Vec3,
) -> (f32, Rgb) {
    let scene = it.scene;
    let light = &scene.lights[light_id as usize];
    let Some(r) = light.radiance(&scene.sphere, walk.origin, hit, dir) else {
        return (0.0, Rgb::ZERO);
    };
    let w = match it.techniques.emitter_hit {
        EmitterHit::Off => 0.0,
        EmitterHit::SpecularPathsOnly => {
            if walk.specular_path {
                1.0
            } else {
                0.0
            }
        }
        EmitterHit::Weighted => {
            if walk.length == 1 {
                1.0 // directly visible: no other technique samples it
            } else {
                // P_sel as next event estimation from the previous vertex would have had
                // it, P_emit as a light sub-path has it (`transport::mis`).
                let from = LightSampleContext::new(walk.origin, walk.origin_normal);
                let pick = it.lights.next_event.pmf(from, light_id);
                let pick_emit = it.lights.emission.pmf(light_id);
                mis::emitter_hit_weight(
                    f,
                    &walk.mis,
                    r.direct_pdf_a * pick,
                    r.emission_pdf_w * pick_emit,
                )
            }
        }
    };
    (w, r.radiance * w)
}

/// s = 1: next event estimation [tech. rep. (44), (45)]. Returns the weight, the weighted
/// contribution without the camera throughput, and the light vertex y_0.
#[inline(always)]
fn next_event<O: Observer>(
    obs: &O,
    it: &Iteration,
    f: &MisFactors,
    walk: &Walk,
    (position, sides): (Vec3, SideMedia),
    bsdf: &Scatter,
    rng: &mut Rng,
) -> Option<(f32, Rgb, PathVertex)> {
    let scene = it.scene;
    let u_light = rng.next_f32();
    let u = rng.next_vec2();
    let receiver = LightSampleContext::new(position, bsdf.normal());
    let (light_id, pick) = it.lights.next_event.sample(receiver, u_light)?;
    let pick_emit = it.lights.emission.pmf(light_id);
    let light = &scene.lights[light_id as usize];
    let ill = light.illuminate(&scene.sphere, position, u)?;
    let e = bsdf.evaluate(ill.dir_to_light)?;
    let cont = bsdf.continuation_prob();
    // A delta light can never be hit by BSDF sampling.
    let bsdf_fwd_w = if light.is_delta() {
        0.0
    } else {
        e.pdf_fwd_w * cont
    };
    let bsdf_rev_w = e.pdf_rev_w * e.continuation_rev;
    let inv_direct_pdf_w = 1.0 / (ill.direct_pdf_w * pick); // for the weight and the estimate
                                                            // Through media: the transmittance, and both walks' distance pdfs of the segment.
    let (tr, dist_fwd, dist_rev) = if scene.has_media() {
        let dir = ill.dir_to_light;
        let n = bsdf.normal();
        let start = medium_towards(sides, n, dir);
        let (tr, runs) = segment::transmit(scene, position, n, dir, ill.distance, start, rng)?;
        let at_medium = matches!(bsdf, Scatter::Medium(_));
        (Some(tr), runs.forward(false), runs.reverse(at_medium))
    } else {
        (None, 1.0, 1.0)
    };
    let w = mis::next_event_weight(
        f,
        &walk.mis,
        bsdf_fwd_w * dist_fwd,
        bsdf_rev_w,
        inv_direct_pdf_w,
        ill.emission_pdf_w * pick_emit * dist_rev,
        ill.cos_at_light,
        e.cos_gen,
        bsdf.site(),
    );
    let contrib = ill.radiance * e.f * (w * e.cos_gen * inv_direct_pdf_w);
    let contrib = match tr {
        Some(tr) => {
            if O::COUNT_EVENTS {
                obs.event(Event::ShadowRay);
            }
            contrib * tr
        }
        None => contrib,
    };
    if contrib == Rgb::ZERO
        || tr.is_none()
            && counted_occluded(
                obs,
                scene,
                position,
                bsdf.normal(),
                ill.dir_to_light,
                ill.distance,
            )
    {
        return None;
    }
    let y0_position = if ill.distance.is_finite() {
        position + ill.dir_to_light * ill.distance
    } else {
        Vec3::ZERO
    };
    let y0 = PathVertex {
        kind: VertexKind::Light { light: light_id },
        position: y0_position,
        normal: light.surface_normal(y0_position),
        dir: -ill.dir_to_light,
        delta: false,
        in_dir: Vec3::ZERO,
        in_dist: 0.0,
    };
    Some((w, contrib, y0))
}

/// s > 1, t > 1: connects camera vertex `position` to light vertex `lv`
/// [tech. rep. (40), (41)]. Returns the weight and the weighted contribution without the
/// two throughputs.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn connect<O: Observer>(
    obs: &O,
    it: &Iteration,
    f: &MisFactors,
    walk: &Walk,
    (position, sides): (Vec3, SideMedia),
    bsdf: &Scatter,
    lv: &LightVertex,
    rng: &mut Rng,
) -> Option<(f32, Rgb)> {
    let to_light = lv.position - position;
    let dist2 = to_light.length_squared();
    let dist = dist2.sqrt();
    // Also rejects NaN.
    if dist.is_nan() || dist <= 0.0 {
        return None;
    }
    // One division for the direction and the three conversions by dist^2.
    let inv_dist = 1.0 / dist;
    let dir = to_light * inv_dist;
    let inv_dist2 = inv_dist * inv_dist;
    let ce = bsdf.evaluate(dir)?;
    let le = lv.bsdf.evaluate(-dir)?;
    let camera_cont = bsdf.continuation_prob();
    let light_cont = lv.bsdf.continuation_prob();
    // pdf_w_to_a [tech. rep. (4)] with the reciprocal of dist^2.
    let camera_fwd_a = ce.pdf_fwd_w * camera_cont * le.cos_gen.abs() * inv_dist2;
    let light_fwd_a = le.pdf_fwd_w * light_cont * ce.cos_gen.abs() * inv_dist2;
    // Through media: the transmittance, and each walk's distance pdf of reaching the
    // other's vertex.
    let (tr, dist_camera, dist_light) = if it.scene.has_media() {
        let n = bsdf.normal();
        let start = medium_towards(sides, n, dir);
        let (tr, runs) = segment::transmit(it.scene, position, n, dir, dist, start, rng)?;
        let light_in_medium = matches!(lv.bsdf, Scatter::Medium(_));
        let camera_in_medium = matches!(bsdf, Scatter::Medium(_));
        (
            Some(tr),
            runs.forward(light_in_medium),
            runs.reverse(camera_in_medium),
        )
    } else {
        (None, 1.0, 1.0)
    };
    let w = mis::connection_weight(
        f,
        &lv.mis,
        &walk.mis,
        camera_fwd_a * dist_camera,
        light_fwd_a * dist_light,
        le.pdf_rev_w * le.continuation_rev,
        ce.pdf_rev_w * ce.continuation_rev,
        [lv.bsdf.site(), bsdf.site()],
    );
    let g = le.cos_gen * ce.cos_gen * inv_dist2;
    let contrib = ce.f * le.f * (w * g);
    if let Some(tr) = tr {
        if O::COUNT_EVENTS {
            obs.event(Event::ShadowRay);
        }
        let contrib = contrib * tr;
        return (contrib != Rgb::ZERO).then_some((w, contrib));
    }
    if contrib == Rgb::ZERO || counted_occluded(obs, it.scene, position, bsdf.normal(), dir, dist) {
        return None;
    }
    Some((w, contrib))
}
