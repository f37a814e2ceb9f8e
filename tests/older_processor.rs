//! The default build on an older processor: Debian's `qemu-user` runs the `weld` binary as
//! a Nehalem (SSE4.2, no AVX), where the run-time detection must choose the portable code,
//! and the images must be the bytes the native run writes. Skips, saying so, where
//! `qemu-x86_64` is not installed (`apt-get install qemu-user`).

#![cfg(target_arch = "x86_64")]

mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use support::{run_command, TempDir, WELD};

fn qemu() -> Option<PathBuf> {
    std::env::var_os("PATH")?
        .to_str()?
        .split(':')
        .map(|d| Path::new(d).join("qemu-x86_64"))
        .find(|p| p.is_file())
}

/// Runs `cmd`, which must succeed; returns its stdout.
fn run(cmd: &mut Command) -> String {
    let out = run_command(cmd);
    assert!(out.success(), "{}", out.describe());
    out.stdout_text()
}

#[test]
fn weld_isa_baseline_holds_the_portable_code_and_renders_the_same_image() {
    let weld = WELD;
    let bench = |isa: Option<&str>| {
        let mut cmd = Command::new(weld);
        cmd.args(["bench", "smallvcm-0", "-a", "pt", "-i", "1", "-r", "8x8"]);
        match isa {
            Some(v) => cmd.env("WELD_ISA", v),
            None => cmd.env_remove("WELD_ISA"),
        };
        run(&mut cmd)
    };
    assert!(bench(Some("baseline")).contains("isa baseline -"));
    let detected = bench(None);
    assert!(
        detected.contains("isa baseline -") || detected.contains("isa x86-64-v3 -"),
        "bench said:\n{detected}"
    );
    let dir = TempDir::new("isa");
    let args = [
        "render",
        "smallvcm-1",
        "-a",
        "vcm",
        "-i",
        "2",
        "-r",
        "24x16",
    ];
    let (a, b) = (dir.join("portable.pfm"), dir.join("detected.pfm"));
    run(Command::new(weld)
        .env("WELD_ISA", "baseline")
        .args(args)
        .arg("-o")
        .arg(&a));
    run(Command::new(weld)
        .env_remove("WELD_ISA")
        .args(args)
        .arg("-o")
        .arg(&b));
    assert!(
        std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
        "WELD_ISA=baseline changed the image"
    );
}

#[test]
fn nehalem_runs_the_default_build_and_renders_the_same_images() {
    let Some(qemu) = qemu() else {
        eprintln!("skipped: qemu-x86_64 not installed (apt-get install qemu-user)");
        return;
    };
    let weld = WELD;
    let dir = TempDir::new("nehalem");
    // The detection under emulation: the portable copy.
    let bench = run(Command::new(&qemu).args(["-cpu", "Nehalem", weld]).args([
        "bench",
        "smallvcm-0",
        "-a",
        "pt",
        "-i",
        "1",
        "-r",
        "8x8",
    ]));
    assert!(bench.contains("isa baseline -"), "bench said:\n{bench}");
    for (scene, algorithm) in [
        ("smallvcm-0", "vcm"),
        ("smallvcm-1", "bpt"),
        ("smallvcm-2", "pt"),
        ("smallvcm-3", "ppm"),
        ("cornell:light-sun+small-glass", "vcm"),
    ] {
        let args = ["render", scene, "-a", algorithm, "-i", "2", "-r", "32x24"];
        let native = dir.join(format!("{algorithm}-native.pfm"));
        let older = dir.join(format!("{algorithm}-nehalem.pfm"));
        run(Command::new(weld).args(args).arg("-o").arg(&native));
        run(Command::new(&qemu)
            .args(["-cpu", "Nehalem", weld])
            .args(args)
            .arg("-o")
            .arg(&older));
        let (a, b) = (
            std::fs::read(&native).unwrap(),
            std::fs::read(&older).unwrap(),
        );
        assert!(
            a == b,
            "{scene} {algorithm}: the Nehalem image differs from the native one"
        );
    }
}
