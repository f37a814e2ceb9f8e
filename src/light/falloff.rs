//! Mitsuba's angular falloff of spot lights, shared by the spot light and the texture it
//! projects.

/// Mitsuba's spot-light falloff: 1 inside the beam (`cos >= cos_falloff_start`), linear
/// in angle from 1 at the beam width to 0 at the cutoff angle, 0 outside.
pub fn spot_falloff(cos: f32, cos_cutoff: f32, cos_falloff_start: f32) -> f32 {
    if cos <= cos_cutoff {
        return 0.0;
    }
    if cos >= cos_falloff_start {
        return 1.0;
    }
    let cutoff = cos_cutoff.clamp(-1.0, 1.0).acos();
    let beam = cos_falloff_start.clamp(-1.0, 1.0).acos();
    let t = cos.clamp(-1.0, 1.0).acos();
    if cutoff - beam <= 0.0 {
        return 1.0;
    }
    ((cutoff - t) / (cutoff - beam)).clamp(0.0, 1.0)
}
