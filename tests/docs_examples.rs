//! Runs the shell examples of README.md and docs/*.md, so that the documentation cannot
//! drift from the command line.
//!
//! The convention (README.md, "Contributing"): a fenced block tagged `sh` is runnable. It
//! holds only `weld` commands, one a line (blank lines and `#` comments allowed, and a
//! trailing `# comment` after a command), with no quoting or shell syntax. The blocks of
//! one file run in order in one temporary directory, so a later command may read what an
//! earlier one wrote; `weld` is the binary Cargo built for this test. A relative argument
//! that names a file of the repository (`tests/data/veach-mis.xml`) is copied into the
//! temporary directory at the same path first, since examples are typed from the
//! repository root. Every command must exit with status 0. Blocks that need a cluster,
//! Ray, files outside the repository or a long render are tagged `shell` (or `text`,
//! `console`) and are not run.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A directory under the system's temporary directory, removed with its contents on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(label: &str) -> TempDir {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let path =
            std::env::temp_dir().join(format!("weld-docs-{label}-{}-{n}", std::process::id()));
        let _ = fs::remove_dir_all(&path);
        fs::create_dir_all(&path).expect("create a temporary directory");
        TempDir(path)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// One runnable command of a document: its line number (1-based) and its arguments after
/// `weld`.
struct Example {
    line: usize,
    args: Vec<String>,
}

/// The commands of the `sh` blocks of `text`, in order, or an error naming the line that
/// breaks the convention.
fn runnable_examples(text: &str) -> Result<Vec<Example>, String> {
    let mut examples = Vec::new();
    let mut in_sh = false;
    let mut in_other = false;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if let Some(tag) = line.strip_prefix("```") {
            if in_sh || in_other {
                in_sh = false;
                in_other = false;
            } else if tag.trim() == "sh" {
                in_sh = true;
            } else {
                in_other = true;
            }
            continue;
        }
        if !in_sh {
            continue;
        }
        let command = match line.find(" #") {
            Some(at) => line[..at].trim(),
            None => line,
        };
        if command.is_empty() || command.starts_with('#') {
            continue;
        }
        if command.contains(['\'', '"', '`', '$', '|', '>', '<', ';', '&', '\\']) {
            return Err(format!(
                "line {}: an `sh` example holds no shell syntax (tag it `shell`): {command}",
                i + 1
            ));
        }
        let mut words = command.split_whitespace().map(str::to_string);
        if words.next().as_deref() != Some("weld") {
            return Err(format!(
                "line {}: an `sh` example holds only `weld` commands (tag others `shell`): {command}",
                i + 1
            ));
        }
        examples.push(Example {
            line: i + 1,
            args: words.collect(),
        });
    }
    Ok(examples)
}

/// The documents whose examples run: README.md and every docs/*.md, sorted.
fn documents(root: &Path) -> Vec<PathBuf> {
    let mut docs: Vec<PathBuf> = fs::read_dir(root.join("docs"))
        .expect("read docs/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    docs.insert(0, root.join("README.md"));
    docs
}

/// Copies each relative argument that names a file of the repository into `dir`.
fn copy_repository_files(root: &Path, dir: &Path, args: &[String]) {
    for arg in args {
        let rel = Path::new(arg);
        if rel.is_absolute() || arg.starts_with("..") || arg.starts_with('-') {
            continue;
        }
        let source = root.join(rel);
        let target = dir.join(rel);
        if source.is_file() && !target.exists() {
            if let Some(parent) = target.parent() {
                fs::create_dir_all(parent).expect("create the example's directory");
            }
            fs::copy(&source, &target).expect("copy a repository file for an example");
        }
    }
}

#[test]
fn every_runnable_example_of_the_docs_exits_with_status_0() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let weld = env!("CARGO_BIN_EXE_weld");
    let mut failures = Vec::new();
    let mut ran = 0;
    for doc in documents(root) {
        let name = doc.strip_prefix(root).unwrap_or(&doc).display().to_string();
        let text = fs::read_to_string(&doc).expect("read a document");
        let examples = match runnable_examples(&text) {
            Ok(examples) => examples,
            Err(e) => {
                failures.push(format!("{name}: {e}"));
                continue;
            }
        };
        if examples.is_empty() {
            continue;
        }
        let dir = TempDir::new(&name.replace(['/', '.'], "-"));
        for example in &examples {
            copy_repository_files(root, &dir.0, &example.args);
            eprintln!("{name}:{}: weld {}", example.line, example.args.join(" "));
            let out = Command::new(weld)
                .args(&example.args)
                .current_dir(&dir.0)
                .env_remove("SLURM_ARRAY_TASK_ID")
                .env_remove("JOB_COMPLETION_INDEX")
                .output()
                .expect("run weld");
            ran += 1;
            if !out.status.success() {
                failures.push(format!(
                    "{name}:{}: `weld {}` exited with {}: {}",
                    example.line,
                    example.args.join(" "),
                    out.status,
                    String::from_utf8_lossy(&out.stderr).trim()
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(ran > 0, "no runnable examples found in README.md and docs/");
}

#[test]
fn the_convention_is_enforced() {
    let ok = "text\n```sh\nweld scenes   # the list\n\n# a comment\nweld -i 2\n```\n```shell\nsbatch x\n```\n";
    let examples = runnable_examples(ok).expect("a valid document");
    let args: Vec<_> = examples.iter().map(|e| e.args.join(" ")).collect();
    assert_eq!(args, ["scenes", "-i 2"]);
    assert_eq!(examples[1].line, 6);
    assert!(runnable_examples("```sh\ncargo run\n```\n").is_err());
    assert!(runnable_examples("```sh\nweld -o a.png > log\n```\n").is_err());
}
