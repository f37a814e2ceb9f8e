//! Where Weld approximates Mitsuba 3: each approximation is warned once per scene, at the
//! first element that needs it (the README's "Mitsuba 3 compatibility" table lists them).

use super::super::parser::Loc;
use super::Loader;

/// The approximations of Mitsuba 3's plugins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Approx {
    /// `envmap`: looked up at the nearest pixel (Mitsuba interpolates bilinearly).
    EnvmapNearest,
}

impl Approx {
    /// What Weld does instead, as the warning says it.
    fn describe(self) -> &'static str {
        match self {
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
