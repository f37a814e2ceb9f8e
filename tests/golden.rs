//! Bit-identity of the images across refactorings: every built-in scene with every
//! algorithm (and the settings that change the walks: memory-efficient VCM, per-pixel
//! radii, the power heuristic, the orthographic camera, path-length limits, light path
//! counts, mesh and file scenes), hashed bit for bit and compared with the hashes stored in
//! `tests/data/golden-hashes.txt`. A changed hash means a changed image: intended
//! changes rewrite the file with `WELD_BLESS_GOLDEN=1 cargo test --release --test golden`
//! and say why in the commit.
//!
//! Every case is rendered twice: with the instruction set the processor offers (the
//! x86-64-v3 copies of the hot code and their SIMD kernels, where it has them) and with
//! the baseline copies ([`weld::platform::isa`]), which must give the same bits.
//!
//! The scenes of `../shared/scenes` are hashed too where that directory exists (the
//! public scenes go through the BVH, the Mitsuba loader and textures); without it those
//! cases are skipped, saying so.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use weld::camera::Projection;
use weld::math::Rgb;
use weld::platform::isa::{self, Isa};
use weld::render::IterationRenderer;
use weld::scene::mitsuba::FileOptions;
use weld::scene::{CameraSettings, SceneSpec};
use weld::transport::observer::NoObserver;
use weld::transport::{Algorithm, RadiusMode, Settings};

const ALGORITHMS: [&str; 7] = ["el", "pt", "lt", "ppm", "bpm", "bpt", "vcm"];
const ITERATIONS: u32 = 2;

/// One hashed render.
struct Case {
    name: String,
    scene: String,
    algorithm: &'static str,
    size: (u32, u32),
    projection: Projection,
    settings: Settings,
}

fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    let mut add = |scene: &str,
                   algorithm: &'static str,
                   size: (u32, u32),
                   projection: Projection,
                   variant: &str,
                   settings: Settings| {
        let mut name = format!("{scene} {algorithm} {}x{}", size.0, size.1);
        if !variant.is_empty() {
            name = format!("{name} {variant}");
        }
        cases.push(Case {
            name,
            scene: scene.to_string(),
            algorithm,
            size,
            projection,
            settings,
        });
    };
    let d = Settings::default;
    let persp = Projection::Perspective;
    // Every built-in scene (the flags one at a time and all together) with every algorithm.
    let scenes = [
        "smallvcm-0",
        "smallvcm-1",
        "smallvcm-2",
        "smallvcm-3",
        "cornell",
        "furnace",
        "cornell:light-sun+large-mirror",
        "cornell:light-point+large-glass+glossy-floor",
        "cornell:light-background+small-mirror",
        "cornell:light-ceiling+light-sun+light-point+light-background+large-glass+small-mirror+small-glass+glossy-floor",
    ];
    for scene in scenes {
        for algorithm in ALGORITHMS {
            add(scene, algorithm, (40, 32), persp, "", d());
        }
    }
    // The tests' Mitsuba scene (OBJ meshes through the BVH, the file loader).
    let file = data("cornell-scene/cornell.xml");
    for algorithm in ALGORITHMS {
        add(&file, algorithm, (32, 32), persp, "", d());
    }
    // The settings that change the walks, on the presets.
    for scene in ["smallvcm-0", "smallvcm-1", "smallvcm-2", "smallvcm-3"] {
        for algorithm in ["bpm", "vcm"] {
            let me = Settings {
                memory_efficient: true,
                ..d()
            };
            add(scene, algorithm, (40, 32), persp, "memory-efficient", me);
        }
        for algorithm in ["ppm", "bpm", "vcm"] {
            let pixel = Settings {
                radius_mode: RadiusMode::Pixel,
                radius_scale: 2.0,
                ..d()
            };
            add(scene, algorithm, (40, 32), persp, "pixel-radius", pixel);
        }
        for algorithm in ["pt", "bpt", "vcm"] {
            let power = Settings {
                mis_power: 2.0,
                ..d()
            };
            add(scene, algorithm, (40, 32), persp, "mis-power-2", power);
        }
        for algorithm in ALGORITHMS {
            add(
                scene,
                algorithm,
                (40, 32),
                Projection::Orthographic,
                "ortho",
                d(),
            );
        }
        let limits = Settings {
            max_path_length: 4,
            min_path_length: 2,
            radius_factor: 0.01,
            radius_alpha: 0.5,
            seed: 99,
            light_paths: Some(700),
            ..d()
        };
        for algorithm in ["pt", "lt", "bpt", "vcm"] {
            add(scene, algorithm, (40, 32), persp, "limits", limits.clone());
        }
    }
    // The BVH over a million triangles.
    for algorithm in ["pt", "vcm"] {
        add("bench-mesh", algorithm, (24, 24), persp, "", d());
    }
    // The public scenes where ../shared is present.
    for (rel, size) in [
        ("scenes/cornell/cornell.xml", (32, 32)),
        ("scenes/cbox/cbox.xml", (24, 24)),
        ("scenes/spaceship/spaceship.xml", (32, 18)),
    ] {
        let path = shared_dir().join(rel).display().to_string();
        for algorithm in ["pt", "bpt", "vcm"] {
            add(&path, algorithm, size, persp, "", d());
        }
    }
    cases
}

fn data(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
        .display()
        .to_string()
}

fn shared_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared")
}

/// The case's name in the hash file: scene files by their path below the repository or
/// `../shared`, so that the file does not depend on where the checkout lies.
fn stored_name(name: &str) -> String {
    let repo = format!("{}/", env!("CARGO_MANIFEST_DIR"));
    name.replace(&repo, "")
}

/// FNV-1a over the bits of every pixel of every iteration.
fn fnv(hash: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *hash ^= b as u64;
        *hash = hash.wrapping_mul(0x100_0000_01b3);
    }
}

fn render_hash(case: &Case) -> Option<u64> {
    let spec = SceneSpec::parse(&case.scene).unwrap();
    if let SceneSpec::File(path) = &spec {
        if !path.exists() {
            return None;
        }
    }
    let opts = FileOptions {
        quiet: true,
        ..FileOptions::default()
    };
    let scene = spec
        .build_with(
            CameraSettings {
                width: case.size.0,
                height: case.size.1,
                projection: case.projection,
            },
            &opts,
        )
        .unwrap_or_else(|e| panic!("{}: {e}", case.name));
    let algorithm = Algorithm::parse(case.algorithm).unwrap();
    let mut renderer = IterationRenderer::default();
    let mut pixels = vec![Rgb::ZERO; (case.size.0 * case.size.1) as usize];
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for iteration in 0..ITERATIONS {
        renderer.render(
            &scene,
            algorithm,
            &case.settings,
            iteration,
            &mut pixels,
            &NoObserver,
        );
        for p in &pixels {
            for c in [p.x, p.y, p.z] {
                fnv(&mut hash, &c.to_bits().to_le_bytes());
            }
        }
    }
    Some(hash)
}

fn hash_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/golden-hashes.txt")
}

fn stored() -> BTreeMap<String, String> {
    let text = std::fs::read_to_string(hash_file()).unwrap_or_default();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .filter_map(|l| l.rsplit_once(' '))
        .map(|(name, hash)| (name.to_string(), hash.to_string()))
        .collect()
}

#[test]
fn images_are_bit_identical_to_the_stored_hashes() {
    let bless = std::env::var_os("WELD_BLESS_GOLDEN").is_some();
    let stored = stored();
    let mut out = String::from(
        "# FNV-1a hashes of the pixel bits of two iterations per case (tests/golden.rs).\n",
    );
    let mut mismatches = Vec::new();
    let mut skipped = 0;
    let mut compared = 0;
    for case in cases() {
        let name = stored_name(&case.name);
        let detected = isa::select(Isa::detect());
        let hash = render_hash(&case);
        if detected != Isa::Baseline {
            isa::select(Isa::Baseline);
            let baseline = render_hash(&case);
            isa::select(detected);
            if baseline != hash {
                mismatches.push(format!(
                    "{name}: {} gives {hash:016x?}, the baseline copies {baseline:016x?}",
                    detected.name()
                ));
            }
        }
        let Some(hash) = hash else {
            skipped += 1;
            // Keep the stored hash of a scene that is absent here.
            if let Some(h) = stored.get(&name) {
                writeln!(out, "{name} {h}").unwrap();
            }
            continue;
        };
        let hash = format!("{hash:016x}");
        writeln!(out, "{name} {hash}").unwrap();
        match stored.get(&name) {
            Some(h) if *h == hash => compared += 1,
            Some(h) => mismatches.push(format!("{name}: stored {h}, rendered {hash}")),
            None if bless => {}
            None => mismatches.push(format!("{name}: no stored hash")),
        }
    }
    if skipped > 0 {
        eprintln!("skipping {skipped} cases: ../shared is absent");
    }
    if bless {
        std::fs::write(hash_file(), out).unwrap();
        eprintln!("wrote {}", hash_file().display());
        return;
    }
    assert!(compared > 0);
    assert!(
        mismatches.is_empty(),
        "{} of {} images changed:\n{}",
        mismatches.len(),
        compared + mismatches.len(),
        mismatches.join("\n")
    );
}
