//! Renders that survive interruption and are split across machines, through the command
//! line: signals sent to a child `weld render`, checkpoints resumed, parts merged, states
//! refused for another render or for being broken.

// Lists of iteration ranges with one range are what these tests mean (clippy takes
// `[0..2]` for a mistaken array of the range's values).
#![allow(clippy::single_range_in_vec_init)]

mod support;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use support::{ok, refused, run_command, weld_command, Run, TempDir};
use weld::image_io::read_image;
use weld::state::State;

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap()
}

/// No temporary file of an atomic write left in `dir`.
fn no_temporaries(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!name.contains(".tmp-"), "left behind: {name}");
    }
}

/// A signal sent to a child render by its id: it writes the finished iterations (a valid
/// image equal to a render of that many iterations, and its state), leaves no temporary
/// file and exits 130 (SIGINT) or 143 (SIGTERM); the state then resumes to the image of
/// the uninterrupted render. Interrupted and resumed again, for every algorithm.
#[test]
fn signals_write_the_finished_iterations_and_resume_bit_identically() {
    let d = TempDir::new("signals");
    let cases: [(&str, &[&str], &str, i32); 4] = [
        ("pt", &[], "INT", 130),
        ("bpt", &[], "TERM", 143),
        ("vcm", &[], "INT", 130),
        ("vcm", &["--memory-efficient"], "TERM", 143),
    ];
    for (algo, extra, signal, code) in cases {
        let state = d.join(format!("{algo}{}.state", extra.len()));
        let out = d.join(format!("{algo}{}.exr", extra.len()));
        let _ = std::fs::remove_file(&state);
        let mut args: Vec<&str> = vec!["render", "-r", "32x24", "-a", algo, "-i", "100000000"];
        args.extend(extra);
        let (s, o) = (state.to_str().unwrap(), out.to_str().unwrap());
        args.extend(["--checkpoint", s, "--checkpoint-every", "0.05", "-o", o]);
        let child = weld_command(&d)
            .args(&args)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Mid-render: once a checkpoint is written.
        let t = Instant::now();
        while !state.exists() {
            assert!(t.elapsed() < Duration::from_secs(60), "no checkpoint");
            std::thread::sleep(Duration::from_millis(20));
        }
        let pid = child.id().to_string();
        let killed = Command::new("kill")
            .args([&format!("-{signal}"), &pid])
            .status();
        assert!(killed.unwrap().success());
        let result = Run::from_output(args.join(" "), child.wait_with_output().unwrap());
        let err = &result.stderr;
        assert_eq!(result.code, Some(code), "{algo}: {err}");
        assert!(err.contains("interrupted by SIG"), "{err}");
        no_temporaries(&d);
        let st = State::read(&state).unwrap();
        let n = st.accumulator().iterations();
        assert!(n > 0 && st.ranges() == [0..n], "{:?}", st.ranges());
        let image = read_image(&out).unwrap();
        assert_eq!(image, st.accumulator().image());
        // The same as a render of the finished iterations, bit for bit.
        let count = n.to_string();
        let fresh = d.join("fresh.exr");
        let mut same: Vec<&str> = vec!["render", "-r", "32x24", "-a", algo, "-i", &count];
        same.extend(extra);
        same.extend(["-o", fresh.to_str().unwrap()]);
        ok(&d, &same);
        assert_eq!(bytes(&fresh), bytes(&out), "{algo} {extra:?}: interrupted");
        // Resumed to n + 3 iterations, by way of an interruption at n + 1 (a range).
        let (n1, n3) = ((n + 1).to_string(), (n + 3).to_string());
        let range = format!("0..{n1}");
        for budget in [&range, &n3] {
            let mut resume: Vec<&str> = vec!["render", "-r", "32x24", "-a", algo, "-i", budget];
            resume.extend(extra);
            resume.extend(["--resume", s, "-o", o]);
            ok(&d, &resume);
        }
        same[6] = &n3;
        ok(&d, &same);
        assert_eq!(bytes(&fresh), bytes(&out), "{algo} {extra:?}: resumed");
        assert_eq!(State::read(&state).unwrap().ranges(), [0..n + 3]);
    }
}

/// A second signal exits at once (with the signal's status) and leaves no temporary
/// file; whatever image and state exist are whole files.
#[test]
fn a_second_signal_exits_at_once_leaving_no_partial_file() {
    let d = TempDir::new("second");
    for delay in [0, 5, 30] {
        let _ = std::fs::remove_file(d.join("s.state"));
        let child = weld_command(&d)
            .args(["render", "-r", "256x192", "-a", "vcm", "-i", "100000000"])
            .args([
                "--checkpoint",
                "s.state",
                "--checkpoint-every",
                "0.01",
                "-o",
                "s.exr",
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let t = Instant::now();
        while !d.join("s.state").exists() {
            assert!(t.elapsed() < Duration::from_secs(60), "no checkpoint");
            std::thread::sleep(Duration::from_millis(10));
        }
        let pid = child.id().to_string();
        let kill = || Command::new("kill").args(["-INT", &pid]).status().unwrap();
        assert!(kill().success());
        std::thread::sleep(Duration::from_millis(delay));
        // The process may have finished writing and exited already.
        let _ = kill();
        let result = Run::from_output("weld render".into(), child.wait_with_output().unwrap());
        assert_eq!(result.code, Some(130), "{}", result.describe());
        no_temporaries(&d);
        let st = State::read(&d.join("s.state")).unwrap();
        assert!(st.accumulator().iterations() > 0);
        if d.join("s.exr").exists() {
            read_image(&d.join("s.exr")).unwrap();
        }
    }
}

/// Two, three and seven parts merged, in order and not, equal the whole render bit for
/// bit, with 1 and 2 threads; merged states merge again; overlaps are refused and gaps
/// reported.
#[test]
fn parts_merged_equal_the_whole_render() {
    let d = TempDir::new("parts");
    let total = "14";
    for threads in ["1", "2"] {
        for algo in ["vcm", "bpt"] {
            let base = [
                "render",
                "-r",
                "32x24",
                "-a",
                algo,
                "-i",
                total,
                "--threads",
                threads,
            ];
            let mut whole = base.to_vec();
            whole.extend(["-o", "whole.exr"]);
            ok(&d, &whole);
            for n in [2, 3, 7] {
                let mut states = Vec::new();
                for k in 0..n {
                    let part = format!("{k}/{n}");
                    let out = format!("part{k}.exr");
                    let mut args = base.to_vec();
                    // Each round renders the parts again into the same files.
                    args.extend(["--part", &part, "--overwrite", "-o", &out]);
                    ok(&d, &args);
                    states.push(format!("{out}.state"));
                }
                let mut merge: Vec<&str> = vec!["merge"];
                merge.extend(states.iter().map(String::as_str));
                merge.extend(["-o", "merged.exr", "--state", "merged.state"]);
                ok(&d, &merge);
                assert_eq!(
                    bytes(&d.join("merged.exr")),
                    bytes(&d.join("whole.exr")),
                    "{algo} {n} parts, {threads} threads"
                );
                // Reversed, and in two rounds (the first and last, then the rest).
                let mut rev: Vec<&str> = vec!["merge"];
                rev.extend(states.iter().rev().map(String::as_str));
                rev.extend(["-o", "rev.exr"]);
                ok(&d, &rev);
                assert_eq!(bytes(&d.join("rev.exr")), bytes(&d.join("whole.exr")));
                let ends = [states[0].as_str(), states[n - 1].as_str()];
                let out = ok(
                    &d,
                    &[
                        "merge",
                        ends[0],
                        ends[1],
                        "-o",
                        "ends.exr",
                        "--state",
                        "ends.state",
                    ],
                );
                let warned = out.stderr.contains("warning: no state holds iterations");
                assert_eq!(warned, n > 2);
                let mut rest: Vec<&str> = vec!["merge", "ends.state"];
                rest.extend(states[1..n - 1].iter().map(String::as_str));
                rest.extend(["-o", "again.exr"]);
                ok(&d, &rest);
                assert_eq!(bytes(&d.join("again.exr")), bytes(&d.join("whole.exr")));
                let e = refused(&d, &["merge", "merged.state", &states[0], "-o", "x.exr"]);
                assert!(e.contains("overlap"), "{e}");
            }
        }
    }
    no_temporaries(&d);
}

/// A state resumed or merged with any setting changed is refused, naming what differs.
#[test]
fn states_of_another_render_are_refused() {
    let d = TempDir::new("fingerprint");
    let base = [
        "render", "-r", "32x24", "-a", "vcm", "-i", "0..2", "-o", "a.exr",
    ];
    ok(&d, &base);
    let changes: [(&[&str], &str); 13] = [
        (&["-a", "bpt"], "algorithm"),
        (&["-r", "32x25"], "resolution"),
        (&["--seed", "7"], "seed"),
        (&["--max-path-length", "4"], "max_path_length"),
        (&["--min-path-length", "1"], "min_path_length"),
        (&["--radius-factor", "0.01"], "radius_factor"),
        (&["--radius-alpha", "0.5"], "radius_alpha"),
        (&["--light-paths", "100"], "light_paths"),
        (&["--mis-power", "2"], "mis_power"),
        (&["--radius-mode", "pixel"], "radius_mode"),
        (&["--memory-efficient"], "memory_efficient"),
        (&["--camera", "orthographic"], "projection"),
        (&["--rfilter", "gaussian"], "camera"),
    ];
    // The base options, less those `change` gives.
    let with = |change: &[&'static str], i: &'static str| {
        let mut args: Vec<&str> = vec!["render", "-i", i];
        if !change.contains(&"-r") {
            args.extend(["-r", "32x24"]);
        }
        if !change.contains(&"-a") {
            args.extend(["-a", "vcm"]);
        }
        args.extend(change);
        args
    };
    for (change, what) in changes {
        // Resumed.
        let mut args = with(change, "4");
        args.extend(["--resume", "a.exr.state", "-o", "b.exr"]);
        let e = refused(&d, &args);
        assert!(
            e.contains("fingerprints") && e.contains(what),
            "{change:?}: {e}"
        );
        // Merged with a part of the changed render.
        let mut part = with(change, "2..4");
        // Every change renders its part into the same files.
        part.extend(["--overwrite", "-o", "c.exr"]);
        ok(&d, &part);
        let e = refused(&d, &["merge", "a.exr.state", "c.exr.state", "-o", "m.exr"]);
        assert!(
            e.contains("fingerprints") && e.contains(what),
            "{change:?}: {e}"
        );
    }
    // Another scene, a budget below the state's iterations, a range that does not
    // continue the state's.
    for (args, what) in [
        (&["smallvcm-1", "-i", "4"][..], "scene"),
        (&["-i", "1"], "beyond"),
        (&["-i", "1..4"], "not a range starting at 1"),
    ] {
        let mut all = vec!["render", "-r", "32x24"];
        all.extend(args);
        all.extend(["--resume", "a.exr.state", "-o", "b.exr"]);
        let e = refused(&d, &all);
        assert!(e.contains(what), "{args:?}: {e}");
    }
    assert!(!d.join("b.exr").exists() && !d.join("m.exr").exists());
}

/// Truncated, corrupted, oversized and foreign state files: one-line errors naming the
/// file, for --resume and for merge.
#[test]
fn broken_state_files_give_clean_errors() {
    let d = TempDir::new("broken");
    ok(&d, &["render", "-r", "32x24", "-i", "0..2", "-o", "a.exr"]);
    let good = bytes(&d.join("a.exr.state"));
    let mut corrupt = good.clone();
    let mid = corrupt.len() / 2;
    corrupt[mid] ^= 1;
    let mut long = good.clone();
    long.extend_from_slice(b"trailing");
    let cases: [(&str, Vec<u8>, &str); 5] = [
        (
            "truncated.state",
            good[..good.len() - 100].to_vec(),
            "truncated",
        ),
        ("corrupt.state", corrupt, "checksum"),
        ("long.state", long, "bytes after the end"),
        (
            "foreign.state",
            b"P6\n1 1\n255\n...".to_vec(),
            "not a Weld state file",
        ),
        ("empty.state", Vec::new(), "not a Weld state file"),
    ];
    for (name, content, what) in cases {
        std::fs::write(d.join(name), content).unwrap();
        let e = refused(
            &d,
            &[
                "render", "-r", "32x24", "-i", "4", "--resume", name, "-o", "b.exr",
            ],
        );
        assert!(e.contains(name) && e.contains(what), "{e}");
        let e = refused(&d, &["merge", "a.exr.state", name, "-o", "m.exr"]);
        assert!(e.contains(name) && e.contains(what), "{e}");
    }
    let e = refused(&d, &["merge", "/dev/zero", "-o", "m.exr"]);
    assert!(e.contains("not a regular file"), "{e}");
    let e = refused(&d, &["merge", "missing.state", "-o", "m.exr"]);
    assert!(e.contains("missing.state"), "{e}");
    assert!(!d.join("b.exr").exists() && !d.join("m.exr").exists());
}

/// The options' own errors.
#[test]
fn range_and_part_options_are_checked() {
    let d = TempDir::new("options");
    for (args, what) in [
        (&["-i", "5..3"][..], "empty"),
        (&["-i", "a..3"], "-i FIRST..END"),
        (&["--part", "3/3", "-i", "6"], "does not exist"),
        (&["--part", "x"], "K/N"),
        (&["--part", "0/2", "-t", "1"], "time budget"),
        (&["--part", "0/2", "-i", "0..4"], "give one"),
        (&["--parts", "4"], "--part auto"),
        (&["--checkpoint-every", "5"], "--checkpoint"),
        (
            &["--checkpoint", "s.state", "--checkpoint-every", "0"],
            "--checkpoint-every",
        ),
    ] {
        let mut all = vec!["render", "-r", "8x8", "-o", "x.exr"];
        all.extend(args);
        let e = refused(&d, &all);
        assert!(e.contains(what), "{args:?}: {e}");
    }
    // --part auto outside a scheduler, and with a Kubernetes index.
    let out = run_command(
        weld_command(&d)
            .args([
                "render", "-r", "8x8", "-i", "4", "--part", "auto", "-o", "x.exr",
            ])
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env_remove("JOB_COMPLETION_INDEX"),
    );
    assert_eq!(out.code, Some(2), "{}", out.describe());
    let out = run_command(
        weld_command(&d)
            .args([
                "render", "-r", "8x8", "-i", "4", "--part", "auto", "--parts", "2", "-o", "k.exr",
            ])
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env("JOB_COMPLETION_INDEX", "1"),
    );
    assert!(out.success(), "{}", out.describe());
    assert_eq!(
        State::read(&d.join("k.exr.state")).unwrap().ranges(),
        [2..4]
    );
}

/// Output variables travel with the sums: parts rendered with `--aov` and merged give the
/// whole render's EXR channels, bit for bit (albedo, normal, variance, ...), a resumed render
/// continues them, and a state is not resumed with other output variables.
#[test]
fn output_variables_merge_and_resume_with_the_image() {
    use weld::image_io::read_exr_channels;
    let d = TempDir::new("aov");
    let base = [
        "render",
        "-r",
        "24x16",
        "-a",
        "bpt",
        "--aov",
        "albedo,normal,variance,samples",
    ];
    let run = |extra: &[&str]| {
        let mut args = base.to_vec();
        args.extend(extra);
        ok(&d, &args);
    };
    run(&["-i", "6", "-o", "whole.exr"]);
    run(&["-i", "0..2", "-o", "a.exr"]);
    run(&["-i", "2..6", "-o", "b.exr"]);
    ok(
        &d,
        &["merge", "b.exr.state", "a.exr.state", "-o", "merged.exr"],
    );
    let whole = read_exr_channels(&d.join("whole.exr")).unwrap();
    let merged = read_exr_channels(&d.join("merged.exr")).unwrap();
    let names: Vec<&str> = whole.2.iter().map(|(n, _)| n.as_str()).collect();
    for want in ["R", "albedo.R", "normal.X", "variance.R", "samples.Y"] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    assert_same_channels(&whole, &merged, "merged");
    // Resumed: 0..2 continued to 6.
    run(&[
        "-i",
        "6",
        "--resume",
        "a.exr.state",
        "--checkpoint",
        "c.state",
        "-o",
        "resumed.exr",
    ]);
    let resumed = read_exr_channels(&d.join("resumed.exr")).unwrap();
    assert_same_channels(&whole, &resumed, "resumed");
    // Without the output variables the state's channels do not fit.
    let err = refused(
        &d,
        &[
            "render",
            "-r",
            "24x16",
            "-a",
            "bpt",
            "-i",
            "6",
            "--resume",
            "a.exr.state",
            "-o",
            "x.exr",
        ],
    );
    assert!(err.contains("channels"), "{err}");
    no_temporaries(&d);
}

/// The same EXR channels with the same values, bit for bit (naming the first that differs).
fn assert_same_channels(
    a: &weld::image_io::ExrChannels,
    b: &weld::image_io::ExrChannels,
    what: &str,
) {
    assert_eq!((a.0, a.1), (b.0, b.1), "{what}: size");
    let names =
        |c: &weld::image_io::ExrChannels| c.2.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(a), names(b), "{what}: channels");
    for ((name, x), (_, y)) in a.2.iter().zip(&b.2) {
        if let Some(i) = (0..x.len()).find(|&i| x[i].to_bits() != y[i].to_bits()) {
            panic!(
                "{what}: channel {name} differs at {i}: {} against {}",
                x[i], y[i]
            );
        }
    }
}
