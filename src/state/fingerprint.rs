//! The fingerprint of a render: what its image depends on besides the iterations, so that
//! sums are only continued or added when they estimate the same image.
//!
//! Items are `key=value` pairs. The settings are fingerprinted through their `Debug`
//! form, field by field (every field of [`Settings`], present and future, so a new
//! setting cannot be forgotten here), the scene through
//! [`Scene::write_content`] (every primitive, material, texture, light and the camera
//! with its reconstruction filter: whatever files and `-D` parameters built it), hashed.
//! A reconstruction filter with negative lobes adds an item of its own
//! ([`FILTER_WEIGHTS`]): negative sums are valid only there.
//! Thread counts and time budgets change nothing in the image and are not part of it.

use std::fmt::Write as _;

use sha2::{Digest, Sha256};

use crate::scene::Scene;
use crate::transport::{Algorithm, Settings};

/// The fingerprint item of a reconstruction filter with negative lobes, whose value is
/// [`FILTER_SIGNED`]: negative estimates, and sums, are valid. Without it, the filter's
/// weights are not negative.
pub const FILTER_WEIGHTS: &str = "filter_weights";
/// [`FILTER_WEIGHTS`] of a filter with negative lobes.
pub const FILTER_SIGNED: &str = "signed";

/// What a render's image depends on besides its iterations (see the module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fingerprint {
    items: Vec<(String, String)>,
}

/// A `fmt::Write` that hashes what is written, so that the `Debug` form of a large scene
/// is never held in memory.
struct HashWriter(Sha256);

impl std::fmt::Write for HashWriter {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        self.0.update(s.as_bytes());
        Ok(())
    }
}

/// Lower-case hexadecimal of `bytes`.
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

/// SHA-256 (hex) of what `write` writes.
fn hash_of(write: impl FnOnce(&mut dyn std::fmt::Write) -> std::fmt::Result) -> String {
    let mut h = HashWriter(Sha256::new());
    // Writing into a hash cannot fail.
    let _ = write(&mut h);
    hex(&h.0.finalize())
}

impl Fingerprint {
    /// The fingerprint of rendering `scene` with `algorithm` and `settings`.
    pub fn of(scene: &Scene, algorithm: Algorithm, settings: &Settings) -> Fingerprint {
        let cam = &scene.camera;
        let mut items = vec![
            ("algorithm", algorithm.name().to_string()),
            ("settings", format!("{settings:?}")),
            ("resolution", format!("{}x{}", cam.width, cam.height)),
            ("projection", format!("{:?}", cam.projection)),
            (
                "camera",
                hash_of(|w: &mut dyn std::fmt::Write| write!(w, "{cam:?}")),
            ),
            ("scene", hash_of(|w| scene.write_content(w))),
        ];
        // Only where negative sums are valid, so that the fingerprints of the renders with
        // other filters stay those of states written without the item.
        let signed = cam
            .filter
            .has_negative_lobes()
            .then(|| (FILTER_WEIGHTS, FILTER_SIGNED.to_string()));
        items.extend(signed);
        Fingerprint {
            items: items.into_iter().map(|(k, v)| (k.to_string(), v)).collect(),
        }
    }

    /// The `(key, value)` items, in order.
    pub fn items(&self) -> &[(String, String)] {
        &self.items
    }

    /// The value of the item `key`, if there is one.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.items
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The text form stored in state files: one `key=value` line per item.
    pub fn to_text(&self) -> String {
        self.items.iter().fold(String::new(), |mut s, (k, v)| {
            let _ = writeln!(s, "{k}={v}");
            s
        })
    }

    /// Parses [`Fingerprint::to_text`]; the error says what is wrong.
    pub fn from_text(text: &str) -> Result<Fingerprint, String> {
        let mut items = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let (k, v) = line.split_once('=').ok_or_else(|| {
                format!(
                    "fingerprint line {} is not key=value: '{}'",
                    i + 1,
                    crate::error::quote(line)
                )
            })?;
            items.push((k.to_string(), v.to_string()));
        }
        if items.is_empty() {
            return Err("the fingerprint is empty".into());
        }
        Ok(Fingerprint { items })
    }

    /// What differs between `self` (described as `ours`) and `theirs`: one phrase per
    /// item, naming the setting where the settings differ; empty when they are equal.
    pub fn differences(&self, ours: &str, other: &Fingerprint, theirs: &str) -> Vec<String> {
        let mut out = Vec::new();
        let get = |f: &Fingerprint, k: &str| {
            f.items
                .iter()
                .find(|(key, _)| key == k)
                .map(|(_, v)| v.clone())
        };
        let mut keys: Vec<&str> = self.items.iter().map(|(k, _)| k.as_str()).collect();
        for (k, _) in &other.items {
            if !keys.contains(&k.as_str()) {
                keys.push(k);
            }
        }
        for k in keys {
            let (a, b) = (get(self, k), get(other, k));
            if a == b {
                continue;
            }
            let show = |v: &Option<String>| match v {
                Some(v) => crate::error::quote(v),
                None => "nothing".into(),
            };
            out.push(match (k, &a, &b) {
                ("settings", Some(a), Some(b)) => settings_difference(a, ours, b, theirs),
                ("camera", _, _) => "the camera (placement or reconstruction filter)".into(),
                ("scene", _, _) => "the scene's content (its files or -D parameters)".into(),
                _ => format!("{k}: {} in {ours}, {} in {theirs}", show(&a), show(&b)),
            });
        }
        out
    }

    /// `Ok` when `other` equals `self`, else a one-line error naming what differs.
    pub fn check(&self, ours: &str, other: &Fingerprint, theirs: &str) -> Result<(), String> {
        let d = self.differences(ours, other, theirs);
        if d.is_empty() {
            Ok(())
        } else {
            Err(format!(
                "the fingerprints of {ours} and {theirs} differ: {}",
                d.join("; ")
            ))
        }
    }
}

/// The differing fields of two `Debug` forms of [`Settings`] (`Settings { a: 1, b: 2 }`).
fn settings_difference(a: &str, ours: &str, b: &str, theirs: &str) -> String {
    let fields = |s: &str| -> Vec<String> {
        let inner = s
            .trim()
            .trim_start_matches("Settings")
            .trim()
            .trim_start_matches('{')
            .trim_end_matches('}');
        split_top_level(inner)
    };
    let (fa, fb) = (fields(a), fields(b));
    let differing: Vec<String> = fa
        .iter()
        .zip(&fb)
        .filter(|(x, y)| x != y)
        .map(|(x, y)| {
            let name = x.split(':').next().unwrap_or("").trim();
            let value = |f: &str| f.split_once(':').map_or(f, |(_, v)| v).trim().to_string();
            format!(
                "{name}: {} in {ours}, {} in {theirs}",
                crate::error::quote(&value(x)),
                crate::error::quote(&value(y))
            )
        })
        .collect();
    if differing.is_empty() || fa.len() != fb.len() {
        format!("the settings ({} in {ours})", crate::error::quote(a))
    } else {
        differing.join("; ")
    }
}

/// Splits `s` at the commas outside brackets.
fn split_top_level(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let (mut depth, mut cur) = (0i32, String::new());
    for c in s.chars() {
        match c {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth -= 1,
            _ => {}
        }
        if c == ',' && depth == 0 {
            out.push(cur.trim().to_string());
            cur.clear();
        } else {
            cur.push(c);
        }
    }
    if !cur.trim().is_empty() {
        out.push(cur.trim().to_string());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Projection;
    use crate::scene::{CameraSettings, SceneSpec};

    fn scene(name: &str, w: u32) -> Scene {
        let cam = CameraSettings {
            width: w,
            height: 6,
            projection: Projection::Perspective,
        };
        SceneSpec::parse(name).unwrap().build(cam).unwrap()
    }

    /// Equal for equal renders; every setting, the algorithm, the resolution and the
    /// scene change it, and the difference is named.
    #[test]
    fn every_input_of_the_image_changes_the_fingerprint() {
        let s = Settings::default();
        let base = Fingerprint::of(&scene("smallvcm-0", 8), Algorithm::Vcm, &s);
        assert_eq!(
            base,
            Fingerprint::of(&scene("smallvcm-0", 8), Algorithm::Vcm, &s)
        );
        assert_eq!(Fingerprint::from_text(&base.to_text()).unwrap(), base);
        let changed: Vec<(Settings, &str)> = vec![
            (
                Settings {
                    seed: 7,
                    ..s.clone()
                },
                "seed",
            ),
            (
                Settings {
                    max_path_length: 3,
                    ..s.clone()
                },
                "max_path_length",
            ),
            (
                Settings {
                    min_path_length: 1,
                    ..s.clone()
                },
                "min_path_length",
            ),
            (
                Settings {
                    radius_factor: 0.01,
                    ..s.clone()
                },
                "radius_factor",
            ),
            (
                Settings {
                    radius_alpha: 0.5,
                    ..s.clone()
                },
                "radius_alpha",
            ),
            (
                Settings {
                    light_paths: Some(9),
                    ..s.clone()
                },
                "light_paths",
            ),
            (
                Settings {
                    mis_power: 2.0,
                    ..s.clone()
                },
                "mis_power",
            ),
            (
                Settings {
                    radius_scale: 2.0,
                    ..s.clone()
                },
                "radius_scale",
            ),
            (
                Settings {
                    memory_efficient: true,
                    ..s.clone()
                },
                "memory_efficient",
            ),
        ];
        for (t, name) in changed {
            let f = Fingerprint::of(&scene("smallvcm-0", 8), Algorithm::Vcm, &t);
            let d = base.differences("a", &f, "b").join("; ");
            assert!(d.starts_with(name), "{name}: {d}");
        }
        let f = Fingerprint::of(&scene("smallvcm-0", 8), Algorithm::Bpt, &s);
        assert!(base
            .check("a", &f, "b")
            .unwrap_err()
            .contains("algorithm: vcm in a, bpt in b"));
        let f = Fingerprint::of(&scene("smallvcm-0", 9), Algorithm::Vcm, &s);
        assert!(base.check("a", &f, "b").unwrap_err().contains("resolution"));
        let f = Fingerprint::of(&scene("smallvcm-1", 8), Algorithm::Vcm, &s);
        assert!(base
            .check("a", &f, "b")
            .unwrap_err()
            .contains("scene's content"));
        // A filter with negative lobes says so (negative sums are valid there); others
        // add nothing.
        use super::{FILTER_SIGNED, FILTER_WEIGHTS};
        let mut lanczos = scene("smallvcm-0", 8);
        let filter = crate::filter::Filter::parse("lanczos").unwrap();
        lanczos.camera.filter = crate::filter::ImageFilter::new(filter).unwrap();
        let f = Fingerprint::of(&lanczos, Algorithm::Vcm, &s);
        assert_eq!(f.get(FILTER_WEIGHTS), Some(FILTER_SIGNED));
        assert_eq!(base.get(FILTER_WEIGHTS), None);
        assert_eq!(base.get("resolution"), Some("8x6"));
        assert!(Fingerprint::from_text("").is_err());
        assert!(Fingerprint::from_text("no equals sign").is_err());
    }
}
