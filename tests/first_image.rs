//! The command line's conveniences: render options without the word `render`, `--spp`,
//! the summary's grammar and its mean relative standard error. (`weld` with no arguments,
//! the first image, is tested in `tests/cli.rs`; the progress text by the binary's unit
//! tests, since the bar shows only on a terminal.)

use std::path::{Path, PathBuf};
use std::process::Command;

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("weld-first-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `weld ARGS` in `dir`: (exit status, stderr).
fn weld(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_weld"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn render_options_work_without_the_word_render() {
    let dir = temp_dir("bare");
    let (code, err) = weld(&dir, &["-a", "pt", "-r", "16x12", "-i", "2"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(dir.join("smallvcm-0_pt.png").is_file());
    let (code, err) = weld(&dir, &["cornell", "-i", "4", "-r", "16x12"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("4 iterations"), "{err}");
    assert!(dir.join("cornell_vcm.png").is_file());
    // The other subcommands keep working, and an unknown word is a scene name.
    let (code, _) = weld(&dir, &["scenes"]);
    assert_eq!(code, Some(0));
    let (code, err) = weld(&dir, &["no-such-scene", "-r", "8x8"]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("unknown scene 'no-such-scene'") && err.lines().count() == 1,
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn spp_is_an_alias_of_iterations_and_one_iteration_is_singular() {
    let dir = temp_dir("spp");
    for args in [
        &["render", "furnace", "-r", "8x8", "--spp", "3"][..],
        &["furnace", "-r", "8x8", "--spp", "3"][..],
        &["furnace", "-r", "8x8", "-i", "3"][..],
    ] {
        let (code, err) = weld(&dir, args);
        assert_eq!(code, Some(0), "{err}");
        assert!(err.contains(": 3 iterations in"), "{args:?}: {err}");
        assert!(err.contains("mean relative standard error"), "{err}");
    }
    let (code, err) = weld(&dir, &["render", "furnace", "-r", "8x8"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains(": 1 iteration in"), "{err}");
    // One iteration has no spread: no error estimate.
    assert!(!err.contains("standard error"), "{err}");
    let (code, err) = weld(&dir, &["render", "--spp", "0"]);
    assert_eq!(code, Some(2), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn denoise_without_the_feature_says_how_to_enable_it() {
    if cfg!(feature = "oidn") {
        println!("skipped: this build has the oidn feature");
        return;
    }
    let dir = temp_dir("denoise");
    let (code, err) = weld(&dir, &["cornell", "-r", "8x8", "--denoise"]);
    assert_eq!(code, Some(2));
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--features oidn"), "{err}");
    assert!(
        std::fs::read_dir(&dir).unwrap().next().is_none(),
        "nothing written"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// With the `oidn` feature (and the library found at build time): `--denoise` writes the
/// denoised image beside the raw one, finite and of the same size, and less noisy than
/// the raw image by its pixel-to-pixel differences (at two samples a pixel these are
/// mostly noise).
#[cfg(feature = "oidn")]
#[test]
fn denoise_writes_the_denoised_image_beside_the_raw_one() {
    use weld::image_io::read_image;
    let dir = temp_dir("denoised");
    let (code, err) = weld(
        &dir,
        &[
            "cornell",
            "-a",
            "pt",
            "-r",
            "48x32",
            "-i",
            "2",
            "--denoise",
            "-o",
            "out.pfm",
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    let raw = read_image(&dir.join("out.pfm")).unwrap();
    let denoised = read_image(&dir.join("out.denoised.pfm")).unwrap();
    assert_eq!((raw.width, raw.height), (denoised.width, denoised.height));
    assert!(denoised.data.iter().all(|p| p.is_finite()));
    let roughness = |img: &weld::image_io::Image| -> f64 {
        img.data
            .windows(2)
            .map(|w| f64::from((w[0].x - w[1].x).abs()))
            .sum::<f64>()
    };
    assert!(
        roughness(&denoised) < roughness(&raw),
        "denoising did not smooth the image"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
