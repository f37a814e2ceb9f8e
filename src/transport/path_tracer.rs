//! Path tracing with next event estimation, combined with BSDF sampling by multiple
//! importance sampling (the power heuristic with exponent `Settings::mis_power`; 1 is
//! the balance heuristic).
//!
//! Path lengths count segments: a directly visible light has length 1. Russian roulette
//! follows `Settings::roulette`; lights are chosen by the [`PathTracer`]'s sampler, of the
//! kind `Settings::light_sampler` names. Surfaces that emit and reflect (the furnace) add
//! their emission and scatter on.
//!
//! In scenes with media the walk samples free flights ([`super::segment::trace`]):
//! medium vertices scatter with the phase function and run next event estimation as
//! surfaces do, shadow rays carry the transmittance through every medium and boundary,
//! and a BSDF- or phase-sampled direction's pdf includes the probability of passing the
//! media to the light it reaches (the same quantity for both techniques, so the weights
//! still sum to one).

use crate::bsdf::{Bsdf, Transport};
use crate::light::{LightSampleContext, LightSampler};
use crate::math::rng::Rng;
use crate::math::{pdf_a_to_w, Rgb, Vec3};
use crate::scene::Scene;

use super::mis::power_heuristic;
use super::scatter::{MediumScatter, Scatter};
use super::segment::{self, Arrival};
use super::{streams, Settings};

/// The path tracer of a render: its scene and the light sampler of its next event
/// estimation, built once.
pub struct PathTracer<'s> {
    scene: &'s Scene,
    sampler: LightSampler,
}

impl<'s> PathTracer<'s> {
    /// The path tracer of `scene` with the light sampler `settings` names.
    pub fn new(scene: &'s Scene, settings: &Settings) -> PathTracer<'s> {
        PathTracer {
            scene,
            sampler: LightSampler::new(settings.light_sampler, &scene.lights, &scene.sphere),
        }
    }

    /// Whether this is the path tracer of `scene` with the sampler `settings` names (the
    /// scene is borrowed while the tracer lives, so an equal address is the same scene).
    pub fn is_for(&self, scene: &Scene, settings: &Settings) -> bool {
        std::ptr::eq(self.scene, scene) && self.sampler.kind() == settings.light_sampler
    }

    /// [`sample_pixel_in`] in the copy for the selected instruction set
    /// ([`crate::platform::isa`]).
    pub fn sample_pixel(&self, settings: &Settings, iteration: u32, x: u32, y: u32) -> Rgb {
        let (scene, sampler) = (self.scene, &self.sampler);
        crate::platform::isa::dispatch(
            #[inline(always)]
            || sample_pixel_in(scene, sampler, settings, iteration, x, y, &mut 0),
        )
    }

    /// [`PathTracer::sample_pixel`], and the number of rays the sample traced (closest
    /// hits, free flights and shadow rays): the adaptive mix's cost model counts them.
    pub fn sample_pixel_counted(
        &self,
        settings: &Settings,
        iteration: u32,
        x: u32,
        y: u32,
    ) -> (Rgb, u32) {
        let (scene, sampler) = (self.scene, &self.sampler);
        let mut rays = 0;
        let c = crate::platform::isa::dispatch(
            #[inline(always)]
            || sample_pixel_in(scene, sampler, settings, iteration, x, y, &mut rays),
        );
        (c, rays)
    }
}

/// One path-traced sample for pixel `(x, y)`, its position drawn from the camera's
/// reconstruction filter.
#[inline(always)]
fn sample_pixel_in(
    scene: &Scene,
    sampler: &LightSampler,
    settings: &Settings,
    iteration: u32,
    x: u32,
    y: u32,
    rays: &mut u32,
) -> Rgb {
    let cam = &scene.camera;
    let index = (y * cam.width + x) as u64;
    let mut rng = Rng::new(settings.seed ^ streams::CAMERA, iteration as u64, index);
    // The raster position drawn from the reconstruction filter, and the weight of the
    // sample's contribution (1 for the box) [`crate::filter`].
    let (raster, filter_weight) = cam.filter.sample_raster(x, y, rng.next_vec2());
    // From the pinhole, or a point of the thin lens drawn here.
    let mut ray = cam.sample_ray(raster, || rng.next_vec2());
    let beta = settings.mis_power;
    // The vertex the ray left (next event estimation from it would have chosen a light
    // point with a density that may depend on it: spheres).
    let mut from = ray.origin;
    // Its geometric normal (zero at the camera), for receiver-dependent light selection.
    let mut from_normal = Vec3::ZERO;

    let mut throughput = Rgb::ONE;
    let mut color = Rgb::ZERO;
    // Solid-angle pdf of the last BSDF sample, and whether it was a delta lobe (no MIS).
    let mut last_pdf_w = 1.0f32;
    let mut last_delta = true;
    let mut length = 1u32;
    let media = scene.has_media();
    // The medium the walk is in (scenes with media).
    let mut medium = scene.media.camera;
    loop {
        *rays += 1;
        // The next vertex, and the distance to it (along null boundaries too).
        let (arrival, dist) = if media {
            let tr = segment::trace(scene, ray, from, medium, &mut rng);
            throughput *= tr.weight;
            medium = tr.medium;
            // Hitting a light through media: the BSDF technique passed every run.
            last_pdf_w *= tr.pdfs.forward(false);
            if throughput == Rgb::ZERO {
                break;
            }
            (tr.arrival, tr.dist)
        } else {
            match scene.intersect(&ray) {
                Some(h) => (Arrival::Surface(h), h.t),
                None => (Arrival::Escaped, f32::INFINITY),
            }
        };
        let hit = match arrival {
            Arrival::Surface(hit) => Some(hit),
            Arrival::Medium { .. } => None,
            Arrival::Escaped => {
                // Escaped: the environment light, if any.
                if let Some(bg) = scene.background {
                    if length >= settings.min_path_length {
                        let light = &scene.lights[bg as usize];
                        if let Some(r) = light.radiance(&scene.sphere, from, Vec3::ZERO, ray.dir) {
                            let w = if length > 1 && !last_delta {
                                power_heuristic(
                                    last_pdf_w,
                                    r.direct_pdf_a
                                        * sampler
                                            .pmf(LightSampleContext::new(from, from_normal), bg),
                                    beta,
                                )
                            } else {
                                1.0
                            };
                            color += throughput * r.radiance * w;
                        }
                    }
                }
                break;
            }
        };

        // Emission of a hit area light, weighted against next event estimation.
        if let Some((hit, light_id)) = hit.and_then(|h| Some((h, h.light?))) {
            if length >= settings.min_path_length {
                let light = &scene.lights[light_id as usize];
                let hit_at = hit.point.position;
                if let Some(r) = light.radiance(&scene.sphere, from, hit_at, ray.dir) {
                    let w = if length > 1 && !last_delta {
                        let cos = hit.point.normal.dot(-ray.dir);
                        let light_pdf_w = pdf_a_to_w(r.direct_pdf_a, dist, cos)
                            * sampler.pmf(LightSampleContext::new(from, from_normal), light_id);
                        power_heuristic(last_pdf_w, light_pdf_w, beta)
                    } else {
                        1.0
                    };
                    color += throughput * r.radiance * w;
                }
            }
        }
        if length >= settings.max_path_length {
            break;
        }
        let (bsdf, p, n) = match (hit, arrival) {
            (Some(hit), _) => {
                let material = &scene.materials[hit.material as usize];
                let Some(b) = Bsdf::at(material, ray.dir, &hit.shading(), Transport::Radiance)
                else {
                    break;
                };
                (Scatter::Surface(b), hit.point.position, hit.point.normal)
            }
            (None, Arrival::Medium { position, point }) => {
                let m = medium.unwrap_or_else(|| unreachable!("a medium vertex has a medium"));
                let phase = scene.media.media[m as usize].phase();
                let sc = MediumScatter::new(&point, phase, ray.dir, m);
                (Scatter::Medium(sc), position, Vec3::ZERO)
            }
            (None, _) => break,
        };
        // The media on either side of a surface that separates two.
        let transition = hit.and_then(|h| scene.transition(h.material));
        let medium_towards = |dir: Vec3| match transition {
            Some(t) => t.towards(dir, n),
            None => medium,
        };
        // The roulette's continuation here: known exactly to both techniques that meet
        // at this vertex (BSDF sampling and next event estimation), so the weights carry
        // it whichever roulette is used.
        let cont = settings.roulette.continuation(
            bsdf.continuation_prob(),
            length,
            throughput.max_element(),
        );
        if cont == 0.0 {
            break;
        }

        // Next event estimation.
        if !bsdf.is_delta() && length + 1 >= settings.min_path_length {
            let u_light = rng.next_f32();
            let u = rng.next_vec2();
            let selected = sampler.sample(LightSampleContext::new(p, n), u_light);
            if let Some(((light_id, pick), ill)) = selected.and_then(|(l, pick)| {
                let ill = scene.lights[l as usize].illuminate(&scene.sphere, p, u)?;
                Some(((l, pick), ill))
            }) {
                let light = &scene.lights[light_id as usize];
                if let Some(e) = bsdf.evaluate(ill.dir_to_light) {
                    *rays += 1;
                    if media {
                        // Visibility and transmittance through media and boundaries.
                        let dir = ill.dir_to_light;
                        let start = medium_towards(dir);
                        if let Some((tr, runs)) =
                            segment::transmit(scene, p, n, dir, ill.distance, start, &mut rng)
                        {
                            let w = if light.is_delta() {
                                1.0
                            } else {
                                let bsdf_pdf = e.pdf_fwd_w * cont * runs.forward(false);
                                power_heuristic(ill.direct_pdf_w * pick, bsdf_pdf, beta)
                            };
                            let c = ill.radiance * e.f * tr * (w * e.cos_gen)
                                / (pick * ill.direct_pdf_w);
                            color += throughput * c;
                        }
                    } else {
                        let w = if light.is_delta() {
                            1.0
                        } else {
                            power_heuristic(ill.direct_pdf_w * pick, e.pdf_fwd_w * cont, beta)
                        };
                        let contrib =
                            ill.radiance * e.f * (w * e.cos_gen / (pick * ill.direct_pdf_w));
                        if contrib != Rgb::ZERO
                            && !scene.occluded(p, n, ill.dir_to_light, ill.distance)
                        {
                            color += throughput * contrib;
                        }
                    }
                }
            }
        }

        // Continue the walk.
        let Some(s) = bsdf.sample(rng.next_vec3()) else {
            break;
        };
        if cont < 1.0 && rng.next_f32() >= cont {
            break;
        }
        let pdf = s.pdf_fwd_w * cont;
        last_pdf_w = pdf;
        last_delta = s.lobe.is_delta();
        throughput *= s.f * (s.cos_gen / pdf);
        if media {
            medium = medium_towards(s.dir);
        }
        ray = Scene::spawn_ray(p, n, s.dir);
        from = p;
        from_normal = n;
        length += 1;
    }
    // The filter's weight, once the contributions are formed.
    color * filter_weight
}
