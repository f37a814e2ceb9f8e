//! All MIS arithmetic of the VCM family, one small function per quantity of the
//! technical report ("Implementing Vertex Connection and Merging", Georgiev 2012).
//!
//! Each sub-path vertex carries three floats [tech. rep. 4.1]. We keep them in the
//! radius-independent form of section 6.1: `d_vcm` and `c_vc`, `c_vm` [tech. rep.
//! (56)-(61)], from which `d_vc` and `d_vm` follow for whatever merging radius the camera
//! sub-path that uses the vertex has [tech. rep. (62), (63)]. With one global radius this
//! is the same arithmetic as (31)-(36) regrouped; it is what lets stored light vertices
//! serve camera sub-paths with per-pixel radii, and serve the next iteration (with its
//! smaller radius) in the memory-efficient variant. They are set up when a sub-path starts ([`SubPathMis::light_start`],
//! [`SubPathMis::camera_start`]), completed when the next vertex is found
//! ([`SubPathMis::arrive`]) and advanced when the walk scatters
//! ([`SubPathMis::scatter`], [`SubPathMis::scatter_specular`]). Full-path weights are
//! formed from the two vertices being joined (`*_weight` functions, eq. (37)).
//!
//! Every pdf ratio passes through [`MisFactors::mis`], which raises it to the power
//! `beta` of the power heuristic [tech. rep. (12)] (`beta = 1`: the balance heuristic).
//! Technique families are switched off by zeroing their factor [tech. rep. 5.5, 5.6]:
//! `vm_weight = mis(eta_vcm)` is 0 without merging (BPT), `vc_weight = mis(1 / eta_vcm)` is
//! 0 without connections (BPM).

/// The constants of one iteration's weights.
#[derive(Clone, Copy, Debug)]
pub struct MisFactors {
    /// Exponent of the power heuristic.
    pub beta: f32,
    /// Number of light sub-paths n_light (= n_VM; the light-to-camera technique's count).
    pub n_light: f32,
    /// 1 / n_light.
    pub inv_n_light: f32,
    /// mis(eta_vcm), or 0 when merging is off.
    pub vm_weight: f32,
    /// mis(1 / eta_vcm), or 0 when connections are off.
    pub vc_weight: f32,
    /// 1 / (pi r^2 n_light): normalisation of a merged contribution.
    pub vm_normalization: f32,
}

/// eta_VCM = (n_VM / n_VC) pi r^2 [tech. rep. (20)], with n_VC = 1 (one light sub-path is
/// connected to each camera sub-path) and n_VM = n_light.
#[inline]
pub fn eta_vcm(n_light: f32, radius: f32) -> f32 {
    n_light * std::f32::consts::PI * radius * radius // [tech. rep. (20)]
}

impl MisFactors {
    pub fn new(
        beta: f32,
        n_light: f32,
        radius: f32,
        connection: bool,
        merging: bool,
    ) -> MisFactors {
        let eta = eta_vcm(n_light, radius);
        let mut f = MisFactors {
            beta,
            n_light,
            inv_n_light: 1.0 / n_light,
            vm_weight: 0.0,
            vc_weight: 0.0,
            vm_normalization: 1.0 / (std::f32::consts::PI * radius * radius * n_light),
        };
        f.vm_weight = if merging { f.mis(eta) } else { 0.0 }; // [tech. rep. 5.5]
        f.vc_weight = if connection { f.mis(1.0 / eta) } else { 0.0 }; // [tech. rep. 5.6]
        f
    }

    /// A pdf ratio raised to the power-heuristic exponent [tech. rep. (12)].
    #[inline]
    pub fn mis(&self, x: f32) -> f32 {
        if self.beta == 1.0 {
            x
        } else {
            x.powf(self.beta)
        }
    }
}

/// The three MIS quantities of a sub-path vertex, in the radius-independent form
/// [tech. rep. 6.1].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SubPathMis {
    pub d_vcm: f32,
    pub c_vc: f32,
    pub c_vm: f32,
}

impl SubPathMis {
    /// A light sub-path leaves its light: the parts of [tech. rep. (56)-(58)] known
    /// before the first hit, or (48)-(50) for delta lights. Pdfs include the
    /// light-selection probability: `direct_pdf` is p0_connect (area, or solid angle for
    /// the background), `emission_pdf_w` is p0_trace times the direction pdf.
    #[inline]
    pub fn light_start(
        f: &MisFactors,
        direct_pdf: f32,
        emission_pdf_w: f32,
        cos_at_light: f32,
        is_delta: bool,
        is_finite: bool,
    ) -> SubPathMis {
        let d_vcm = f.mis(direct_pdf / emission_pdf_w); // [tech. rep. (56)], (48)
        let c_vc = if is_delta {
            0.0 // [tech. rep. (49)]
        } else {
            // g_0 reverse: the cosine at the light; 1 for lights at infinity [tech. rep. 5.1]
            let cos = if is_finite { cos_at_light } else { 1.0 };
            f.mis(cos / emission_pdf_w) // [tech. rep. (57)]
        };
        SubPathMis {
            d_vcm,
            c_vc,
            c_vm: 0.0, // [tech. rep. (58)], (50)
        }
    }

    /// [`SubPathMis::light_start`] for a light whose p0_connect depends on the receiving
    /// point (a sphere sampled by cone from outside): d_VCM of (56) is p0_connect(y0 | y1)
    /// / p0_trace, and y1 is not known when the sub-path starts. This is `light_start`
    /// with p0_connect = 1, so d_vcm = 1 / p0_trace, and
    /// [`SubPathMis::complete_light_start`] multiplies p0_connect(y0 | y1) in once y1 is
    /// found. The order does not matter: (59) only multiplies d_vcm by dist^2 / |cos_y1|,
    /// so at y1 both orders give p0_connect(y0 | y1) dist^2 / (p0_trace |cos_y1|), the
    /// ratio the weights (38), (40), (46) need at y1: next event estimation from y1 (s = 1)
    /// would have picked y0 with p0_connect(y0 | y1), the light walk with p0_trace.
    #[inline]
    pub fn light_start_deferred(
        f: &MisFactors,
        emission_pdf_w: f32,
        cos_at_light: f32,
        is_finite: bool,
    ) -> SubPathMis {
        // [tech. rep. (56)] with p0_connect pending; (57), (58) as for any finite light.
        Self::light_start(f, 1.0, emission_pdf_w, cos_at_light, false, is_finite)
    }

    /// Completes [`SubPathMis::light_start_deferred`] at y1: `direct_pdf_a` is
    /// p0_connect(y0 | y1) per unit area, with the light-selection probability
    /// [tech. rep. (56)].
    #[inline]
    pub fn complete_light_start(&mut self, f: &MisFactors, direct_pdf_a: f32) {
        self.d_vcm *= f.mis(direct_pdf_a); // [tech. rep. (56)]
    }

    /// A camera sub-path leaves the camera, which chose its direction with solid-angle pdf
    /// `camera_pdf_w` (or positional density, orthographic) [tech. rep. (56)-(58)].
    #[inline]
    pub fn camera_start(f: &MisFactors, camera_pdf_w: f32) -> SubPathMis {
        SubPathMis {
            d_vcm: f.mis(f.n_light / camera_pdf_w), // [tech. rep. (56)]
            c_vc: 0.0,                              // [tech. rep. (57)]
            c_vm: 0.0,                              // [tech. rep. (58)]
        }
    }

    /// Completes the quantities at a newly found vertex: the forward pdf's conversion to
    /// area measure, dist^2 / |cos| [tech. rep. (4)]. `distance_factor` is false for the
    /// first segment of paths that start at infinity (lights at infinity, orthographic
    /// cameras), whose pdfs stay in solid-angle measure [tech. rep. 5.1, 5.2].
    #[inline]
    pub fn arrive(&mut self, f: &MisFactors, dist: f32, cos_fix: f32, distance_factor: bool) {
        if distance_factor {
            self.d_vcm *= f.mis(dist * dist); // [tech. rep. (59)]: 1 / p_i, area measure
        }
        let inv_cos = 1.0 / f.mis(cos_fix.abs());
        self.d_vcm *= inv_cos; // [tech. rep. (56), (59)]
        self.c_vc *= inv_cos; // [tech. rep. (57), (60)]
        self.c_vm *= inv_cos; // [tech. rep. (58), (61)]
    }

    /// The walk sampled a non-specular direction with pdf `1 / inv_pdf_fwd_w` (the walk
    /// divides by it too: one division for both), the reverse direction's pdf being
    /// `pdf_rev_w`, both including Russian roulette; `cos_out` is the cosine at this vertex
    /// towards the new direction. Parts of [tech. rep. (59)-(61)] known now.
    #[inline]
    pub fn scatter(&mut self, f: &MisFactors, cos_out: f32, inv_pdf_fwd_w: f32, pdf_rev_w: f32) {
        let inv_fwd = inv_pdf_fwd_w;
        let g_over_p = f.mis(cos_out * inv_fwd);
        let rev = f.mis(pdf_rev_w);
        self.c_vc = g_over_p * (self.d_vcm + rev * self.c_vc); // [tech. rep. (60)]
        self.c_vm = g_over_p * (1.0 + rev * self.c_vm); // [tech. rep. (61)]
        self.d_vcm = f.mis(inv_fwd); // [tech. rep. (59)]
    }

    /// The walk sampled a specular lobe: forward and reverse selection probabilities are
    /// equal and cancel [tech. rep. (52)], so only the cosine remains [tech. rep. (53)-(55)].
    #[inline]
    pub fn scatter_specular(&mut self, f: &MisFactors, cos_out: f32) {
        self.d_vcm = 0.0; // [tech. rep. (53)]
        self.c_vc *= f.mis(cos_out); // [tech. rep. (54)]
        self.c_vm *= f.mis(cos_out); // [tech. rep. (55)]
    }

    /// d_VC for the radius of `f` [tech. rep. (62)] (the VM term vanishes without merging).
    #[inline]
    pub fn d_vc(&self, f: &MisFactors) -> f32 {
        self.c_vc + f.vm_weight * self.c_vm // [tech. rep. (62)]
    }

    /// d_VM for the radius of `f` [tech. rep. (63)] (the VC term vanishes without
    /// connections).
    #[inline]
    pub fn d_vm(&self, f: &MisFactors) -> f32 {
        f.vc_weight * self.c_vc + self.c_vm // [tech. rep. (63)]
    }
}

/// The full-path weight from the two partial weights [tech. rep. (37)].
#[inline]
pub fn full_weight(w_light: f32, w_camera: f32) -> f32 {
    1.0 / (w_light + 1.0 + w_camera) // [tech. rep. (37)]
}

/// Weight of a camera sub-path that hit an emitter (s = 0). `direct_pdf_a` and
/// `emission_pdf_w` include the light-selection probability [tech. rep. (42), (43)].
#[inline]
pub fn emitter_hit_weight(
    f: &MisFactors,
    camera: &SubPathMis,
    direct_pdf_a: f32,
    emission_pdf_w: f32,
) -> f32 {
    // Partial light weight is 0 [tech. rep. (42)].
    let w_camera = f.mis(direct_pdf_a) * camera.d_vcm + f.mis(emission_pdf_w) * camera.d_vc(f); // [tech. rep. (43)]
    full_weight(0.0, w_camera)
}

/// Weight of next event estimation (s = 1).
/// - `bsdf_fwd_w`: camera BSDF pdf towards the light times continuation (0 for delta
///   lights, which cannot be hit),
/// - `bsdf_rev_w`: camera BSDF reverse pdf times continuation,
/// - `inv_direct_pdf_w`: 1 / the light's direct pdf (solid angle, with the selection
///   probability; the caller divides its contribution by it too: one division for both),
/// - `emission_pdf_w`, `cos_at_light`: from the light, the former with selection
///   probability,
/// - `cos_to_light`: cosine at the camera vertex.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn next_event_weight(
    f: &MisFactors,
    camera: &SubPathMis,
    bsdf_fwd_w: f32,
    bsdf_rev_w: f32,
    inv_direct_pdf_w: f32,
    emission_pdf_w: f32,
    cos_at_light: f32,
    cos_to_light: f32,
) -> f32 {
    // p_0 reverse / p0_connect as a ratio of solid-angle pdfs at the camera vertex: the
    // light's distance and cosine cancel [tech. rep. (44)].
    let w_light = f.mis(bsdf_fwd_w * inv_direct_pdf_w); // [tech. rep. (44)]
                                                        // (p0_trace / p0_connect) p_{t-1} reverse = emission_pdf_a * g / direct_pdf_a
    let ratio = emission_pdf_w * cos_to_light * inv_direct_pdf_w / cos_at_light;
    let w_camera = f.mis(ratio) * (f.vm_weight + camera.d_vcm + camera.d_vc(f) * f.mis(bsdf_rev_w)); // [tech. rep. (45)]
    full_weight(w_light, w_camera)
}

/// Weight of connecting light vertex y_{s-1} to camera vertex z_{t-1} (s, t > 1).
/// `camera_fwd_a`: area pdf of the camera BSDF generating the light vertex;
/// `light_fwd_a`: area pdf of the light BSDF generating the camera vertex; the reverse
/// pdfs are each vertex's own solid-angle reverse pdfs (with continuation).
#[inline]
pub fn connection_weight(
    f: &MisFactors,
    light: &SubPathMis,
    camera: &SubPathMis,
    camera_fwd_a: f32,
    light_fwd_a: f32,
    light_rev_w: f32,
    camera_rev_w: f32,
) -> f32 {
    let w_light =
        f.mis(camera_fwd_a) * (f.vm_weight + light.d_vcm + light.d_vc(f) * f.mis(light_rev_w)); // [tech. rep. (40)]
    let w_camera =
        f.mis(light_fwd_a) * (f.vm_weight + camera.d_vcm + camera.d_vc(f) * f.mis(camera_rev_w)); // [tech. rep. (41)]
    full_weight(w_light, w_camera)
}

/// Weight of connecting light vertex y_{s-1} to the camera (t = 1). `camera_pdf_a`: area
/// density of the camera sampling this vertex; `light_rev_w`: the light vertex's reverse
/// pdf towards its predecessor (with continuation).
#[inline]
pub fn light_to_camera_weight(
    f: &MisFactors,
    light: &SubPathMis,
    camera_pdf_a: f32,
    light_rev_w: f32,
) -> f32 {
    // n_light divides: it is the number of samples this technique takes.
    let w_light = f.mis(camera_pdf_a * f.inv_n_light)
        * (f.vm_weight + light.d_vcm + light.d_vc(f) * f.mis(light_rev_w)); // [tech. rep. (46)]
    full_weight(w_light, 0.0) // [tech. rep. (47)]
}

/// Weight of merging light vertex y_{s-1} with camera vertex z_{t-1} (s, t > 1).
/// `camera_fwd_w`: camera BSDF pdf of the light vertex's incoming direction (camera
/// continuation); `camera_rev_w`: the reverse, with the *light* vertex's continuation,
/// which would govern the light walk had it continued.
#[inline]
pub fn merge_weight(
    f: &MisFactors,
    light: &SubPathMis,
    camera: &SubPathMis,
    camera_fwd_w: f32,
    camera_rev_w: f32,
) -> f32 {
    let w_light = light.d_vcm * f.vc_weight + light.d_vm(f) * f.mis(camera_fwd_w); // [tech. rep. (38)]
    let w_camera = camera.d_vcm * f.vc_weight + camera.d_vm(f) * f.mis(camera_rev_w); // [tech. rep. (39)]
    full_weight(w_light, w_camera)
}
