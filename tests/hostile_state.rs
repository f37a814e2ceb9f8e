//! Hostile state files, thread counts, dropped estimates and messages, through the real
//! binary: crafted states (with their checksums recomputed, so that only their meaning is
//! wrong) are refused by `weld merge` and `--resume`, leaving every file as it was and
//! writing no image; `--threads` beyond what the machine can use is refused at once; a
//! render whose estimates are all dropped is an error, a partial drop is counted in the
//! summary; AOVs and the summary never print `inf`; clap's errors name the missing
//! arguments; values echoed in errors are cut short.

mod support;

use std::fs;
use std::path::Path;
use std::time::{Duration, Instant};

use support::{ok, refused, run, TempDir};
use weld::film::{Accumulator, Channel, Sum, RADIANCE, RADIANCE_SQUARED};
use weld::state::{Fingerprint, State};

/// Longest error line accepted (values are quoted to 40 characters).
const SHORT: usize = 300;

/// A real state: `weld render -r 8x6 -i 0..2 -o a.pfm` in `d`, its file `a.pfm.state`.
fn real_state(d: &Path) -> State {
    ok(d, &["-r", "8x6", "-a", "pt", "-i", "0..2", "-o", "a.pfm"]);
    State::read(&d.join("a.pfm.state")).unwrap()
}

/// `state` with `edit` applied to its channels (checksum recomputed by `to_bytes`), of
/// `width` x `height` pixels and the fingerprint `fp`.
fn crafted(
    state: &State,
    fp: Fingerprint,
    (width, height): (usize, usize),
    edit: impl FnOnce(&mut Vec<Channel>),
) -> Vec<u8> {
    let acc = state.accumulator();
    let mut channels = acc.channels().to_vec();
    edit(&mut channels);
    let acc = Accumulator::from_parts(width, height, acc.iterations(), channels).unwrap();
    State::new(fp, state.ranges().to_vec(), acc)
        .unwrap()
        .to_bytes()
}

/// Sets the sum of `channel`'s first value to `v`.
fn set(channels: &mut [Channel], channel: &str, v: f64) {
    let c = channels.iter_mut().find(|c| c.name == channel).unwrap();
    c.data[0] = Sum { hi: v, lo: 0.0 };
}

/// The crafted states a render cannot make, with what their refusal names.
fn hostile(s: &State) -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let size = (s.accumulator().width, s.accumulator().height);
    let fp = || s.fingerprint.clone();
    vec![
        (
            "negative.state",
            crafted(s, fp(), size, |c| set(c, RADIANCE, -13.2)),
            "negative",
        ),
        (
            "overflowing.state",
            crafted(s, fp(), size, |c| set(c, RADIANCE, 1e39)),
            "f32",
        ),
        (
            "squares.state",
            crafted(s, fp(), size, |c| set(c, RADIANCE_SQUARED, -1.0)),
            "negative",
        ),
        (
            // Far more radiance than the sums of squares allow.
            "inconsistent.state",
            crafted(s, fp(), size, |c| set(c, RADIANCE, 1e30)),
            "squares",
        ),
        (
            // The same number of pixels, the other way round.
            "transposed.state",
            crafted(s, fp(), (size.1, size.0), |_| {}),
            "resolution",
        ),
    ]
}

/// Refused with exit 2 and one short line containing `needle`, every file of `d` left as
/// it was, and neither `m.exr` nor `m.state` written.
fn refused_untouched(d: &Path, args: &[&str], needle: &str) {
    let before = snapshot(d);
    let t = Instant::now();
    let e = refused(d, args);
    assert!(t.elapsed() < Duration::from_secs(20), "{args:?}: slow");
    assert!(e.len() < SHORT, "{args:?}: long message {e}");
    assert!(e.contains(needle), "{args:?}: {e} should name {needle:?}");
    assert!(!e.contains("inf"), "{args:?}: {e}");
    assert_eq!(snapshot(d), before, "{args:?}: a file was changed");
    for out in ["m.exr", "m.state", "b.pfm"] {
        assert!(!d.join(out).exists(), "{args:?}: wrote {out}");
    }
}

/// Every file of `d` with its bytes.
fn snapshot(d: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = fs::read_dir(d)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                fs::read(e.path()).unwrap_or_default(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Negative sums, sums beyond f32, negative squares, sums that their squares contradict
/// and a header whose resolution disagrees with the fingerprint: `weld merge` (alone, or
/// with a good part) and `--resume` refuse each, and nothing is written or changed.
#[test]
fn crafted_states_are_refused_by_merge_and_resume() {
    let d = TempDir::new("crafted");
    let s = real_state(&d);
    // The real state merges (the check refuses the crafted ones only).
    ok(&d, &["merge", "a.pfm.state", "-o", "good.exr"]);
    fs::remove_file(d.join("good.exr")).unwrap();
    let later = {
        ok(
            &d,
            &["-r", "8x6", "-a", "pt", "-i", "2..4", "-o", "later.pfm"],
        );
        "later.pfm.state"
    };
    // A filter with negative lobes makes negative sums valid: its parts merge.
    let lanczos = ["-r", "8x6", "-a", "pt", "--rfilter", "lanczos"];
    ok(&d, &[&lanczos[..], &["-i", "0..2", "-o", "l.pfm"]].concat());
    ok(&d, &[&lanczos[..], &["-i", "2..4", "-o", "k.pfm"]].concat());
    ok(
        &d,
        &["merge", "l.pfm.state", "k.pfm.state", "-o", "good.exr"],
    );
    fs::remove_file(d.join("good.exr")).unwrap();
    for (name, bytes, needle) in hostile(&s) {
        fs::write(d.join(name), &bytes).unwrap();
        refused_untouched(&d, &["merge", name, "-o", "m.exr"], needle);
        refused_untouched(
            &d,
            &["merge", later, name, "-o", "m.exr", "--state", "m.state"],
            needle,
        );
        // A resume of the file refuses before anything, and its file (the default
        // checkpoint) is kept.
        let args = [
            "-r", "8x6", "-a", "pt", "-i", "4", "--resume", name, "-o", "b.pfm",
        ];
        refused_untouched(&d, &args, needle);
        fs::remove_file(d.join(name)).unwrap();
    }
}

/// More threads than the machine can use are refused at once, naming the limit; the
/// limit itself renders.
#[test]
fn thread_counts_beyond_the_machine_are_refused_quickly() {
    let d = TempDir::new("threads");
    for n in ["100000", "4097", "18446744073709551615"] {
        let t = Instant::now();
        let e = refused(&d, &["-r", "8x8", "-i", "1", "--threads", n, "-o", "t.pfm"]);
        assert!(t.elapsed() < Duration::from_secs(5), "--threads {n}: slow");
        assert!(e.contains("--threads") && e.contains("at most"), "{e}");
        assert!(!d.join("t.pfm").exists());
        let others: [&[&str]; 3] = [
            &["bench", "-r", "8x8", "-i", "1", "--threads", n],
            &[
                "compare",
                "-r",
                "8x8",
                "-t",
                "0.1",
                "--threads",
                n,
                "-o",
                "c",
            ],
            &["report", "-r", "8x8", "-i", "1", "--threads", n, "-o", "r"],
        ];
        for args in others {
            let e = refused(&d, args);
            assert!(e.contains("--threads"), "{args:?}: {e}");
        }
        assert!(
            support::entries(&d).is_empty(),
            "wrote {:?}",
            support::entries(&d)
        );
    }
    ok(
        &d,
        &["-r", "8x8", "-i", "1", "--threads", "64", "-o", "t.pfm"],
    );
}

/// A scene file: an 8 x 8 camera `distance` from a large diffuse rectangle, with a point
/// light of `intensity` a thousandth above it.
fn point_lit(intensity: &str, distance: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
<sensor type="perspective">
  <transform name="to_world"><lookat origin="0,0,{distance}" target="0,0,0" up="0,1,0"/></transform>
  <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
</sensor>
<emitter type="point"><point name="position" x="0" y="0" z="0.001"/><rgb name="intensity" value="{intensity}"/></emitter>
<shape type="rectangle"><transform name="to_world"><scale value="10"/></transform></shape>
</scene>
"#
    )
}

/// Every estimate non-finite (the camera sees only points a hundredth from a light whose
/// power still fits f32, so that every estimate of its irradiance overflows): an error
/// (exit 2, one line, no image, no temporary); a partial drop renders and is counted.
#[test]
fn renders_of_dropped_estimates_are_errors() {
    let d = TempDir::new("dropped");
    d.write("all.xml", point_lit("2e37", "0.02"));
    for a in ["pt", "lt", "bpt", "vcm", "bpm"] {
        let e = refused(&d, &["all.xml", "-a", a, "-i", "2", "-o", "out.pfm"]);
        assert!(e.contains("dropped") && e.len() < SHORT, "{a}: {e}");
        assert_eq!(support::entries(&d), ["all.xml"], "{a}: wrote something");
    }
    d.write("some.xml", point_lit("1e37", "5"));
    // Full VCM: the adaptive mix path-traces this scene, whose few overflowing
    // estimates come from the light sub-paths.
    let args = [
        "some.xml",
        "-a",
        "vcm",
        "--vcm-mix",
        "full",
        "-r",
        "16x16",
        "-i",
        "4",
        "-o",
        "out.pfm",
    ];
    let r = ok(&d, &args);
    assert!(r.stderr.contains("dropped"), "{}", r.stderr);
    assert!(d.join("out.pfm").exists());
}

/// Estimates near f32's largest value: the variance layer is clamped (with a warning),
/// never infinite, and the summary line prints no `inf`.
#[test]
fn variances_and_the_summary_never_print_inf() {
    let d = TempDir::new("inf");
    d.write("bright.xml", point_lit("1e35", "5"));
    let args = [
        "bright.xml",
        "-a",
        "pt",
        "-r",
        "16x16",
        "-i",
        "4",
        "--aov",
        "variance",
        "-o",
        "out.pfm",
    ];
    let r = ok(&d, &args);
    assert!(!r.stderr.contains("inf"), "{}", r.stderr);
    assert!(r.stderr.contains("clamped"), "{}", r.stderr);
    let var = weld::image_io::read_image(&d.join("out.variance.pfm")).unwrap();
    assert!(
        var.data.iter().all(|p| p.is_finite()),
        "an infinite variance"
    );
    assert!(var.data.iter().any(|p| p.x == f32::MAX), "nothing clamped");
    // The merged state's variance too.
    ok(
        &d,
        &[
            "bright.xml",
            "-a",
            "pt",
            "-r",
            "16x16",
            "-i",
            "0..3",
            "--aov",
            "variance",
            "-o",
            "p.exr",
        ],
    );
    let m = ok(&d, &["merge", "p.exr.state", "-o", "m.exr"]);
    assert!(!m.stderr.contains("inf"), "{}", m.stderr);
}

/// Missing required arguments are named; clap's errors are one line.
#[test]
fn missing_arguments_are_named() {
    let d = TempDir::new("clap");
    let cases: [(&[&str], &str); 4] = [
        (&["merge", "-o", "m.exr"], "<STATE>"),
        (&["merge", "a.state"], "--output"),
        (&["bench", "-i", "1", "--efficiency"], "--reference"),
        (&["-i"], "-i"),
    ];
    for (args, needle) in cases {
        let e = refused(&d, args);
        assert!(e.contains(needle), "{args:?}: {e}");
        assert!(!e.trim_end().ends_with(':'), "{args:?}: {e}");
    }
}

/// Values echoed in errors are cut short: floats as given, not their 301 digits, and
/// clap's echoes of long arguments.
#[test]
fn echoed_values_are_cut_short() {
    let d = TempDir::new("echo");
    let long = format!("--{}", "x".repeat(500));
    let cases: Vec<Vec<&str>> = vec![
        vec!["-t", "1e300"],
        vec!["-i", "2", "--radius-factor", "1e300"],
        vec!["-i", "2", "--radius-scale", "-1e300"],
        vec!["-i", "2", "--radius-alpha", "1e300"],
        vec!["-i", "2", "--mis-power", "1e300"],
        vec!["-i", "0..2", "--checkpoint-every", "1e300"],
        vec![long.as_str()],
        vec!["merge", long.as_str()],
    ];
    for mut args in cases {
        args.extend(["-o", "out.pfm"]);
        let e = run(&d, &args);
        assert_eq!(e.code, Some(2), "{args:?}: {}", e.stderr);
        assert_eq!(e.stderr.lines().count(), 1, "{args:?}: {}", e.stderr);
        assert!(e.stderr.len() < SHORT, "{args:?}: {}", e.stderr);
        assert!(!e.stderr.contains("00000000000"), "{args:?}: {}", e.stderr);
        assert!(!d.join("out.pfm").exists());
    }
}
