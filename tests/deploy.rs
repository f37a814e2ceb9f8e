//! The job scripts of `deploy/`: the Slurm array and merge scripts run as Slurm would run
//! them (task variables set, here without Slurm), the Kubernetes manifests' commands run
//! as the Indexed Job's pods would (without a cluster), `kubectl apply --dry-run=client`
//! where kubectl reaches a cluster, and an end-to-end render on a real Slurm where
//! `sbatch` is installed (`deploy/slurm/local-cluster` starts a single-node one). Each
//! optional part says when it skips.

// Lists of iteration ranges with one range are what these tests mean (clippy takes
// `[0..2]` for a mistaken array of the range's values).
#![allow(clippy::single_range_in_vec_init)]

mod support;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use support::{ok, run_command, TempDir, WELD};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

const WELD_ARGS: &str = "smallvcm-1 -a vcm -r 32x24 -i 10";

/// The whole render the parts must add up to, bit for bit.
fn whole(d: &Path) -> Vec<u8> {
    let out = d.join("whole.exr");
    let mut args = vec!["render"];
    args.extend(WELD_ARGS.split(' '));
    args.extend(["-o", out.to_str().unwrap()]);
    ok(d, &args);
    std::fs::read(out).unwrap()
}

fn run_ok(cmd: &mut Command) {
    let out = run_command(cmd);
    assert!(out.success(), "{}", out.describe());
}

/// The array script's tasks 1 to 4 (`--array=1-4`) and the merge script, as Slurm runs
/// them: the merged image equals the whole render.
#[test]
fn slurm_scripts_render_parts_and_merge_them() {
    let d = TempDir::new("slurm-scripts");
    let parts = d.join("parts");
    for id in 1..=4 {
        run_ok(
            Command::new("bash")
                .arg(repo("deploy/slurm/render-array.sbatch"))
                .current_dir(&d)
                .env("WELD", WELD)
                .env("OUT_DIR", &parts)
                .env("WELD_ARGS", WELD_ARGS)
                .env("SLURM_ARRAY_TASK_ID", id.to_string())
                .env("SLURM_ARRAY_TASK_MIN", "1")
                .env("SLURM_ARRAY_TASK_COUNT", "4")
                .env("SLURM_CPUS_PER_TASK", "1"),
        );
    }
    run_ok(
        Command::new("bash")
            .arg(repo("deploy/slurm/merge.sbatch"))
            .current_dir(&d)
            .env("WELD", WELD)
            .env("OUT_DIR", &parts),
    );
    assert_eq!(std::fs::read(parts.join("merged.exr")).unwrap(), whole(&d));
    // A task run again (requeued) resumes its finished state: nothing changes.
    let before = std::fs::read(parts.join("part-2.exr.state")).unwrap();
    run_ok(
        Command::new("bash")
            .arg(repo("deploy/slurm/render-array.sbatch"))
            .current_dir(&d)
            .env("WELD", WELD)
            .env("OUT_DIR", &parts)
            .env("WELD_ARGS", WELD_ARGS)
            .env("SLURM_ARRAY_TASK_ID", "3")
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_COUNT", "4"),
    );
    assert_eq!(
        std::fs::read(parts.join("part-2.exr.state")).unwrap(),
        before
    );
}

/// The shell script of a manifest's container (`args: - |` block, or a one-line `- exec`).
fn container_script(manifest: &str) -> String {
    let lines: Vec<&str> = manifest.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.trim() == "args:")
        .expect("a container with args");
    let first = lines[at + 1].trim();
    if let Some(one) = first.strip_prefix("- ").filter(|s| *s != "|") {
        return one.to_string();
    }
    let body: Vec<&str> = lines[at + 2..]
        .iter()
        .take_while(|l| !l.trim_start().starts_with("volumeMounts:"))
        .copied()
        .collect();
    let indent = body[0].len() - body[0].trim_start().len();
    body.iter()
        .map(|l| l.get(indent..).unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// A manifest's `key: value`.
fn field(manifest: &str, key: &str) -> String {
    manifest
        .lines()
        .find_map(|l| l.trim().strip_prefix(&format!("{key}: ")))
        .unwrap_or_else(|| panic!("no {key}"))
        .trim()
        .to_string()
}

/// The Indexed Job's pods, run as Kubernetes would (JOB_COMPLETION_INDEX 0 to
/// completions - 1, the shared volume a directory), then the merge Job's: the merged
/// image equals the whole render of the same options. `kubectl apply --dry-run=client`
/// where kubectl reaches a cluster.
#[test]
fn kubernetes_manifests_render_parts_and_merge_them() {
    let render = std::fs::read_to_string(repo("deploy/kubernetes/render-parts.yaml")).unwrap();
    let merge = std::fs::read_to_string(repo("deploy/kubernetes/merge-job.yaml")).unwrap();
    let pvc = std::fs::read_to_string(repo("deploy/kubernetes/pvc.yaml")).unwrap();
    assert_eq!(field(&render, "completionMode"), "Indexed");
    let n: u32 = field(&render, "completions").parse().unwrap();
    let script = container_script(&render);
    assert!(
        script.contains(&format!("--parts {n}")),
        "--parts must equal completions: {script}"
    );
    let claim = field(&pvc, "name");
    assert_eq!(field(&render, "claimName"), claim);
    assert_eq!(field(&merge, "claimName"), claim);
    // The pods' commands, on this machine, at a small size.
    let d = TempDir::new("kubernetes");
    let vol = d.join("parts");
    std::fs::create_dir_all(&vol).unwrap();
    let bin = d.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    std::os::unix::fs::symlink(WELD, bin.join("weld")).unwrap();
    let local = |s: &str| {
        s.replace("/parts", vol.to_str().unwrap())
            .replace("cornell -a vcm -r 1024x1024 -i 4096", WELD_ARGS)
    };
    assert!(
        local(&script).contains(WELD_ARGS),
        "the manifest's render options changed: update this test"
    );
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    for k in 0..n {
        run_ok(
            Command::new("sh")
                .args(["-c", &local(&script)])
                .env("PATH", &path)
                .env("JOB_COMPLETION_INDEX", k.to_string()),
        );
    }
    run_ok(
        Command::new("sh")
            .args(["-c", &local(&container_script(&merge))])
            .env("PATH", &path),
    );
    assert_eq!(std::fs::read(vol.join("merged.exr")).unwrap(), whole(&d));

    if Command::new("kubectl")
        .arg("version")
        .arg("--client")
        .output()
        .is_err()
    {
        println!("kubectl not installed: skipping kubectl apply --dry-run=client");
        return;
    }
    let out = run_command(
        Command::new("kubectl")
            .args(["apply", "--dry-run=client", "-f"])
            .arg(repo("deploy/kubernetes")),
    );
    let err = &out.stderr;
    if !out.success() && (err.contains("connection refused") || err.contains("no configuration")) {
        println!("kubectl reaches no cluster (its dry run needs the API's schemas): skipping kubectl apply --dry-run=client");
        return;
    }
    assert!(out.success(), "kubectl apply --dry-run=client: {err}");
}

/// The Slurm path end to end where `sbatch` works: `deploy/slurm/submit` runs a 4-part
/// array and the dependent merge on the cluster; the merged image equals the whole
/// render. Skips, saying so, where Slurm is not installed or not running
/// (`deploy/slurm/local-cluster start` starts a single-node one).
#[test]
#[ignore = "slow tier: a render on a real Slurm (CI starts a single-node one)"]
fn slurm_end_to_end() {
    let works = Command::new("sinfo")
        .arg("-h")
        .output()
        .is_ok_and(|o| o.status.success());
    if !works {
        println!("no running Slurm (sinfo fails or is not installed): skipping the end-to-end Slurm test");
        return;
    }
    let d = TempDir::new("slurm-e2e");
    let parts = d.join("parts");
    let mut args = vec!["4".to_string(), parts.display().to_string()];
    args.extend(WELD_ARGS.split(' ').map(String::from));
    let out = run_command(
        Command::new(repo("deploy/slurm/submit"))
            .args(&args)
            .env("WELD", WELD),
    );
    assert!(out.success(), "submit: {}", out.describe());
    let merged = parts.join("merged.exr");
    let t = Instant::now();
    while !parts.join("merged.exr.state").exists() {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "the merge job did not finish in 2 minutes: {}",
            out.stdout_text()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    assert_eq!(std::fs::read(&merged).unwrap(), whole(&d));
}
