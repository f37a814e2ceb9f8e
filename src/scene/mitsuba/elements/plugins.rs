//! The plugin names of Mitsuba 3 (and of the 0.5/0.6 files it upgrades) per object tag,
//! and the check that every object of a file names one: as in Mitsuba 3, a plugin of
//! an unknown type is an error at its line wherever it stands, also an object at the top
//! of the scene that nothing references (which the loader itself never interprets).
//!
//! Known is not supported: the element files decide what Weld renders, and refuse (or
//! with `--lenient` replace) the known plugins it cannot.

use super::super::parser::Node;
use crate::error::{quote, Result};

/// Known plugin types per tag. Tags not listed: subsurface models are refused by the
/// loader whatever their type; an integrator of any type is read for its `max_depth`
/// only (the algorithm comes from `-a`), so the integrators of Mitsuba's forks
/// (`guided_path`) load too.
#[rustfmt::skip]
const KNOWN: &[(&str, &[&str])] = &[
    (
        "shape",
        &[
            "obj", "ply", "serialized", "rectangle", "cube", "sphere", "disk", "cylinder",
            "shapegroup", "instance", "heightfield", "hair", "bsplinecurve", "linearcurve",
            "sdfgrid", "ellipsoids", "ellipsoidsmesh",
        ],
    ),
    (
        "bsdf",
        &[
            "diffuse", "roughdiffuse", "twosided", "conductor", "roughconductor", "dielectric",
            "thindielectric", "roughdielectric", "plastic", "roughplastic", "phong", "null",
            "roughcoating", "coating", "bumpmap", "normalmap", "mask", "blendbsdf",
            "mixturebsdf", "principled", "principledthin", "measured", "pplastic", "hair",
            "polarizer", "retarder", "circular", "difftrans", "ward", "irawan", "dipole", "hk",
        ],
    ),
    (
        "emitter",
        &[
            "area", "point", "spot", "directional", "directionalarea", "constant", "envmap",
            "sunsky", "sky", "sun", "projector", "collimated",
        ],
    ),
    (
        "texture",
        &[
            "bitmap", "checkerboard", "uniform", "srgb", "mesh_attribute", "volume", "scale",
            "wireframe", "gridtexture", "curvature", "vertexcolors",
        ],
    ),
    (
        "sensor",
        &[
            "perspective", "orthographic", "thinlens", "telecentric", "radiancemeter",
            "irradiancemeter", "distant", "batch", "spherical", "fluxmeter",
            "perspective_rdist",
        ],
    ),
    (
        "film",
        &["hdrfilm", "specfilm", "ldrfilm", "tiledhdrfilm", "mfilm"],
    ),
    (
        "sampler",
        &[
            "independent", "stratified", "multijitter", "orthogonal", "ldsampler", "halton",
            "hammersley", "sobol",
        ],
    ),
    ("medium", &["homogeneous", "heterogeneous"]),
    ("volume", &["constvolume", "gridvolume"]),
    (
        "phase",
        &["isotropic", "hg", "rayleigh", "sggx", "tabphase", "blendphase"],
    ),
    (
        "rfilter",
        &["box", "tent", "gaussian", "mitchell", "catmullrom", "lanczos"],
    ),
];

/// Whether `ty` is a plugin of `tag` (every type is, for tags without a list).
pub(super) fn is_known(tag: &str, ty: &str) -> bool {
    KNOWN
        .iter()
        .find(|(t, _)| *t == tag)
        .is_none_or(|(_, types)| types.contains(&ty))
}

/// The first object under `root` (in document order) whose type is unknown, as an error
/// at its position.
pub(super) fn check_known(root: &Node) -> Result<()> {
    for ch in &root.children {
        if let Some(ty) = ch.attr("type") {
            if ch.tag != "scene" && !is_known(&ch.tag, ty) {
                return Err(ch.error(format!(
                    "unknown {} plugin '{}' (Mitsuba 3 has none of that name; --lenient skips or replaces it where it is used)",
                    ch.tag,
                    quote(ty)
                )));
            }
        }
        check_known(ch)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_are_per_tag() {
        assert!(is_known("bsdf", "diffuse"));
        assert!(!is_known("bsdf", "no_such"));
        assert!(!is_known("shape", "diffuse"));
        assert!(is_known("medium", "homogeneous"));
        assert!(!is_known("medium", "anything"));
        assert!(is_known("subsurface", "anything"));
        assert!(is_known("integrator", "guided_path"));
    }
}
