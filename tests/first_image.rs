//! The command line's conveniences: render options without the word `render`, `--spp`,
//! the summary's grammar and its mean relative standard error. (`weld` with no arguments,
//! the first image, is tested in `tests/cli.rs`; the progress text by the binary's unit
//! tests, since the bar shows only on a terminal.)

mod support;

use support::{ok, refused, run, TempDir};

#[test]
fn render_options_work_without_the_word_render() {
    let dir = TempDir::new("bare");
    ok(&dir, &["-a", "pt", "-r", "16x12", "-i", "2"]);
    assert!(dir.join("smallvcm-0_pt.png").is_file());
    let err = ok(&dir, &["cornell", "-i", "4", "-r", "16x12"]).stderr;
    assert!(err.contains("4 iterations"), "{err}");
    assert!(dir.join("cornell_vcm.png").is_file());
    // The other subcommands keep working, and an unknown word is a scene name.
    ok(&dir, &["scenes"]);
    let err = refused(&dir, &["no-such-scene", "-r", "8x8"]);
    assert!(err.contains("unknown scene 'no-such-scene'"), "{err}");
}

#[test]
fn spp_is_an_alias_of_iterations_and_one_iteration_is_singular() {
    let dir = TempDir::new("spp");
    for args in [
        &["render", "furnace", "-r", "8x8", "--spp", "3"][..],
        &["furnace", "-r", "8x8", "--spp", "3"][..],
        &["furnace", "-r", "8x8", "-i", "3"][..],
    ] {
        let err = ok(&dir, args).stderr;
        assert!(err.contains(": 3 iterations in"), "{args:?}: {err}");
        assert!(err.contains("mean relative standard error"), "{err}");
    }
    let err = ok(&dir, &["render", "furnace", "-r", "8x8"]).stderr;
    assert!(err.contains(": 1 iteration in"), "{err}");
    // One iteration has no spread: no error estimate.
    assert!(!err.contains("standard error"), "{err}");
    let out = run(&dir, &["render", "--spp", "0"]);
    assert_eq!(out.code, Some(2), "{}", out.describe());
}

#[test]
fn denoise_without_the_feature_says_how_to_enable_it() {
    if cfg!(feature = "oidn") {
        println!("skipped: this build has the oidn feature");
        return;
    }
    let dir = TempDir::new("denoise");
    let err = refused(&dir, &["cornell", "-r", "8x8", "--denoise"]);
    assert!(err.contains("--features oidn"), "{err}");
    assert!(dir.entries().is_empty(), "nothing written");
}

/// With the `oidn` feature (and the library found at build time): `--denoise` writes the
/// denoised image beside the raw one, finite and of the same size, and less noisy than
/// the raw image by its pixel-to-pixel differences (at two samples a pixel these are
/// mostly noise).
#[cfg(feature = "oidn")]
#[test]
fn denoise_writes_the_denoised_image_beside_the_raw_one() {
    use weld::image_io::read_image;
    let dir = TempDir::new("denoised");
    ok(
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
}
