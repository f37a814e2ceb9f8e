//! Integration tests of the `weld` command line: error handling (exit status 2, one line
//! on stderr, nothing left behind), output formats, the summary line, `weld scenes`,
//! determinism across thread counts, every algorithm on every preset, and `weld` with no
//! arguments.
//!
//! Every case runs the real binary in its own fresh temporary directory.

mod support;

use std::fs;
use std::path::Path;
use std::time::{Duration, Instant};

use support::{entries, ok, refused, TempDir};
use weld::image_io::read_image;

const ALGORITHMS: [&str; 7] = ["el", "pt", "lt", "ppm", "bpm", "bpt", "vcm"];
const PRESETS: [&str; 6] = [
    "smallvcm-0",
    "smallvcm-1",
    "smallvcm-2",
    "smallvcm-3",
    "cornell",
    "furnace",
];
const FLAGS: [&str; 9] = [
    "light-ceiling",
    "light-sun",
    "light-point",
    "light-background",
    "large-mirror",
    "large-glass",
    "small-mirror",
    "small-glass",
    "glossy-floor",
];

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The numbers of the summary line `ALGO SCENE WxH: N iterations in S s (R it/s) -> FILE`.
#[derive(Debug)]
struct Summary {
    iterations: u64,
    seconds: f64,
    rate: f64,
}

/// A token with surrounding punctuation removed, as a number.
fn number(tok: &str) -> Option<f64> {
    tok.trim_matches(|c: char| !(c.is_ascii_digit() || c == '.'))
        .parse()
        .ok()
}

/// Checks that `line` names the algorithm, scene and resolution and reads its counts.
fn parse_summary(line: &str, algorithm: &str, scene: &str, resolution: &str) -> Summary {
    let toks: Vec<&str> = line.split_whitespace().collect();
    let word = |w: &str| {
        toks.iter()
            .any(|t| t.trim_matches(|c: char| ",:;()".contains(c)) == w)
    };
    assert!(
        word(algorithm),
        "summary lacks algorithm {algorithm}: {line}"
    );
    assert!(word(scene), "summary lacks scene {scene}: {line}");
    assert!(word(resolution), "summary lacks {resolution}: {line}");
    let before = |pred: &dyn Fn(&str) -> bool| -> Option<f64> {
        toks.windows(2)
            .find(|w| pred(w[1]) && number(w[0]).is_some())
            .and_then(|w| number(w[0]))
    };
    let iterations = before(&|t| t.starts_with("iteration"))
        .unwrap_or_else(|| panic!("summary lacks an iteration count: {line}"));
    assert_eq!(iterations.fract(), 0.0, "{line}");
    let seconds = before(&|t| t == "s" || t == "s," || t == "seconds")
        .unwrap_or_else(|| panic!("summary lacks seconds: {line}"));
    let rate =
        before(&|t| t.starts_with("it/s")).unwrap_or_else(|| panic!("summary lacks it/s: {line}"));
    Summary {
        iterations: iterations as u64,
        seconds,
        rate,
    }
}

/// Stderr of a successful render: exactly one line (no progress bar, no escapes).
fn only_line(err: &str) -> &str {
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(
        lines.len(),
        1,
        "stderr must be just the summary line: {err:?}"
    );
    assert!(
        !err.contains('\r') && !err.contains('\x1b'),
        "progress output on a non-terminal stderr: {err:?}"
    );
    lines[0]
}

/// The float samples of a PFM file (after its three header lines).
fn pfm_floats(bytes: &[u8]) -> Vec<f32> {
    let mut newlines = 0;
    let mut start = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\n' {
            newlines += 1;
            if newlines == 3 {
                start = i + 1;
                break;
            }
        }
    }
    assert_eq!(newlines, 3, "PFM header is not three lines");
    let little = text(&bytes[..start])
        .lines()
        .nth(2)
        .unwrap()
        .trim()
        .starts_with('-');
    bytes[start..]
        .chunks_exact(4)
        .map(|c| {
            let b = [c[0], c[1], c[2], c[3]];
            if little {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            }
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// 1. Errors
// ---------------------------------------------------------------------------------------

/// Adds `-r 16x16` and `-a el` unless the case sets them, so a wrongly accepted case
/// finishes quickly (and then fails on its exit status) instead of rendering 512x512.
fn quick(args: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    if !args.contains(&"-r") {
        v.extend(["-r".into(), "16x16".into()]);
    }
    if !args.contains(&"-a") {
        v.extend(["-a".into(), "el".into()]);
    }
    v
}

/// Runs a command that must be refused ([`support::refused`]) with an error line that
/// contains every `needle`. Returns the line.
fn expect_error(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let err = refused(dir, args);
    for n in needles {
        assert!(
            err.contains(n),
            "error line lacks '{n}': weld {}: {err}",
            args.join(" ")
        );
    }
    err
}

/// One render error case in a fresh directory, which must be empty afterwards.
fn render_error(args: &[&str], needles: &[&str]) {
    let dir = TempDir::new("err");
    let mut full = vec!["render".to_string()];
    full.extend(quick(args));
    let full: Vec<&str> = full.iter().map(String::as_str).collect();
    expect_error(dir.path(), &full, needles);
    assert_eq!(
        dir.entries(),
        Vec::<String>::new(),
        "files left behind by: weld {}",
        full.join(" ")
    );
}

#[test]
fn unknown_scene_flag_and_algorithm() {
    render_error(&["nosuch"], &["nosuch"]);
    render_error(&["cornell:light-moon"], &["light-moon"]);
    render_error(&["cornell:"], &["cornell:"]);
    render_error(&["smallvcm-4"], &["smallvcm-4"]);
    render_error(&["-a", "xyz"], &["xyz"]);
}

#[test]
fn malformed_resolutions() {
    for r in ["512", "axb", "0x512", "512x0", "-5x5", "x", "16x", "1.5x2"] {
        render_error(&["-r", r], &["-r", r]);
    }
}

#[test]
fn resolution_too_big_for_memory_fails_fast() {
    for r in ["100000x100000", "4294967296x4294967296"] {
        let start = Instant::now();
        render_error(&["-r", r], &["-r", r]);
        let t = start.elapsed();
        assert!(t < Duration::from_secs(2), "-r {r} took {t:?} to fail");
    }
}

#[test]
fn bad_counts_and_times() {
    render_error(&["-i", "-3"], &["-i", "-3"]);
    render_error(&["-i", "abc"], &["-i", "abc"]);
    render_error(&["-i", "0"], &["-i", "0"]);
    render_error(&["-i", "1.5"], &["-i", "1.5"]);
    render_error(&["-t", "-1"], &["-t", "-1"]);
    render_error(&["-t", "abc"], &["-t", "abc"]);
    render_error(&["-t", "nan"], &["-t", "nan"]);
    render_error(&["-t", "inf"], &["-t", "inf"]);
    render_error(&["-t", "0"], &["-t", "0"]);
    render_error(&["--seed", "abc"], &["--seed", "abc"]);
}

#[test]
fn bad_radius_and_path_options() {
    for f in ["nan", "inf", "-1", "0", "abc"] {
        render_error(&["--radius-factor", f], &["--radius-factor", f]);
    }
    render_error(&["--radius-alpha", "2"], &["--radius-alpha", "2"]);
    render_error(&["--radius-alpha", "-0.5"], &["--radius-alpha", "-0.5"]);
    render_error(&["--radius-alpha", "nan"], &["--radius-alpha", "nan"]);
    render_error(&["--max-path-length", "-1"], &["--max-path-length", "-1"]);
    render_error(&["--max-path-length", "0"], &["--max-path-length", "0"]);
    render_error(
        &["--min-path-length", "5", "--max-path-length", "2"],
        &["--min-path-length", "--max-path-length"],
    );
    render_error(&["--min-path-length", "-2"], &["--min-path-length", "-2"]);
}

#[test]
fn bad_threads_and_camera() {
    render_error(&["--threads", "0"], &["--threads", "0"]);
    render_error(&["--threads", "-2"], &["--threads", "-2"]);
    render_error(&["--threads", "two"], &["--threads", "two"]);
    render_error(&["--camera", "fisheye"], &["--camera", "fisheye"]);
}

#[test]
fn unwritable_output_paths() {
    render_error(
        &["-o", "/nonexistent-dir/x.png"],
        &["/nonexistent-dir/x.png"],
    );
    render_error(&["-o", "missing/x.pfm"], &["missing/x.pfm"]);

    // An existing directory named like an image: refused, and the directory stays as is.
    let dir = TempDir::new("outdir");
    fs::create_dir(dir.join("d.png")).unwrap();
    let args = ["render", "-r", "16x16", "-a", "el", "-o", "d.png"];
    expect_error(dir.path(), &args, &["d.png"]);
    assert_eq!(dir.entries(), ["d.png"]);
    assert!(dir.join("d.png").is_dir());
    assert_eq!(entries(&dir.join("d.png")), Vec::<String>::new());

    // An existing directory without an extension.
    let dir = TempDir::new("outdir2");
    fs::create_dir(dir.join("d")).unwrap();
    let args = ["render", "-r", "16x16", "-a", "el", "-o", "d"];
    expect_error(dir.path(), &args, &["d"]);
    assert_eq!(dir.entries(), ["d"]);
    assert_eq!(entries(&dir.join("d")), Vec::<String>::new());
}

#[test]
fn unknown_extensions() {
    render_error(&["-o", "x.jpg"], &["x.jpg"]);
    render_error(&["-o", "x"], &["x", "extension"]);
    render_error(&["-o", "x.png.tmp"], &["x.png.tmp"]);
}

#[test]
fn unknown_options() {
    render_error(&["--bogus"], &["--bogus"]);
    render_error(&["-i"], &["-i"]);
    render_error(&["cornell", "furnace"], &["furnace"]);

    let dir = TempDir::new("bogus-cmd");
    expect_error(dir.path(), &["--bogus"], &["--bogus"]);
    expect_error(dir.path(), &["scenes", "--bogus"], &["--bogus"]);
    assert_eq!(dir.entries(), Vec::<String>::new());
}

/// Values that start with '-' but are not numbers must reach the option's own check (and
/// its message naming the option), not be taken for unknown flags.
#[test]
fn hyphen_prefixed_values_are_reported_against_their_option() {
    render_error(&["-i", "-3x"], &["-i", "-3x"]);
    render_error(&["-t", "-x"], &["-t", "-x"]);
    render_error(&["--seed", "-abc"], &["--seed", "-abc"]);
    render_error(&["--threads", "-x"], &["--threads", "-x"]);
    render_error(&["--radius-factor", "-nan"], &["--radius-factor", "-nan"]);
    render_error(&["--camera", "-x"], &["--camera", "-x"]);
    render_error(&["-a", "-x"], &["-x"]);
    render_error(&["--max-path-length", "-x"], &["--max-path-length", "-x"]);
}

// ---------------------------------------------------------------------------------------
// 2. Success: formats, summary line, time budget
// ---------------------------------------------------------------------------------------

#[test]
fn every_output_format_writes_exactly_that_file() {
    for ext in ["pfm", "exr", "hdr", "png"] {
        let dir = TempDir::new(ext);
        let name = format!("a.{ext}");
        let args = ["render", "-r", "16x8", "-a", "el", "-o", &name];
        let err = ok(dir.path(), &args).stderr;
        assert_eq!(
            dir.entries(),
            std::slice::from_ref(&name),
            "weld {}",
            args.join(" ")
        );
        let s = parse_summary(only_line(&err), "el", "smallvcm-0", "16x8");
        assert_eq!(s.iterations, 1, "{err}");

        let path = dir.join(&name);
        if ext == "pfm" {
            let bytes = fs::read(&path).unwrap();
            assert!(
                bytes.starts_with(b"PF\n16 8\n"),
                "PFM header: {:?}",
                &bytes[..12]
            );
            let floats = pfm_floats(&bytes);
            assert_eq!(floats.len(), 16 * 8 * 3);
            assert!(floats.iter().all(|v| v.is_finite()));
            assert!(floats.iter().any(|&v| v > 0.0), "black image");
        }
        let img = read_image(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((img.width, img.height), (16, 8), "{name}");
        assert_eq!(img.data.len(), 16 * 8, "{name}");
    }
}

#[test]
fn output_extension_is_case_insensitive_and_may_be_in_a_subdirectory() {
    let dir = TempDir::new("sub");
    fs::create_dir(dir.join("out")).unwrap();
    ok(
        dir.path(),
        &["render", "-r", "16x8", "-a", "el", "-o", "out/B.PFM"],
    );
    assert_eq!(dir.entries(), ["out"]);
    assert_eq!(entries(&dir.join("out")), ["B.PFM"]);
    assert!(fs::read(dir.join("out/B.PFM"))
        .unwrap()
        .starts_with(b"PF\n16 8\n"));
}

#[test]
fn overwriting_an_existing_output_leaves_no_temporary_file() {
    let dir = TempDir::new("overwrite");
    fs::write(dir.join("a.pfm"), b"old").unwrap();
    ok(
        dir.path(),
        &["render", "-r", "16x8", "-a", "el", "-o", "a.pfm"],
    );
    assert_eq!(dir.entries(), ["a.pfm"]);
    assert!(fs::read(dir.join("a.pfm"))
        .unwrap()
        .starts_with(b"PF\n16 8\n"));
}

#[test]
fn time_budget_runs_at_least_one_iteration() {
    let dir = TempDir::new("time");
    let args = [
        "render", "cornell", "-a", "pt", "-r", "16x16", "-t", "0.2", "-o", "t.pfm",
    ];
    let start = Instant::now();
    let err = ok(dir.path(), &args).stderr;
    let wall = start.elapsed();
    assert!(wall < Duration::from_secs(5), "-t 0.2 took {wall:?}");
    assert_eq!(dir.entries(), ["t.pfm"]);
    let s = parse_summary(only_line(&err), "pt", "cornell", "16x16");
    assert!(s.iterations >= 1, "{err}");
    assert!(s.seconds >= 0.15 && s.seconds < 5.0, "{err}");
    assert!(s.rate > 0.0, "{err}");
}

#[test]
fn time_budget_wins_over_iterations() {
    // A huge -i with a short -t must stop after the time, not the iterations.
    let dir = TempDir::new("time-wins");
    let start = Instant::now();
    ok(
        dir.path(),
        &[
            "render",
            "-a",
            "el",
            "-r",
            "16x16",
            "-i",
            "1000000000",
            "-t",
            "0.1",
            "-o",
            "a.pfm",
        ],
    );
    assert!(start.elapsed() < Duration::from_secs(5));
    assert_eq!(dir.entries(), ["a.pfm"]);
}

#[test]
fn summary_line_names_algorithm_scene_resolution_iterations_and_rate() {
    let dir = TempDir::new("summary");
    let args = [
        "render", "furnace", "-a", "bpt", "-r", "24x16", "-i", "3", "-o", "s.pfm",
    ];
    let err = ok(dir.path(), &args).stderr;
    // stderr is a pipe here: no progress bar, only the summary line.
    let line = only_line(&err);
    let s = parse_summary(line, "bpt", "furnace", "24x16");
    assert_eq!(s.iterations, 3, "{line}");
    assert!(s.seconds >= 0.0 && s.seconds < 10.0, "{line}");
    assert!(s.rate > 0.0, "{line}");
    // The rate is consistent with the other two numbers (both are rounded to 2 places).
    if s.seconds >= 0.05 {
        let expect = s.iterations as f64 / s.seconds;
        assert!((s.rate - expect).abs() <= 0.2 * expect, "{line}");
    }
    assert_eq!(dir.entries(), ["s.pfm"]);
}

// ---------------------------------------------------------------------------------------
// 3. weld scenes
// ---------------------------------------------------------------------------------------

#[test]
fn scenes_lists_presets_and_flags() {
    let dir = TempDir::new("scenes");
    let out = ok(dir.path(), &["scenes"]);
    assert!(out.stderr.is_empty(), "{}", out.describe());
    let list = out.stdout_text();
    let words: Vec<&str> = list.split_whitespace().collect();
    for name in PRESETS.iter().chain(FLAGS.iter()) {
        assert!(words.contains(name), "`weld scenes` lacks {name}:\n{list}");
    }
    assert!(list.contains("cornell:"), "{list}");
    assert_eq!(dir.entries(), Vec::<String>::new());
}

// ---------------------------------------------------------------------------------------
// 4. Determinism
// ---------------------------------------------------------------------------------------

/// Renders cornell at 24x16, 2 iterations, into `dir/name`, and returns the file.
fn render_bytes(dir: &TempDir, algorithm: &str, seed: &str, threads: &str, name: &str) -> Vec<u8> {
    let args = [
        "render",
        "cornell",
        "-a",
        algorithm,
        "-r",
        "24x16",
        "-i",
        "2",
        "--seed",
        seed,
        "-o",
        name,
        "--threads",
        threads,
    ];
    ok(dir.path(), &args);
    fs::read(dir.join(name)).unwrap()
}

#[test]
fn same_seed_same_image_for_any_thread_count() {
    for alg in ["pt", "vcm", "bpm", "lt"] {
        let dir = TempDir::new(&format!("det-{alg}"));
        let one = render_bytes(&dir, alg, "7", "1", "t1.pfm");
        let two = render_bytes(&dir, alg, "7", "2", "t2.pfm");
        let three = render_bytes(&dir, alg, "7", "3", "t3.pfm");
        let floats = pfm_floats(&one);
        assert_eq!(floats.len(), 24 * 16 * 3);
        assert!(floats.iter().any(|&v| v > 0.0), "{alg}: black image");
        assert!(one == two, "{alg}: --threads 1 and --threads 2 differ");
        assert!(one == three, "{alg}: --threads 1 and --threads 3 differ");
        let again = render_bytes(&dir, alg, "7", "2", "again.pfm");
        assert!(two == again, "{alg}: two runs with --threads 2 differ");
        let other = render_bytes(&dir, alg, "8", "2", "s8.pfm");
        assert!(
            one != other,
            "{alg}: --seed 7 and --seed 8 give the same image"
        );
        assert_eq!(
            dir.entries(),
            ["again.pfm", "s8.pfm", "t1.pfm", "t2.pfm", "t3.pfm"]
        );
    }
}

// ---------------------------------------------------------------------------------------
// 5. Every algorithm on every preset; orthographic camera
// ---------------------------------------------------------------------------------------

#[test]
fn every_algorithm_on_every_preset() {
    let scenes: Vec<&str> = PRESETS
        .iter()
        .copied()
        .chain(["cornell:light-point+large-glass+glossy-floor"])
        .collect();
    for scene in &scenes {
        let dir = TempDir::new("all");
        for alg in ALGORITHMS {
            let name = format!("{alg}.pfm");
            let args = [
                "render", scene, "-a", alg, "-r", "16x16", "-i", "1", "-o", &name,
            ];
            let err = ok(dir.path(), &args).stderr;
            let s = parse_summary(only_line(&err), alg, scene, "16x16");
            assert_eq!(s.iterations, 1);
            let img = read_image(&dir.join(&name)).unwrap();
            assert_eq!((img.width, img.height), (16, 16));
            assert!(
                img.data
                    .iter()
                    .all(|p| p.to_array().iter().all(|v| v.is_finite())),
                "{scene} {alg}: non-finite pixel"
            );
        }
        let mut expect: Vec<String> = ALGORITHMS.iter().map(|a| format!("{a}.pfm")).collect();
        expect.sort();
        assert_eq!(dir.entries(), expect, "{scene}");
    }
}

#[test]
fn orthographic_camera() {
    for alg in ["pt", "vcm"] {
        let dir = TempDir::new("ortho");
        let args = [
            "render",
            "cornell",
            "-a",
            alg,
            "-r",
            "16x16",
            "-i",
            "1",
            "--camera",
            "orthographic",
            "-o",
            "o.pfm",
        ];
        ok(dir.path(), &args);
        assert_eq!(dir.entries(), ["o.pfm"]);
        let floats = pfm_floats(&fs::read(dir.join("o.pfm")).unwrap());
        assert!(
            floats.iter().any(|&v| v > 0.0),
            "{alg}: black orthographic image"
        );
        // An explicit perspective camera is accepted too, and differs.
        let args = [
            "render",
            "cornell",
            "-a",
            alg,
            "-r",
            "16x16",
            "-i",
            "1",
            "--camera",
            "perspective",
            "-o",
            "p.pfm",
        ];
        ok(dir.path(), &args);
        assert!(fs::read(dir.join("o.pfm")).unwrap() != fs::read(dir.join("p.pfm")).unwrap());
    }
}

// ---------------------------------------------------------------------------------------
// 6. Defaults
// ---------------------------------------------------------------------------------------

/// The full-size first image (512 x 512, 40 iterations of VCM).
#[test]
#[ignore = "slow tier: the full-size first image"]
fn no_arguments_renders_the_default_scene() {
    let dir = TempDir::new("noargs");
    let err = ok(dir.path(), &[]).stderr;
    assert_eq!(dir.entries(), ["smallvcm-0_vcm.png"]);
    let s = parse_summary(only_line(&err), "vcm", "smallvcm-0", "512x512");
    // The first image's fixed count (README, "A first image").
    assert_eq!(s.iterations, 40);
    assert!(err.contains("mean relative standard error"), "{err}");
    let img = read_image(&dir.join("smallvcm-0_vcm.png")).unwrap();
    assert_eq!((img.width, img.height), (512, 512));
}

#[test]
fn default_output_name_follows_scene_and_algorithm() {
    let dir = TempDir::new("defname");
    ok(
        dir.path(),
        &["render", "furnace", "-a", "pt", "-r", "16x16"],
    );
    assert_eq!(dir.entries(), ["furnace_pt.png"]);
    let img = read_image(&dir.join("furnace_pt.png")).unwrap();
    assert_eq!((img.width, img.height), (16, 16));
}

#[test]
fn help_and_version_exit_zero() {
    let dir = TempDir::new("help");
    for args in [&["--help"][..], &["render", "--help"], &["--version"]] {
        let out = ok(dir.path(), args);
        assert!(!out.stdout.is_empty(), "{}", out.describe());
    }
    assert_eq!(dir.entries(), Vec::<String>::new());
}

/// `weld report` renders every preset with every algorithm into one page: 28 images.
#[test]
fn report_writes_a_page_with_all_28_images() {
    let tmp = TempDir::new("report");
    let dir = tmp.join("report");
    ok(&tmp, &["report", "-i", "1", "-r", "16x16", "-o", "report"]);
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    // 28 images and a relMSE plot per preset.
    assert_eq!(html.matches("<img ").count(), 32);
    for preset in 0..4 {
        let plot = format!("smallvcm-{preset}-relmse.svg");
        assert!(html.contains(&plot) && dir.join(&plot).is_file(), "{plot}");
        for algo in ["el", "pt", "lt", "ppm", "bpm", "bpt", "vcm"] {
            let f = format!("smallvcm-{preset}-{algo}.png");
            assert!(html.contains(&f) && dir.join(&f).is_file(), "{f}");
        }
    }
    // with references: relMSE appears for the presets that have one
    let refs = dir.join("refs");
    std::fs::create_dir_all(&refs).unwrap();
    let img = weld::image_io::Image::new(16, 16);
    weld::image_io::write_image(&refs.join("smallvcm-1-test.pfm"), &img).unwrap();
    ok(
        &tmp,
        &[
            "report",
            "-i",
            "1",
            "-r",
            "16x16",
            "-o",
            "report",
            "--reference-dir",
            "report/refs",
        ],
    );
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert_eq!(html.matches("<br>relMSE").count(), 7);
}

/// The per-pixel radius and memory-efficient options are validated.
#[test]
fn radius_mode_and_memory_efficient_options() {
    let dir = TempDir::new("modes");
    for bad in [
        &[
            "render",
            "-r",
            "8x8",
            "--radius-mode",
            "cone",
            "-o",
            "x.pfm",
        ][..],
        &["render", "-r", "8x8", "--radius-scale", "2", "-o", "x.pfm"][..],
        &[
            "render",
            "-r",
            "8x8",
            "--radius-mode",
            "pixel",
            "--radius-scale",
            "0",
            "-o",
            "x.pfm",
        ][..],
        &[
            "render",
            "-r",
            "8x8",
            "--memory-efficient",
            "--light-paths",
            "5",
            "-o",
            "x.pfm",
        ][..],
        &[
            "render",
            "-r",
            "8x8",
            "--memory-efficient",
            "--max-path-length",
            "100",
            "-o",
            "x.pfm",
        ][..],
    ] {
        refused(&dir, bad);
        assert!(!dir.join("x.pfm").exists());
    }
    ok(
        &dir,
        &[
            "render",
            "-r",
            "8x8",
            "-i",
            "2",
            "--radius-mode",
            "pixel",
            "--memory-efficient",
            "-o",
            "x.pfm",
        ],
    );
    assert!(dir.join("x.pfm").is_file());
}

#[test]
fn bench_prints_every_figure() {
    // `weld bench` prints one `name value unit` line per figure, with plausible values,
    // and writes no file.
    let dir = TempDir::new("bench");
    let args = [
        "bench",
        "smallvcm-1",
        "-a",
        "vcm",
        "-i",
        "1",
        "-r",
        "24x16",
        "--threads",
        "2",
    ];
    let stdout = ok(&dir, &args).stdout_text();
    let value = |name: &str| -> f64 {
        let line = stdout
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no {name} line in:\n{stdout}"));
        let fields: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(fields.len(), 3, "not `name value unit`: {line}");
        fields[1]
            .parse()
            .unwrap_or_else(|_| panic!("not a number: {line}"))
    };
    for name in [
        "iterations_per_second",
        "camera_paths_per_second",
        "light_paths_per_second",
        "closest_hit_rays_per_second",
        "shadow_rays_per_second",
        "light_vertices_stored_per_second",
        "merge_candidates_examined_per_second",
        "merge_candidates_accepted_per_second",
        "bytes_per_stored_light_vertex",
        "speedup_1_to_2",
        "peak_resident_memory",
    ] {
        let v = value(name);
        assert!(v.is_finite() && v > 0.0, "{name} = {v}");
    }
    // One camera and one light sub-path per pixel and iteration.
    let ratio = value("camera_paths_per_second") / value("iterations_per_second");
    assert!(
        (ratio - 24.0 * 16.0).abs() < 1.0,
        "camera paths per iteration {ratio}"
    );
    assert!(
        value("merge_candidates_accepted_per_second")
            <= value("merge_candidates_examined_per_second")
    );
    assert!(dir.entries().is_empty(), "bench wrote {:?}", dir.entries());
}

#[test]
fn bench_rays_times_the_same_rays_per_backend() {
    // `weld bench --rays` prints the ray set and Weld's rates as `name value unit` lines
    // (and Embree's when built with the feature), renders nothing and writes no file.
    let dir = TempDir::new("bench-rays");
    let args = [
        "bench",
        "smallvcm-1",
        "-r",
        "32x24",
        "--rays",
        "--threads",
        "2",
    ];
    let stdout = ok(&dir, &args).stdout_text();
    let mut figures = std::collections::HashMap::new();
    for line in stdout.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(fields.len(), 3, "not `name value unit`: {line}");
        figures.insert(fields[0].to_string(), fields[1].to_string());
    }
    let number = |name: &str| -> f64 {
        figures
            .get(name)
            .unwrap_or_else(|| panic!("no {name} in:\n{stdout}"))
            .parse()
            .unwrap_or_else(|_| panic!("{name} is not a number in:\n{stdout}"))
    };
    assert_eq!(number("triangles"), 20.0);
    // A camera ray per pixel and a bounce from each (the box fills the image).
    assert_eq!(number("closest_hit_rays"), 2.0 * 32.0 * 24.0);
    assert!(number("weld_closest_hit_rays_per_second") > 0.0);
    assert!(number("weld_shadow_rays_per_second") > 0.0);
    // Every camera ray hits a wall (the spheres are not triangles); some bounces leave
    // through the open front.
    let hits = number("weld_closest_hits");
    assert!(
        hits >= 32.0 * 24.0 && hits < number("closest_hit_rays"),
        "{hits}"
    );
    let embree = figures.get("embree_backend").map(String::as_str);
    if cfg!(feature = "embree") {
        assert_eq!(embree, Some("present"));
        assert_eq!(number("embree_closest_hits"), number("weld_closest_hits"));
    } else {
        assert_eq!(embree, Some("absent"));
    }
    assert!(dir.entries().is_empty(), "bench wrote {:?}", dir.entries());
}
