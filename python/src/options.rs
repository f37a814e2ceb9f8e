//! Keyword arguments into a render request, through the library's options.
//!
//! Python's options are `weld render`'s long options in snake_case
//! (`max_path_length=5` is `--max-path-length 5`). They are handed, as text, to the
//! library's parser ([`weld::request::Options::set`], the command line's too) and its
//! validation ([`weld::request::RenderRequest::new`]), so that the same options make the
//! same request, the same defaults and the same errors as the command line, and an option
//! added there is an option here. Error messages name the options the Python way
//! (`max_path_length: ...`).

use weld::error::{quote, Error, Result};
use weld::request::{Options, RenderRequest, OPTION_NAMES};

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
    "overwrite",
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
    let mut names: Vec<String> = OPTION_NAMES
        .iter()
        .map(|o| o.long)
        .filter(|long| *long != "scene" && !NOT_KEYWORDS.contains(long))
        .map(|long| long.replace('-', "_"))
        .collect();
    names.sort();
    names
}

/// Validates a render of `scene` (a built-in name or a file) with scene parameters
/// `defines`, `lenient` loading and `options` (snake_case names, Python values) into the
/// request the command line would make of the same options.
pub fn resolve(
    scene: &str,
    defines: &[(String, String)],
    lenient: bool,
    options: &[(String, Value)],
) -> Result<RenderRequest> {
    let python = |e: Error| match e {
        Error::Usage(message) => Error::Usage(python_names(&message)),
        other => other,
    };
    let mut o = Options::new();
    o.scene = Some(scene.to_string());
    for (name, value) in defines {
        o.set("define", &format!("{name}={value}"))
            .map_err(python)?;
    }
    o.lenient = lenient;
    for (name, value) in options {
        let long = name.replace('_', "-");
        let option = OPTION_NAMES
            .iter()
            .find(|o| o.long == long)
            .filter(|o| o.long != "scene" && !name.contains('-') && !NOT_KEYWORDS.contains(&o.long))
            .ok_or_else(|| {
                Error::usage(format!(
                    "unknown option '{}' (options: {})",
                    quote(name),
                    keywords().join(", ")
                ))
            })?;
        match (value, option.flag) {
            (Value::Flag(b), true) => o.set(&long, if *b { "true" } else { "false" }),
            (Value::Text(t), true) => Err(Error::usage(format!(
                "{name}: expected True or False, got '{}'",
                quote(t)
            ))),
            (Value::Flag(b), false) => Err(Error::usage(format!(
                "{name}: expected a number or a name, got {}",
                if *b { "True" } else { "False" }
            ))),
            (Value::Text(t), false) => o.set(&long, t),
        }
        .map_err(python)?;
    }
    RenderRequest::new(&o).map_err(python)
}

/// The global index of the first iteration of `job` from `first_iteration`'s value
/// (0 when not given): a non-negative integer from which the job's iterations fit the
/// 64-bit indices (a time budget keeps at least 2^63 of them).
pub fn first_iteration(value: Option<Value>, job: &RenderRequest) -> Result<u64> {
    let name = "first_iteration";
    let text = match value {
        None => return Ok(0),
        Some(Value::Text(t)) => t,
        Some(Value::Flag(b)) => {
            return Err(Error::usage(format!(
                "{name}: expected a non-negative integer, got {}",
                if b { "True" } else { "False" }
            )))
        }
    };
    let first = weld::request::parse::parse_count(name, &text, 0)?;
    let room = match job.budget {
        weld::render::Budget::Iterations(n) => n,
        weld::render::Budget::Time(_) => 1 << 63,
    };
    if first.checked_add(room).is_none() {
        return Err(Error::usage(format!(
            "{name}: {first} + {room} iterations pass the largest iteration index, {}",
            u64::MAX
        )));
    }
    Ok(first)
}

/// `message` with the command line's option names (`--max-path-length`, `-r`) in their
/// Python spelling (`max_path_length`, `resolution`).
fn python_names(message: &str) -> String {
    let mut longs: Vec<&str> = OPTION_NAMES.iter().map(|o| o.long).collect();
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
