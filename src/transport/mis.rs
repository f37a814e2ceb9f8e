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
//! The power heuristic [tech. rep. (12)] raises every pdf ratio to the power `beta`
//! (`beta = 1`: the balance heuristic). Raised that way, ratios overflow f32 (and f64) for
//! large `beta`: 10^50 is already out of range. So each quantity is carried as its
//! gamma-th root, gamma = max(1, beta) (the *carried form*):
//! - `beta <= 1` (gamma = 1): the report's quantity itself, every ratio raised to `beta`
//!   ([`MisFactors::ratio`]) and sums added ([`MisFactors::sum`]). A power below one
//!   brings a ratio closer to 1, so nothing overflows that the balance heuristic keeps
//!   finite. At `beta = 1` this is the arithmetic of (31)-(63) unchanged.
//! - `beta > 1` (gamma = beta): the beta-th root. A product of powered ratios is then the
//!   product of the raw ratios, and a sum of powered terms a beta-norm, computed with its
//!   largest term m factored out, m (sum (x_i / m)^beta)^(1/beta) ([`MisFactors::sum`]):
//!   every carried value lies between the largest raw term and the number of terms times
//!   it, as finite as the balance heuristic's.
//!
//! The full-path weight 1 / (1 + w_light + w_camera) [tech. rep. (37)] comes out of the
//! carried partial weights W (w = W^gamma) as (1/m)^beta / ((1/m)^beta + (W_light/m)^beta +
//! (W_camera/m)^beta) with m = max(1, W_light, W_camera) ([`full_weight`]): every term is
//! at most 1, the denominator at least 1.
//!
//! # Light selection that depends on the receiver
//! Next event estimation from a vertex x with geometric normal n chooses light l with
//! P_sel(l | x, n) (`light::selection`; with the light BVH it depends on x and n), then a
//! point y of it with p_connect(y | x) (per unit area). A light sub-path chooses its light
//! with P_emit(l), independent of any receiver, and y0 with p_trace(y0). So, for a light
//! vertex y0 and the vertex x next to it on a full path,
//!
//!   p0_connect(y0 | x) = P_sel(l | x, n_x) p_connect(y0 | x),
//!   p0_trace(y0)       = P_emit(l) p_trace(y0),
//!
//! and these are the two pdfs the report's weights use for the light end of a path
//! [tech. rep. (42)-(45), (56)]. They enter the recursive quantities in three places:
//! 1. **The light sub-path's d_VCM at y1** [tech. rep. (56), (59)]: d_VCM(y1) =
//!    p0_connect(y0 | y1) dist^2 / (p0_trace |cos_y1|): next event estimation *from y1*
//!    would have chosen y0 with P_sel(l | y1, n_y1). y1 is unknown when the sub-path
//!    leaves the light, so the walk starts with p0_connect = 1
//!    ([`SubPathMis::light_start_deferred`]) and multiplies P_sel(l | y1, n_y1)
//!    p_connect(y0 | y1) in at y1 ([`SubPathMis::complete_light_start`]): (59) only
//!    multiplies d_vcm, so the order does not matter. This is the same completion that
//!    cone-sampled sphere lights need; a receiver-independent selection (`power`,
//!    `uniform`) needs none and keeps (56) as it was.
//! 2. **A camera sub-path that hits an emitter** (s = 0) [tech. rep. (43)]: the ratio
//!    p0_connect / p_{t-1} uses P_sel(l | z_prev, n_prev) for the *previous camera vertex*
//!    z_prev (the one next event estimation would have run from), and p0_trace (in the
//!    d_VC term) uses P_emit(l).
//! 3. **Next event estimation** (s = 1) [tech. rep. (44), (45)]: the contribution divides
//!    by P_sel(l | z, n_z) p_connect, the weight's p0_connect is the same, and its
//!    p0_trace uses P_emit(l).
//!
//! Every other weight sees the light end only through the light sub-path's d_VCM and d_VC
//! at y1, so (1) covers connections, light-to-camera and merging. The normal is used as
//! |cos| (both orientations give the same bits), so the light walk (which sees the
//! surface from the other side) and the camera walk agree. Where P_sel = 0 (the BVH sees
//! the light below the receiver's horizon), next event estimation cannot choose the light
//! and the other techniques' weights, with p0_connect = 0, take the whole path: still a
//! partition of unity.
//!
//! # Russian roulette
//! Every pdf of the walks carries the probability q of continuing at the vertex it
//! scatters from [tech. rep. (34)-(36)]; the reverse pdf at a vertex needs the q the
//! *other* walk would have had there.
//! - `--rr smallvcm` (SmallVCM's): q is the BSDF's albedo seen from the fixed direction, a
//!   function of the vertex and one direction only, so both walks compute the other's q
//!   (`continuation_rev`): every pdf of the weights is the sampling's, exactly.
//! - `--rr throughput` (Mitsuba's): q = min(0.95, max channel of T / T_start) from the 5th
//!   vertex of a sub-path on, 1 before. At a camera vertex, the light walk's q depends on
//!   the light sub-path's throughput up to that vertex, which depends on every vertex of
//!   the light sub-path and on the technique that joins them: no quantity of fixed size
//!   carried along one sub-path can hold it, and the recursion (59)-(61) would not factor.
//!   Exactness is possible only where one walk alone decides: path tracing, whose two
//!   techniques (emitter hit and next event estimation) meet at a camera vertex whose q
//!   the camera walk knows; `transport::path_tracer` uses that q, exactly. For the
//!   bidirectional family the weights use, for every technique, in both directions, the
//!   albedo-based q-hat of SmallVCM in place of q. The weights are then the power
//!   heuristic for pdfs p-hat that differ from the sampling's only by q / q-hat at each
//!   vertex, computed by the same function of the path whichever technique sampled it,
//!   so they still sum to one over the techniques (a partition of unity; the oracle
//!   checks it); the estimator stays unbiased because the throughput divides by the q
//!   that played (`vcm::walk::scatter`). What is lost is only the optimality of the
//!   weights, where q and q-hat differ.
//!
//! # Media
//! A path may have medium vertices (points inside a participating medium where light
//! scatters) beside surface vertices; segments run through media and cross `null`
//! boundaries, which are never vertices. Following Veach's path integral with the volume
//! measure for medium vertices (Pauly et al. 2000; the UPBP report of Krivanek et al.
//! 2014, section 4), the area density with which a walk at x_{i-1} generates x_i is
//!
//!   p(x_i | x_{i-1}) = p_w(dir) * G_cos(x_i) / |x_{i-1} x_i|^2 * p_dist(x_{i-1} -> x_i),
//!
//! with G_cos(x_i) = |cos| at a surface vertex and 1 at a medium vertex, and p_dist the
//! distance pdf of free-flight sampling: the probability of passing every run of the
//! segment (one run per medium between boundaries) and, if x_i is a medium vertex, the
//! density of stopping in the last one there (`segment::SegmentPdfs`). The measurement
//! contribution has the transmittance T of the segment and sigma_s p at a medium vertex
//! in place of f_s |cos|; the estimators divide by what they sampled (the walks' flight
//! weights T / p_dist), so only the pdfs enter the weights.
//!
//! The recursion of (56)-(61) holds unchanged in form once its two geometric
//! conversions carry the distance pdfs. Write p_dist,fwd for the walk's own pdf of
//! reaching x_i and p_dist,rev for the reverse walk's of reaching x_{i-1} along the same
//! segment (which stops at x_{i-1} when that is a medium vertex). Then in (59)-(61):
//!
//!   d_VCM(x_i) = 1 / p(x_i | x_{i-1})  gains 1 / p_dist,fwd               (59)
//!   c_VC(x_i), c_VM(x_i)  = g_rev(x_{i-1}) / p(x_i | x_{i-1}) * (...)    (60), (61)
//!                         gain p_dist,rev / p_dist,fwd,
//!
//! because g_rev, the reverse pdf's geometric factor |cos_{i-1}| / dist^2, gains the
//! reverse distance pdf ([`SubPathMis::arrive_media`]). At a medium vertex the cosines
//! are 1 ([`SubPathMis::scatter_medium`], and `cos_fix` = 1 in the arrival). Both
//! distance pdfs are known when the segment has been traced: the walk samples it, and
//! the reverse pdf is a function of the same runs. A segment that reaches a light at
//! infinity has no geometric factor but still the distance pdfs
//! ([`SubPathMis::pass_media`]). The techniques that join two vertices see the joining
//! segment's distance pdfs in their forward pdfs: next event estimation (the camera walk
//! passing to the light, the light walk reaching the vertex), connections (each walk
//! reaching the other's vertex) and light-to-camera (the camera walk reaching the light
//! vertex); see the `*_weight` functions.
//!
//! Merging at a medium vertex accepts photons in a ball, (4/3) pi r^3, where a surface
//! vertex accepts a disk, pi r^2, so eta differs by the merged vertex's kind ([`Site`]):
//! eta_vol = n_light (4/3) pi r^3 ([`eta_vol`]). (61)'s "1", the merge at the vertex the
//! walk scatters from, is therefore counted in one of two sums: `c_vm` for surface
//! vertices and `c_vm_vol` for medium vertices, and
//!
//!   d_VC = c_VC + eta_surf c_VM + eta_vol c_VM,vol                        (62)
//!   d_VM,kind = d_VC / eta_kind                                            (63)
//!
//! with eta_kind the merged vertex's ([`SubPathMis::d_vm_at`]); the eta terms of (40),
//! (41), (45), (46) are those of the vertex the other walk would merge at (the light
//! vertex in w_light, the camera vertex in w_camera). A surface photon is found only by
//! a surface vertex's query and a medium photon only by a medium vertex's.
//!
//! Distance pdfs are exact for homogeneous media (channel-averaged, as they are sampled).
//! Tracked (heterogeneous) media sample with delta tracking against a majorant, whose
//! pdf has no closed form; their weights use the homogeneous form with a deterministic
//! extinction (`Medium::mis_sigma`). Every technique then evaluates the same function of
//! the path, so the weights still sum to one, and the estimators stay unbiased; only the
//! weights' optimality is lost where the stand-in differs.
//!
//! Technique families are switched off by zeroing their factor [tech. rep. 5.5, 5.6]:
//! `vm_weight` (eta_vcm in carried form) is 0 without merging (BPT), `vc_weight`
//! (1 / eta_vcm) is 0 without connections (BPM).

/// The constants of one iteration's weights.
#[derive(Clone, Copy, Debug)]
pub struct MisFactors {
    /// Exponent of the power heuristic.
    pub beta: f32,
    /// Number of light sub-paths n_light (= n_VM; the light-to-camera technique's count).
    pub n_light: f32,
    /// 1 / n_light.
    pub inv_n_light: f32,
    /// eta_vcm in carried form ([`MisFactors::ratio`]), or 0 when merging is off.
    pub vm_weight: f32,
    /// 1 / eta_vcm in carried form, or 0 when connections are off.
    pub vc_weight: f32,
    /// 1 / (pi r^2 n_light): normalisation of a merged contribution.
    pub vm_normalization: f32,
    /// The same three for merging at medium vertices, whose acceptance is the ball
    /// (4/3) pi r^3 (module documentation, "Media").
    pub vm_weight_vol: f32,
    pub vc_weight_vol: f32,
    pub vm_normalization_vol: f32,
    /// eta_vol / eta_surf and its inverse in carried form (0 when merging is off): how a
    /// merge at a vertex of one kind compares with one at the other kind.
    pub vol_over_surf: f32,
    pub surf_over_vol: f32,
}

/// What kind of vertex a sub-path vertex is, where the weights tell them apart (the
/// merging acceptance: a disk on surfaces, a ball in media).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Site {
    Surface,
    Medium,
}

/// eta for merging at medium vertices: (n_VM / n_VC) (4/3) pi r^3, the volume of the
/// ball in place of the disk of [tech. rep. (20)].
#[inline(always)]
pub fn eta_vol(n_light: f32, radius: f32) -> f32 {
    n_light * (4.0 / 3.0) * std::f32::consts::PI * radius * radius * radius
}

/// eta_VCM = (n_VM / n_VC) pi r^2 [tech. rep. (20)], with n_VC = 1 (one light sub-path is
/// connected to each camera sub-path) and n_VM = n_light.
#[inline(always)]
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
        let eta_v = eta_vol(n_light, radius);
        let mut f = MisFactors {
            beta,
            n_light,
            inv_n_light: 1.0 / n_light,
            vm_weight: 0.0,
            vc_weight: 0.0,
            vm_normalization: 1.0 / (std::f32::consts::PI * radius * radius * n_light),
            vm_weight_vol: 0.0,
            vc_weight_vol: 0.0,
            vm_normalization_vol: 1.0 / eta_v,
            vol_over_surf: 0.0,
            surf_over_vol: 0.0,
        };
        f.vm_weight = if merging { f.ratio(eta) } else { 0.0 }; // [tech. rep. 5.5]
        f.vc_weight = if connection { f.ratio(1.0 / eta) } else { 0.0 }; // [tech. rep. 5.6]
        f.vm_weight_vol = if merging { f.ratio(eta_v) } else { 0.0 };
        f.vc_weight_vol = if connection {
            f.ratio(1.0 / eta_v)
        } else {
            0.0
        };
        if merging {
            f.vol_over_surf = f.ratio(eta_v / eta);
            f.surf_over_vol = f.ratio(eta / eta_v);
        }
        f
    }

    /// eta of merging at a vertex of `kind`, in carried form (0 without merging).
    #[inline(always)]
    pub fn vm_weight_at(&self, kind: Site) -> f32 {
        match kind {
            Site::Surface => self.vm_weight,
            Site::Medium => self.vm_weight_vol,
        }
    }

    /// 1 / eta of merging at a vertex of `kind`, in carried form (0 without connections).
    #[inline(always)]
    pub fn vc_weight_at(&self, kind: Site) -> f32 {
        match kind {
            Site::Surface => self.vc_weight,
            Site::Medium => self.vc_weight_vol,
        }
    }

    /// A pdf ratio in carried form: raised to the power-heuristic exponent [tech. rep.
    /// (12)] for `beta <= 1`, the ratio itself (the beta-th root of its power) above.
    #[inline(always)]
    pub fn ratio(&self, x: f32) -> f32 {
        if self.beta >= 1.0 {
            x
        } else {
            power(x, self.beta)
        }
    }

    /// The sum of two powered terms, in carried form: a + b for `beta <= 1`, the
    /// beta-norm (a^beta + b^beta)^(1/beta) above.
    #[inline(always)]
    pub fn sum(&self, a: f32, b: f32) -> f32 {
        if self.beta <= 1.0 {
            a + b
        } else {
            beta_norm(self.beta, [a, b])
        }
    }

    /// The sum of three powered terms, in carried form: (a + b) + c for `beta <= 1`.
    #[inline(always)]
    pub fn sum3(&self, a: f32, b: f32, c: f32) -> f32 {
        if self.beta <= 1.0 {
            a + b + c
        } else {
            beta_norm(self.beta, [a, b, c])
        }
    }
}

// The routes that raise to a power (`beta != 1`) are out of line and cold, so that the
// balance heuristic's stay as short as they were: a `powf` inlined into a caller may be
// evaluated before the branch that selects it.

/// x^beta.
#[cold]
#[inline(never)]
fn power(x: f32, beta: f32) -> f32 {
    x.powf(beta)
}

/// (sum x_i^beta)^(1/beta) for non-negative x_i, computed as m (sum (x_i / m)^beta)^(1/beta)
/// with m the largest term, so that no power exceeds 1 (nor the sum, N). All terms zero
/// give 0; an infinite or NaN term gives what the plain sum gives.
#[cold]
#[inline(never)]
fn beta_norm<const N: usize>(beta: f32, x: [f32; N]) -> f32 {
    let m = x.iter().fold(0.0f32, |m, &v| m.max(v));
    if !(m > 0.0 && m < f32::INFINITY) {
        return x.iter().sum();
    }
    let s: f32 = x.iter().map(|&v| (v / m).powf(beta)).sum();
    m * s.powf(1.0 / beta)
}

/// The three MIS quantities of a sub-path vertex, in the radius-independent form
/// [tech. rep. 6.1] and in carried form (see the module documentation: for `beta > 1`
/// each is the beta-th root of the report's quantity). All three are non-negative.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SubPathMis {
    pub d_vcm: f32,
    pub c_vc: f32,
    /// c_VM of (58), (61) for merges at surface vertices.
    pub c_vm: f32,
    /// The same sum for merges at medium vertices (exactly 0 without media: every
    /// operation on it is skipped then, so scenes without media keep their bits).
    pub c_vm_vol: f32,
}

impl SubPathMis {
    /// A light sub-path leaves its light: the parts of [tech. rep. (56)-(58)] known
    /// before the first hit, or (48)-(50) for delta lights. Pdfs include the
    /// light-selection probability: `direct_pdf` is p0_connect (area, or solid angle for
    /// the background), `emission_pdf_w` is p0_trace times the direction pdf.
    #[inline(always)]
    pub fn light_start(
        f: &MisFactors,
        direct_pdf: f32,
        emission_pdf_w: f32,
        cos_at_light: f32,
        is_delta: bool,
        is_finite: bool,
    ) -> SubPathMis {
        let d_vcm = f.ratio(direct_pdf / emission_pdf_w); // [tech. rep. (56)], (48)
        let c_vc = if is_delta {
            0.0 // [tech. rep. (49)]
        } else {
            // g_0 reverse: the cosine at the light; 1 for lights at infinity [tech. rep. 5.1]
            let cos = if is_finite { cos_at_light } else { 1.0 };
            f.ratio(cos / emission_pdf_w) // [tech. rep. (57)]
        };
        SubPathMis {
            d_vcm,
            c_vc,
            c_vm: 0.0, // [tech. rep. (58)], (50)
            c_vm_vol: 0.0,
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
        is_delta: bool,
        is_finite: bool,
    ) -> SubPathMis {
        // [tech. rep. (56)] with p0_connect pending; (57), (58) or (49), (50) as for any
        // light.
        Self::light_start(f, 1.0, emission_pdf_w, cos_at_light, is_delta, is_finite)
    }

    /// Completes [`SubPathMis::light_start_deferred`] at y1: `direct_pdf_a` is
    /// p0_connect(y0 | y1) per unit area, with the light-selection probability
    /// [tech. rep. (56)].
    #[inline]
    pub fn complete_light_start(&mut self, f: &MisFactors, direct_pdf_a: f32) {
        self.d_vcm *= f.ratio(direct_pdf_a); // [tech. rep. (56)]
    }

    /// A camera sub-path leaves the camera, which chose its direction with solid-angle pdf
    /// `camera_pdf_w` (or positional density, orthographic) [tech. rep. (56)-(58)].
    #[inline(always)]
    pub fn camera_start(f: &MisFactors, camera_pdf_w: f32) -> SubPathMis {
        SubPathMis {
            d_vcm: f.ratio(f.n_light / camera_pdf_w), // [tech. rep. (56)]
            c_vc: 0.0,                                // [tech. rep. (57)]
            c_vm: 0.0,                                // [tech. rep. (58)]
            c_vm_vol: 0.0,
        }
    }

    /// Completes the quantities at a newly found vertex: the forward pdf's conversion to
    /// area measure, dist^2 / |cos| [tech. rep. (4)]. `distance_factor` is false for the
    /// first segment of paths that start at infinity (lights at infinity, orthographic
    /// cameras), whose pdfs stay in solid-angle measure [tech. rep. 5.1, 5.2].
    #[inline(always)]
    pub fn arrive(&mut self, f: &MisFactors, dist: f32, cos_fix: f32, distance_factor: bool) {
        if distance_factor {
            self.d_vcm *= f.ratio(dist * dist); // [tech. rep. (59)]: 1 / p_i, area measure
        }
        let inv_cos = 1.0 / f.ratio(cos_fix.abs());
        self.d_vcm *= inv_cos; // [tech. rep. (56), (59)]
        self.c_vc *= inv_cos; // [tech. rep. (57), (60)]
        self.c_vm *= inv_cos; // [tech. rep. (58), (61)]
        if self.c_vm_vol != 0.0 {
            self.c_vm_vol *= inv_cos; // [tech. rep. (58), (61)]
        }
    }

    /// [`SubPathMis::arrive`] in a scene with media: the forward pdf of the new vertex
    /// also has the distance pdf `dist_fwd` of reaching it (stopping there if it is a
    /// medium vertex, passing every medium of the segment), and the reverse pdf of the
    /// previous vertex has `dist_rev`, the same for the reverse walk. `cos_fix` is 1 at a
    /// medium vertex (volume measure). See the module documentation, "Media".
    #[inline]
    pub fn arrive_media(
        &mut self,
        f: &MisFactors,
        dist: f32,
        cos_fix: f32,
        distance_factor: bool,
        dist_fwd: f32,
        dist_rev: f32,
    ) {
        self.arrive(f, dist, cos_fix, distance_factor);
        self.pass_media(f, dist_fwd, dist_rev);
    }

    /// The distance pdfs of a segment through media alone: [`SubPathMis::arrive_media`]
    /// without the geometric part, for a segment that reaches a light at infinity (whose
    /// pdfs stay in solid-angle measure).
    #[inline]
    pub fn pass_media(&mut self, f: &MisFactors, dist_fwd: f32, dist_rev: f32) {
        self.d_vcm /= f.ratio(dist_fwd); // 1 / p_i with the distance pdf
        let r = f.ratio(dist_rev) / f.ratio(dist_fwd); // g reverse / p_i
        self.c_vc *= r;
        self.c_vm *= r;
        self.c_vm_vol *= r;
    }

    /// The walk sampled a non-specular direction with pdf `1 / inv_pdf_fwd_w` (the walk
    /// divides by it too: one division for both), the reverse direction's pdf being
    /// `pdf_rev_w`, both including Russian roulette; `cos_out` is the cosine at this vertex
    /// towards the new direction. Parts of [tech. rep. (59)-(61)] known now.
    #[inline(always)]
    pub fn scatter(&mut self, f: &MisFactors, cos_out: f32, inv_pdf_fwd_w: f32, pdf_rev_w: f32) {
        let inv_fwd = inv_pdf_fwd_w;
        let g_over_p = f.ratio(cos_out * inv_fwd);
        let rev = f.ratio(pdf_rev_w);
        self.c_vc = g_over_p * f.sum(self.d_vcm, rev * self.c_vc); // [tech. rep. (60)]
        self.c_vm = g_over_p * f.sum(1.0, rev * self.c_vm); // [tech. rep. (61)]
        if self.c_vm_vol != 0.0 {
            self.c_vm_vol *= g_over_p * rev; // (61) for the medium vertices behind
        }
        self.d_vcm = f.ratio(inv_fwd); // [tech. rep. (59)]
    }

    /// [`SubPathMis::scatter`] at a medium vertex: no cosine (`cos_out` is 1), and the
    /// merge that (61) counts at this vertex is a volume merge.
    #[inline]
    pub fn scatter_medium(&mut self, f: &MisFactors, inv_pdf_fwd_w: f32, pdf_rev_w: f32) {
        let g_over_p = f.ratio(inv_pdf_fwd_w);
        let rev = f.ratio(pdf_rev_w);
        self.c_vc = g_over_p * f.sum(self.d_vcm, rev * self.c_vc); // [tech. rep. (60)]
        self.c_vm *= g_over_p * rev; // (61): no surface merge here
        self.c_vm_vol = g_over_p * f.sum(1.0, rev * self.c_vm_vol); // (61), the ball
        self.d_vcm = f.ratio(inv_pdf_fwd_w); // [tech. rep. (59)]
    }

    /// The walk sampled a specular lobe: forward and reverse selection probabilities are
    /// equal and cancel [tech. rep. (52)], so only the cosine remains [tech. rep. (53)-(55)].
    #[inline(always)]
    pub fn scatter_specular(&mut self, f: &MisFactors, cos_out: f32) {
        self.d_vcm = 0.0; // [tech. rep. (53)]
        self.c_vc *= f.ratio(cos_out); // [tech. rep. (54)]
        self.c_vm *= f.ratio(cos_out); // [tech. rep. (55)]
        if self.c_vm_vol != 0.0 {
            self.c_vm_vol *= f.ratio(cos_out); // [tech. rep. (55)]
        }
    }

    /// d_VC for the radius of `f` [tech. rep. (62)] (the VM term vanishes without merging).
    #[inline(always)]
    pub fn d_vc(&self, f: &MisFactors) -> f32 {
        if self.c_vm_vol != 0.0 {
            // A switched-off family's sums may have overflowed: left out, not 0 * inf.
            let (vm, vm_vol) = match f.vm_weight {
                0.0 => (0.0, 0.0),
                _ => (f.vm_weight * self.c_vm, f.vm_weight_vol * self.c_vm_vol),
            };
            return f.sum3(self.c_vc, vm, vm_vol);
        }
        // Without merging c_VM may have overflowed: left out, not 0 * inf.
        let vm = if f.vm_weight == 0.0 {
            0.0
        } else {
            f.vm_weight * self.c_vm
        };
        f.sum(self.c_vc, vm) // [tech. rep. (62)]
    }

    /// d_VM for the radius of `f` [tech. rep. (63)] (the VC term vanishes without
    /// connections).
    #[inline(always)]
    pub fn d_vm(&self, f: &MisFactors) -> f32 {
        if self.c_vm_vol != 0.0 {
            return self.d_vm_at(f, Site::Surface);
        }
        // Without connections c_VC may have overflowed: left out, not 0 * inf.
        let vc = if f.vc_weight == 0.0 {
            0.0
        } else {
            f.vc_weight * self.c_vc
        };
        f.sum(vc, self.c_vm) // [tech. rep. (63)]
    }

    /// d_VM relative to a merge at a vertex of `kind` [tech. rep. (63)]: d_VC / eta of
    /// that kind.
    #[inline]
    pub fn d_vm_at(&self, f: &MisFactors, kind: Site) -> f32 {
        // Without connections c_VC may have overflowed: left out, not 0 * inf.
        let c_vc = if f.vc_weight == 0.0 { 0.0 } else { self.c_vc };
        match kind {
            Site::Surface => f.sum3(
                f.vc_weight * c_vc,
                self.c_vm,
                f.vol_over_surf * self.c_vm_vol,
            ),
            Site::Medium => f.sum3(
                f.vc_weight_vol * c_vc,
                f.surf_over_vol * self.c_vm,
                self.c_vm_vol,
            ),
        }
    }
}

/// The full-path weight from the two partial weights in carried form [tech. rep. (37)]:
/// 1 / (w_light + 1 + w_camera) with w = W^gamma (module documentation), in [0, 1].
#[inline(always)]
pub fn full_weight(f: &MisFactors, w_light: f32, w_camera: f32) -> f32 {
    if f.beta <= 1.0 {
        1.0 / (w_light + 1.0 + w_camera) // [tech. rep. (37)]
    } else {
        power_full_weight(f.beta, w_light, w_camera) // [tech. rep. (37)]
    }
}

/// [`full_weight`] for `beta > 1`: 1 / (1 + W_light^beta + W_camera^beta) as (1/m)^beta /
/// ((1/m)^beta + (W_light/m)^beta + (W_camera/m)^beta), m = max(1, W_light, W_camera), so
/// that no power exceeds 1. An infinite partial weight gives 0, as 1 / inf does; a NaN one
/// gives NaN.
#[cold]
#[inline(never)]
fn power_full_weight(beta: f32, w_light: f32, w_camera: f32) -> f32 {
    let m = 1.0f32.max(w_light).max(w_camera);
    if m == f32::INFINITY {
        return 0.0;
    }
    let own = m.powf(-beta);
    own / (own + (w_light / m).powf(beta) + (w_camera / m).powf(beta))
}

/// The power-heuristic weight of a technique with pdf `a` against one other with pdf `b`
/// [tech. rep. (12)], a^beta / (a^beta + b^beta), written 1 / (1 + (b/a)^beta) for `beta`
/// other than 1 so that no power of a pdf overflows (a ratio that does gives weight 0).
#[inline(always)]
pub fn power_heuristic(a: f32, b: f32, beta: f32) -> f32 {
    if beta == 1.0 {
        a / (a + b)
    } else {
        power_ratio_weight(b / a, beta)
    }
}

/// 1 / (1 + r^beta).
#[cold]
#[inline(never)]
fn power_ratio_weight(r: f32, beta: f32) -> f32 {
    1.0 / (1.0 + r.powf(beta))
}

/// Weight of a camera sub-path that hit an emitter (s = 0). `direct_pdf_a` and
/// `emission_pdf_w` include the light-selection probability [tech. rep. (42), (43)].
#[inline(always)]
pub fn emitter_hit_weight(
    f: &MisFactors,
    camera: &SubPathMis,
    direct_pdf_a: f32,
    emission_pdf_w: f32,
) -> f32 {
    // Partial light weight is 0 [tech. rep. (42)].
    let w_camera = f.sum(
        f.ratio(direct_pdf_a) * camera.d_vcm,
        f.ratio(emission_pdf_w) * camera.d_vc(f),
    ); // [tech. rep. (43)]
    full_weight(f, 0.0, w_camera)
}

/// Weight of next event estimation (s = 1).
/// - `bsdf_fwd_w`: camera BSDF pdf towards the light times continuation (0 for delta
///   lights, which cannot be hit),
/// - `bsdf_rev_w`: camera BSDF reverse pdf times continuation,
/// - `inv_direct_pdf_w`: 1 / the light's direct pdf (solid angle, with the selection
///   probability; the caller divides its contribution by it too: one division for both),
/// - `emission_pdf_w`, `cos_at_light`: from the light, the former with selection
///   probability,
/// - `cos_to_light`: cosine at the camera vertex (1 at a medium vertex),
/// - `camera_kind`: the camera vertex's kind (the eta of a merge there).
///
/// With media, `bsdf_fwd_w` includes the distance pdf of the camera walk passing the
/// segment to the light, and `emission_pdf_w` the light walk's of reaching the camera
/// vertex (module documentation, "Media").
#[inline(always)]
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
    camera_kind: Site,
) -> f32 {
    // p_0 reverse / p0_connect as a ratio of solid-angle pdfs at the camera vertex: the
    // light's distance and cosine cancel [tech. rep. (44)].
    let w_light = f.ratio(bsdf_fwd_w * inv_direct_pdf_w); // [tech. rep. (44)]
                                                          // (p0_trace / p0_connect) p_{t-1} reverse = emission_pdf_a * g / direct_pdf_a
    let ratio = emission_pdf_w * cos_to_light * inv_direct_pdf_w / cos_at_light;
    let w_camera = f.ratio(ratio)
        * f.sum3(
            f.vm_weight_at(camera_kind),
            camera.d_vcm,
            camera.d_vc(f) * f.ratio(bsdf_rev_w),
        ); // [tech. rep. (45)]
    full_weight(f, w_light, w_camera)
}

/// Weight of connecting light vertex y_{s-1} to camera vertex z_{t-1} (s, t > 1).
/// `camera_fwd_a`: area pdf of the camera BSDF generating the light vertex;
/// `light_fwd_a`: area pdf of the light BSDF generating the camera vertex; the reverse
/// pdfs are each vertex's own solid-angle reverse pdfs (with continuation). With media,
/// the forward pdfs include the distance pdfs of the connecting segment; the kinds say
/// which eta a merge at each of the two vertices has.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn connection_weight(
    f: &MisFactors,
    light: &SubPathMis,
    camera: &SubPathMis,
    camera_fwd_a: f32,
    light_fwd_a: f32,
    light_rev_w: f32,
    camera_rev_w: f32,
    kinds: [Site; 2],
) -> f32 {
    let [light_kind, camera_kind] = kinds;
    let w_light = f.ratio(camera_fwd_a)
        * f.sum3(
            f.vm_weight_at(light_kind),
            light.d_vcm,
            light.d_vc(f) * f.ratio(light_rev_w),
        ); // [tech. rep. (40)]
    let w_camera = f.ratio(light_fwd_a)
        * f.sum3(
            f.vm_weight_at(camera_kind),
            camera.d_vcm,
            camera.d_vc(f) * f.ratio(camera_rev_w),
        ); // [tech. rep. (41)]
    full_weight(f, w_light, w_camera)
}

/// Weight of connecting light vertex y_{s-1} to the camera (t = 1). `camera_pdf_a`: area
/// density of the camera sampling this vertex; `light_rev_w`: the light vertex's reverse
/// pdf towards its predecessor (with continuation).
#[inline(always)]
pub fn light_to_camera_weight(
    f: &MisFactors,
    light: &SubPathMis,
    camera_pdf_a: f32,
    light_rev_w: f32,
    light_kind: Site,
) -> f32 {
    // n_light divides: it is the number of samples this technique takes.
    let w_light = f.ratio(camera_pdf_a * f.inv_n_light)
        * f.sum3(
            f.vm_weight_at(light_kind),
            light.d_vcm,
            light.d_vc(f) * f.ratio(light_rev_w),
        ); // [tech. rep. (46)]
    full_weight(f, w_light, 0.0) // [tech. rep. (47)]
}

/// Weight of merging light vertex y_{s-1} with camera vertex z_{t-1} (s, t > 1).
/// `camera_fwd_w`: camera BSDF pdf of the light vertex's incoming direction (camera
/// continuation); `camera_rev_w`: the reverse, with the *light* vertex's continuation,
/// which would govern the light walk had it continued.
#[inline(always)]
pub fn merge_weight(
    f: &MisFactors,
    light: &SubPathMis,
    camera: &SubPathMis,
    camera_fwd_w: f32,
    camera_rev_w: f32,
    kind: Site,
) -> f32 {
    // The merged vertex's kind sets the technique's own eta (disk or ball).
    let (light_vm, camera_vm) = match kind {
        Site::Surface => (light.d_vm(f), camera.d_vm(f)),
        Site::Medium => (light.d_vm_at(f, kind), camera.d_vm_at(f, kind)),
    };
    let vc = f.vc_weight_at(kind);
    // Without connections d_VCM may have overflowed: left out, not 0 * inf.
    let (light_vc, camera_vc) = match vc {
        0.0 => (0.0, 0.0),
        _ => (light.d_vcm * vc, camera.d_vcm * vc),
    };
    let w_light = f.sum(light_vc, light_vm * f.ratio(camera_fwd_w)); // [tech. rep. (38)]
    let w_camera = f.sum(camera_vc, camera_vm * f.ratio(camera_rev_w)); // [tech. rep. (39)]
    full_weight(f, w_light, w_camera)
}

#[cfg(test)]
mod tests;
