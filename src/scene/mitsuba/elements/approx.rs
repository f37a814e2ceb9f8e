//! Where Weld approximates Mitsuba 3: each approximation is warned once per scene, at the
//! first element that needs it (the README's "Mitsuba 3 compatibility" table lists them).

use super::super::parser::Loc;
use super::Loader;

/// The approximations of Mitsuba 3's plugins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Approx {
    /// `conductor` with `eta`/`k` or a named `material`: a mirror with the normal-incidence
    /// Fresnel reflectance.
    SmoothConductor,
    /// `plastic`: Lambert (1 - F0) plus a mirror F0.
    SmoothPlastic,
    /// `roughplastic`: the diffuse base weighted by the Fresnel transmission of both
    /// directions, without the internal-reflection normalisation.
    RoughPlasticBase,
    /// `nonlinear` of `plastic` / `roughplastic` set to true: ignored.
    Nonlinear,
    /// `null`: a diffuse 0.5 surface instead of an invisible one.
    NullBsdf,
    /// `envmap`: looked up at the nearest pixel (Mitsuba interpolates bilinearly).
    EnvmapNearest,
}

impl Approx {
    /// What Weld does instead, as the warning says it.
    fn describe(self) -> &'static str {
        match self {
            Approx::SmoothConductor => {
                "conductor: approximated by a mirror with the Fresnel reflectance at normal incidence (the angular dependence is dropped)"
            }
            Approx::SmoothPlastic => {
                "plastic: approximated by diffuse (1 - F0) plus a mirror F0 (angular Fresnel and internal scattering dropped)"
            }
            Approx::RoughPlasticBase => {
                "roughplastic: the diffuse base is weighted by (1 - F(in)) (1 - F(out)), without Mitsuba's internal-reflection normalisation and 1/eta^2"
            }
            Approx::Nonlinear => {
                "parameter 'nonlinear' = true is not supported: ignored (the colour shift of internal scattering is not modelled)"
            }
            Approx::NullBsdf => {
                "null: replaced by Mitsuba's default diffuse 0.5 (Mitsuba's null BSDF is invisible)"
            }
            Approx::EnvmapNearest => {
                "envmap: looked up at the nearest pixel (Mitsuba interpolates bilinearly)"
            }
        }
    }
}

impl Loader<'_> {
    /// Records that `a` is used at `at`; the first use in the scene is warned.
    pub(super) fn warn_approximation(&mut self, a: Approx, at: &Loc) {
        if !self.approximations.contains(&a) {
            self.approximations.push(a);
            let msg = format!("approximation: {}", a.describe());
            self.warn(at, msg);
        }
    }
}
