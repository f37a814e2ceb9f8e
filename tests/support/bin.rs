//! The `weld` binary run as a user runs it: [`run`] gives what any run gave, [`ok`] a run
//! that must succeed, [`refused`] the one-line error of a run that must be refused.

use std::path::Path;
use std::process::{Command, Output, Stdio};

/// The path of the `weld` binary of this build.
pub const WELD: &str = env!("CARGO_BIN_EXE_weld");

/// What one run of a command gave.
pub struct Run {
    /// The command line, for messages.
    pub command: String,
    /// The exit status; `None` when a signal ended the process.
    pub code: Option<i32>,
    pub stdout: Vec<u8>,
    pub stderr: String,
}

impl Run {
    /// The run of `command` (described by `command`'s `Debug` form) that gave `output`.
    pub fn from_output(command: String, output: Output) -> Run {
        Run {
            command,
            code: output.status.code(),
            stdout: output.stdout,
            stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
        }
    }

    /// Exit status 0.
    pub fn success(&self) -> bool {
        self.code == Some(0)
    }

    /// Standard output as text.
    pub fn stdout_text(&self) -> String {
        String::from_utf8_lossy(&self.stdout).into_owned()
    }

    /// The command, its status and both outputs, for an assertion's message.
    pub fn describe(&self) -> String {
        format!(
            "{}\nstatus: {:?}\nstdout: {}\nstderr: {}",
            self.command,
            self.code,
            self.stdout_text(),
            self.stderr
        )
    }
}

/// The `weld` binary of this build as a command run in `dir`, stdin closed: for runs
/// that need more than arguments (environment variables, a spawned child).
pub fn weld_command(dir: &Path) -> Command {
    let mut cmd = Command::new(WELD);
    cmd.current_dir(dir).stdin(Stdio::null());
    cmd
}

/// Runs `cmd` to the end, its stdout and stderr captured.
pub fn run_command(cmd: &mut Command) -> Run {
    let output = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    Run::from_output(format!("{cmd:?}"), output)
}

/// Runs `weld ARGS` in `dir`.
pub fn run(dir: &Path, args: &[&str]) -> Run {
    let mut run = run_command(weld_command(dir).args(args));
    run.command = format!("weld {}", args.join(" "));
    run
}

/// Runs `weld ARGS` in `dir`, which must exit with status 0 and without a panic.
pub fn ok(dir: &Path, args: &[&str]) -> Run {
    let run = run(dir, args);
    assert!(run.success(), "expected success:\n{}", run.describe());
    assert!(!run.stderr.contains("panicked"), "{}", run.describe());
    run
}

/// Runs `weld ARGS` in `dir`, which must be refused: exit status 2, exactly one
/// non-empty, terminated line on stderr, no panic, nothing on stdout. Returns the line
/// (with its newline).
pub fn refused(dir: &Path, args: &[&str]) -> String {
    let run = run(dir, args);
    let what = run.describe();
    assert_eq!(run.code, Some(2), "exit status must be 2:\n{what}");
    assert!(!run.stderr.contains("panicked"), "panic:\n{what}");
    let lines: Vec<&str> = run.stderr.lines().collect();
    assert_eq!(lines.len(), 1, "stderr must be exactly one line:\n{what}");
    assert!(!lines[0].trim().is_empty(), "empty error line:\n{what}");
    assert!(
        run.stderr.ends_with('\n'),
        "error line is not terminated:\n{what}"
    );
    assert!(run.stdout.is_empty(), "stdout on error:\n{what}");
    run.stderr
}
