//! The default build on an older processor: Debian's `qemu-user` runs the `weld` binary as
//! a Nehalem (SSE4.2, no AVX), where the run-time detection must choose the portable code,
//! and the images must be the bytes the native run writes. Skips, saying so, where
//! `qemu-x86_64` is not installed (`apt-get install qemu-user`).

#![cfg(target_arch = "x86_64")]

use std::path::{Path, PathBuf};
use std::process::Command;

fn qemu() -> Option<PathBuf> {
    std::env::var_os("PATH")?
        .to_str()?
        .split(':')
        .map(|d| Path::new(d).join("qemu-x86_64"))
        .find(|p| p.is_file())
}

fn out_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("weld-older-processor-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().expect("cannot start the command");
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn nehalem_runs_the_default_build_and_renders_the_same_images() {
    let Some(qemu) = qemu() else {
        eprintln!("skipped: qemu-x86_64 not installed (apt-get install qemu-user)");
        return;
    };
    let weld = env!("CARGO_BIN_EXE_weld");
    let dir = out_dir();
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
    let _ = std::fs::remove_dir_all(&dir);
}
