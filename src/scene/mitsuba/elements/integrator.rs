//! The scene's `<integrator>`: what of it changes the expected image.
//!
//! The algorithm comes from `-a`; an integrator's type and parameters otherwise choose an
//! estimator, which changes the noise but not the expected image. What does change the
//! image is read here:
//! - `max_depth` (the longest path, in segments; -1 unlimited) and `hide_emitters` (no
//!   emitter seen directly from the camera: the paths of one segment are dropped, so
//!   Weld's shortest path becomes 2 segments);
//! - `direct` (and `direct_projective`'s primal image) renders paths of at most two
//!   segments: the directly visible emitters and the light reflected once;
//! - wrappers (`moment`, `aov`, `stokes`'s nested integrator in RGB) render the image of
//!   their first nested integrator, whose parameters are used; an `aov` without a nested
//!   integrator renders no image of light, and `depth` renders distances: both are
//!   refused (with `--lenient`: warned, rendered with `-a`).
//!
//! `rr_depth` is kept for `--rr throughput`, whose roulette then starts at that depth.

use std::rc::Rc;

use super::super::parser::Node;
use super::props::Props;
use super::Loader;
use crate::error::Result;

/// What the scene's integrator says about the image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IntegratorDesc {
    /// Mitsuba's `max_depth` (-1: unlimited).
    pub max_depth: i64,
    /// Mitsuba's `rr_depth`, when given.
    pub rr_depth: Option<i64>,
    /// Mitsuba's `hide_emitters`.
    pub hide_emitters: bool,
}

impl IntegratorDesc {
    /// Mitsuba's defaults: unlimited depth, emitters shown.
    pub const DEFAULT: IntegratorDesc = IntegratorDesc {
        max_depth: -1,
        rr_depth: None,
        hide_emitters: false,
    };
}

/// Integrators whose image is the first nested integrator's.
const WRAPPERS: &[&str] = &["moment", "aov", "stokes"];

/// Nesting of wrapped integrators beyond which the file is refused (Mitsuba's wrappers
/// hold one level in practice; the bound keeps hostile files cheap).
const MAX_NESTING: usize = 8;

impl Loader<'_> {
    pub(super) fn integrator(&mut self, node: &Rc<Node>) -> Result<IntegratorDesc> {
        self.integrator_at(node, 0)
    }

    fn integrator_at(&mut self, node: &Rc<Node>, nesting: usize) -> Result<IntegratorDesc> {
        if nesting > MAX_NESTING {
            return Err(node.error(format!("integrators nested more than {MAX_NESTING} deep")));
        }
        let p = Props::new(node)?;
        let ty = node.attr("type").unwrap_or("");
        if WRAPPERS.contains(&ty) {
            let nested = p.objects.iter().position(|o| o.tag == "integrator");
            if let Some(i) = nested {
                // Parameters of the wrapper itself (`aovs`, names) add channels, never
                // change the image.
                for (j, used) in p.objects_used.iter().enumerate() {
                    if p.objects[j].tag == "integrator" {
                        used.set(true);
                    }
                }
                for used in &p.used {
                    used.set(true);
                }
                let inner = self.resolve(p.objects[i])?;
                self.enter(&inner)?;
                let desc = self.integrator_at(&inner, nesting + 1);
                self.active.pop();
                return desc;
            }
        }
        let mut desc = IntegratorDesc::DEFAULT;
        match ty {
            "aov" | "depth" | "moment" | "stokes" => {
                let what = if ty == "depth" {
                    "it renders the distance to the first surface, not light"
                } else {
                    "without a nested integrator it renders no image of light"
                };
                self.unsupported(node, what, "rendered with the algorithm of -a")?;
            }
            "direct" | "direct_projective" => desc.max_depth = 2,
            _ => {}
        }
        if ty != "direct" && ty != "direct_projective" {
            let d = p.int("max_depth")?.unwrap_or(-1);
            if d < -1 {
                let par = p.find("max_depth").unwrap_or(node);
                return Err(par.error(format!(
                    "max_depth must be -1 (unlimited) or at least 1, got {d}"
                )));
            }
            // Mitsuba renders no light at all with max_depth 0 (a black image); Weld's
            // paths have at least one segment, so rather than render something else it
            // refuses.
            if d == 0 {
                let par = p.find("max_depth").unwrap_or(node);
                return Err(par.error(
                    "max_depth 0 renders no light at all in Mitsuba (a black image); Weld refuses it: use 1 for directly visible emitters only",
                ));
            }
            desc.max_depth = d;
        }
        if let Some(r) = p.int("rr_depth")? {
            if r < 1 {
                let par = p.find("rr_depth").unwrap_or(node);
                return Err(par.error(format!("rr_depth must be at least 1, got {r}")));
            }
            desc.rr_depth = Some(r);
        }
        desc.hide_emitters = p.boolean("hide_emitters")?.unwrap_or(false);
        if desc.hide_emitters && desc.max_depth == 1 {
            let par = p.find("hide_emitters").unwrap_or(node);
            return Err(par.error(
                "hide_emitters with max_depth 1 renders no light at all (a black image); Weld refuses it",
            ));
        }
        // The estimator's own parameters (samples per technique, passes, time-outs,
        // guiding) change the noise only.
        self.finish_integrator(&p);
        Ok(desc)
    }

    /// Warnings for parameters nobody read: an integrator's parameters choose its
    /// estimator (the image-changing ones are read above), so they are never errors.
    fn finish_integrator(&mut self, p: &Props) {
        for (i, par) in p.params.iter().enumerate() {
            if !p.used[i].get() {
                let msg = format!(
                    "parameter '{}' of {} does not change the expected image in Weld: ignored",
                    crate::error::quote(par.attr("name").unwrap_or("")),
                    p.owner.describe()
                );
                self.warn(&par.loc, msg);
            }
        }
        for (i, obj) in p.objects.iter().enumerate() {
            if !p.objects_used[i].get() {
                let msg = format!("unused {} in {}", obj.describe(), p.owner.describe());
                self.warn(&obj.loc, msg);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::{load_str, FileOptions};
    use super::*;
    use std::path::Path;

    fn desc(integrator: &str) -> Result<IntegratorDesc> {
        let text = format!(r#"<scene version="3.0.0">{integrator}</scene>"#);
        let f = load_str(
            &text,
            Path::new("integrator-test.xml"),
            &FileOptions {
                quiet: true,
                ..FileOptions::default()
            },
        )?;
        Ok(f.integrator)
    }

    #[test]
    fn wrappers_take_the_nested_integrators_parameters() {
        let d = desc(
            r#"<integrator type="moment"><integrator type="path"><integer name="max_depth" value="2"/><boolean name="hide_emitters" value="true"/></integrator></integrator>"#,
        )
        .unwrap();
        assert_eq!(d.max_depth, 2);
        assert!(d.hide_emitters);
        let d = desc(
            r#"<integrator type="aov"><string name="aovs" value="dd.y:depth"/><integrator type="path" name="img"><integer name="max_depth" value="3"/><integer name="rr_depth" value="2"/></integrator></integrator>"#,
        )
        .unwrap();
        assert_eq!(
            d,
            IntegratorDesc {
                max_depth: 3,
                rr_depth: Some(2),
                hide_emitters: false
            }
        );
    }

    #[test]
    fn direct_is_two_segments_and_non_images_are_refused() {
        assert_eq!(desc(r#"<integrator type="direct"/>"#).unwrap().max_depth, 2);
        let e = desc(r#"<integrator type="depth"/>"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("distance"), "{e}");
        let e =
            desc(r#"<integrator type="aov"><string name="aovs" value="d:depth"/></integrator>"#)
                .unwrap_err()
                .to_string();
        assert!(e.contains("nested"), "{e}");
        assert_eq!(desc("").unwrap(), IntegratorDesc::DEFAULT);
    }

    #[test]
    fn bad_values_are_refused() {
        for bad in [
            r#"<integrator type="path"><integer name="rr_depth" value="0"/></integrator>"#,
            r#"<integrator type="path"><integer name="max_depth" value="1"/><boolean name="hide_emitters" value="true"/></integrator>"#,
            r#"<integrator type="path"><integer name="max_depth" value="-2"/></integrator>"#,
        ] {
            assert!(desc(bad).is_err(), "{bad}");
        }
    }
}
