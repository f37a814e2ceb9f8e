//! Algorithms as data: which path sampling techniques each algorithm uses.
//!
//! The walks in [`super::vcm`] read only this table, never the algorithm's name. The MIS
//! weights of [`super::mis`] are computed over exactly the enabled techniques; the
//! recursive scheme of the report supports the vertex-connection family as a whole
//! (s = 0, s = 1, t = 1 and s, t > 1 together, or none of them) and vertex merging on or
//! off, so [`Techniques::validate`] rejects any other combination with an error rather
//! than silently changing it.

use crate::error::{Error, Result};

use super::Algorithm;

/// How camera sub-paths that hit an emitter (or escape to the environment) contribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EmitterHit {
    /// Not used.
    Off,
    /// Technique s = 0 with full MIS against the other techniques [tech. rep. (43)].
    Weighted,
    /// Only for camera sub-paths that scattered specularly at every vertex (LS*E paths,
    /// which no merging technique can sample), with weight 1.
    SpecularPathsOnly,
}

/// How vertex merging is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Merging {
    Off,
    /// At every non-specular camera vertex, with MIS [tech. rep. (38), (39)].
    Weighted,
    /// Progressive photon mapping: at every camera vertex with a non-specular part,
    /// unweighted; the camera sub-path continues only through specular parts.
    FirstNonSpecularUnweighted,
}

/// The techniques an algorithm uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Techniques {
    /// s = 0: the camera sub-path hits an emitter.
    pub emitter_hit: EmitterHit,
    /// s = 1: next event estimation.
    pub next_event: bool,
    /// t = 1: light vertices connected to the camera.
    pub light_to_camera: bool,
    /// s > 1, t > 1: connection of light and camera vertices.
    pub connection: bool,
    /// Vertex merging.
    pub merging: Merging,
}

impl Techniques {
    /// The table. `None` for the unidirectional previews (el, pt), which do not use the
    /// bidirectional passes.
    pub fn of(algorithm: Algorithm) -> Option<Techniques> {
        use EmitterHit as E;
        use Merging as M;
        let t = |emitter_hit, next_event, light_to_camera, connection, merging| Techniques {
            emitter_hit,
            next_event,
            light_to_camera,
            connection,
            merging,
        };
        match algorithm {
            Algorithm::EyeLight | Algorithm::PathTracing => None,
            Algorithm::LightTracing => Some(t(E::Off, false, true, false, M::Off)),
            Algorithm::Ppm => Some(t(
                E::SpecularPathsOnly,
                false,
                false,
                false,
                M::FirstNonSpecularUnweighted,
            )),
            Algorithm::Bpm => Some(t(E::SpecularPathsOnly, false, false, false, M::Weighted)),
            Algorithm::Bpt => Some(t(E::Weighted, true, true, true, M::Off)),
            Algorithm::Vcm => Some(t(E::Weighted, true, true, true, M::Weighted)),
        }
    }

    /// True when the whole vertex-connection family is on (and weighted).
    pub fn vertex_connection(&self) -> bool {
        self.emitter_hit == EmitterHit::Weighted
            && self.next_event
            && self.light_to_camera
            && self.connection
    }

    /// True when merging is weighted by MIS.
    pub fn vertex_merging(&self) -> bool {
        self.merging == Merging::Weighted
    }

    /// True when the light pass must store its vertices.
    pub fn stores_light_vertices(&self) -> bool {
        self.connection || self.merging != Merging::Off
    }

    /// True when the camera pass runs at all (light tracing alone does not need it).
    pub fn traces_camera_paths(&self) -> bool {
        self.emitter_hit != EmitterHit::Off
            || self.next_event
            || self.connection
            || self.merging != Merging::Off
    }

    /// True when contributions are weighted by MIS at all; false for the single-technique
    /// estimators (light tracing, progressive photon mapping).
    pub fn weighted(&self) -> bool {
        self.vertex_connection() || self.vertex_merging()
    }

    /// Checks that the recursive MIS weights can represent this set exactly.
    pub fn validate(&self) -> Result<()> {
        let vc = [
            self.emitter_hit == EmitterHit::Weighted,
            self.next_event,
            self.light_to_camera,
            self.connection,
        ];
        let all_vc = vc.iter().all(|&b| b);
        let no_vc = vc.iter().all(|&b| !b);
        let light_tracing = self.light_to_camera
            && !self.next_event
            && !self.connection
            && self.emitter_hit == EmitterHit::Off
            && self.merging == Merging::Off;
        let specular_only_ok = self.emitter_hit != EmitterHit::SpecularPathsOnly
            || (no_vc && self.merging != Merging::Off);
        let ppm_ok = self.merging != Merging::FirstNonSpecularUnweighted || no_vc;
        if (all_vc || no_vc || light_tracing)
            && specular_only_ok
            && ppm_ok
            && (self.traces_camera_paths() || light_tracing)
        {
            Ok(())
        } else {
            Err(Error::usage(format!(
                "technique set {self:?} cannot be weighted exactly by the recursive MIS scheme"
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bidirectional_algorithm_has_a_valid_set() {
        for a in Algorithm::ALL {
            if let Some(t) = Techniques::of(a) {
                t.validate().unwrap();
            }
        }
        assert!(Techniques::of(Algorithm::Bpt).unwrap().vertex_connection());
        assert!(!Techniques::of(Algorithm::Bpt).unwrap().vertex_merging());
        assert!(Techniques::of(Algorithm::Bpm).unwrap().vertex_merging());
        assert!(!Techniques::of(Algorithm::Ppm).unwrap().weighted());
        assert!(!Techniques::of(Algorithm::LightTracing).unwrap().weighted());
    }

    #[test]
    fn partial_vertex_connection_is_rejected() {
        let mut t = Techniques::of(Algorithm::Vcm).unwrap();
        t.next_event = false;
        assert!(t.validate().is_err());
        let mut t = Techniques::of(Algorithm::Bpm).unwrap();
        t.connection = true;
        assert!(t.validate().is_err());
    }
}
