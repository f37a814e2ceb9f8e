//! Where Weld approximates Mitsuba 3: each approximation is warned once per scene, at the
//! first element that needs it (the README's "Mitsuba 3 compatibility" table lists them).

use super::super::parser::Loc;
use super::Loader;
use crate::scene::mesh::TriMesh;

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
    /// A curved mesh without vertex normals: shaded flat (Mitsuba computes smooth vertex
    /// normals).
    FlatShading,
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
            Approx::FlatShading => {
                "a curved mesh without vertex normals is shaded with face normals (Mitsuba 3 computes smooth vertex normals; set face_normals to silence this)"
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

    /// Warns (once per scene) about a mesh that Mitsuba would shade smoothly and Weld
    /// shades flat: no vertex normals, not `face_normals`, and not planar.
    pub(super) fn check_flat_shading(&mut self, m: &TriMesh, face_normals: bool, at: &Loc) {
        if face_normals || m.normals.is_some() || !curved(m) {
            return;
        }
        self.warn_approximation(Approx::FlatShading, at);
    }
}

/// Whether some vertex is shared by triangles whose normals differ (by more than about
/// 0.5 degrees): there computed vertex normals would differ from the face normals.
fn curved(m: &TriMesh) -> bool {
    let mut seen = vec![crate::math::Vec3::ZERO; m.positions.len()];
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let n = (b - a).cross(c - a).normalize_or_zero();
        if n == crate::math::Vec3::ZERO {
            continue;
        }
        for &i in t {
            let s = &mut seen[i as usize];
            if *s == crate::math::Vec3::ZERO {
                *s = n;
            } else if n.dot(*s) < 0.99996 {
                return true;
            }
        }
    }
    false
}
