//! Keyword arguments into a render job, through the command line's own options.
//!
//! Python's options are `weld render`'s long options in snake_case
//! (`max_path_length=5` is `--max-path-length 5`). They are handed, as text, to the
//! command line's parser and validation (`src/bin/weld/cli/options.rs`, compiled into
//! this crate as it is), so that the same options make the same job, the same defaults
//! and the same errors as the command line, and an option added there is an option here.
//! Error messages name the options the Python way (`max_path_length: ...`).

use clap::{ArgAction, CommandFactory, Parser};

use weld::error::{quote, Error, Result};

/// `weld render`'s option set and its validation, shared with the command line.
#[allow(dead_code, clippy::all)]
#[path = "../../src/bin/weld/cli/options.rs"]
mod cli;

pub use cli::Job;

/// An option's value from Python: a flag's `True`/`False`, or any other value as text.
#[derive(Clone, Debug)]
pub enum Value {
    Flag(bool),
    Text(String),
}

/// Long options of `weld render` that Python takes elsewhere or not at all: the output
/// (renders return arrays), scene parameters and leniency (`weld.load`), per-technique
/// images (`techniques=True`, `unweighted=True`), and the command line's state files and
/// parts (Python renders ranges with `first_iteration` and merges `Sums`), and the output
/// variables and denoiser, which write files beside an output.
const NOT_KEYWORDS: &[&str] = &[
    "output",
    "define",
    "lenient",
    "technique-images",
    "unweighted",
    "checkpoint",
    "checkpoint-every",
    "resume",
    "part",
    "parts",
    "aov",
    "denoise",
];

/// Short options of the command line and their Python names, for error messages.
const SHORT_NAMES: &[(&str, &str)] = &[
    ("-i", "iterations"),
    ("-t", "time"),
    ("-r", "resolution"),
    ("-a", "algorithm"),
    ("-D", "scene parameter"),
];

/// The render options Python accepts as keywords, snake_case, sorted.
pub fn keywords() -> Vec<String> {
    let command = cli::Cli::command();
    let mut names: Vec<String> = command
        .find_subcommand("render")
        .map(|render| {
            render
                .get_arguments()
                .filter_map(|a| a.get_long())
                .filter(|long| !NOT_KEYWORDS.contains(long))
                .map(|long| long.replace('-', "_"))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// Validates a render of `scene` (a built-in name or a file) with scene parameters
/// `defines`, `lenient` loading and `options` (snake_case names, Python values) into the
/// job the command line would make of the same options.
pub fn resolve(
    scene: &str,
    defines: &[(String, String)],
    lenient: bool,
    options: &[(String, Value)],
) -> Result<Job> {
    let command = cli::Cli::command();
    let render = command
        .find_subcommand("render")
        .ok_or_else(|| Error::usage("the command line has no render command"))?;
    let mut argv: Vec<String> = vec!["weld".into(), "render".into()];
    for (name, value) in defines {
        argv.push("-D".into());
        argv.push(format!("{name}={value}"));
    }
    if lenient {
        argv.push("--lenient".into());
    }
    for (name, value) in options {
        let long = name.replace('_', "-");
        let arg = render
            .get_arguments()
            .find(|a| a.get_long() == Some(long.as_str()))
            .filter(|_| !name.contains('-') && !NOT_KEYWORDS.contains(&long.as_str()))
            .ok_or_else(|| {
                Error::usage(format!(
                    "unknown option '{}' (options: {})",
                    quote(name),
                    keywords().join(", ")
                ))
            })?;
        let is_flag = matches!(arg.get_action(), ArgAction::SetTrue);
        match (value, is_flag) {
            (Value::Flag(true), true) => argv.push(format!("--{long}")),
            (Value::Flag(false), true) => {}
            (Value::Text(t), true) => {
                return Err(Error::usage(format!(
                    "{name}: expected True or False, got '{}'",
                    quote(t)
                )))
            }
            (Value::Flag(b), false) => {
                return Err(Error::usage(format!(
                    "{name}: expected a number or a name, got {}",
                    if *b { "True" } else { "False" }
                )))
            }
            (Value::Text(t), false) => argv.push(format!("--{long}={t}")),
        }
    }
    // The scene last, after `--`, so that no name is taken for an option.
    argv.push("--".into());
    argv.push(scene.to_string());
    let parsed = cli::Cli::try_parse_from(&argv).map_err(|e| {
        let text = e.render().to_string();
        let line = text.lines().next().unwrap_or("invalid options").to_string();
        Error::usage(python_names(line.trim_start_matches("error: ")))
    })?;
    let args = match parsed.command {
        Some(cli::Command::Render(args)) => args,
        _ => return Err(Error::usage("the options did not make a render")),
    };
    args.resolve().map_err(|e| match e {
        Error::Usage(message) => Error::Usage(python_names(&message)),
        other => other,
    })
}

/// `message` with the command line's option names (`--max-path-length`, `-r`) in their
/// Python spelling (`max_path_length`, `resolution`).
fn python_names(message: &str) -> String {
    let mut longs: Vec<String> = cli::Cli::command()
        .find_subcommand("render")
        .map(|r| {
            r.get_arguments()
                .filter_map(|a| a.get_long().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    // Longest first, so that no name is replaced inside a longer one.
    longs.sort_by_key(|l| std::cmp::Reverse(l.len()));
    let mut out = message.to_string();
    for long in longs {
        out = out.replace(&format!("--{long}"), &long.replace('-', "_"));
    }
    for (short, name) in SHORT_NAMES {
        if let Some(rest) = out.strip_prefix(&format!("{short}:")) {
            out = format!("{name}:{rest}");
        }
        out = out.replace(&format!(" {short} "), &format!(" {name} "));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn option_names_are_spelt_the_python_way() {
        assert_eq!(
            python_names("--max-path-length: must be at least 1, got 0"),
            "max_path_length: must be at least 1, got 0"
        );
        assert_eq!(
            python_names("-r: '5' is not a resolution"),
            "resolution: '5' is not a resolution"
        );
        assert!(keywords().contains(&"max_path_length".to_string()));
        assert!(!keywords().contains(&"output".to_string()));
    }
}
