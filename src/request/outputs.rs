//! The files a render writes ([`RenderRequest::outputs`]) and the rules they keep, checked
//! before any work is spent: no two of them name one file, none of them is one of the
//! render's inputs (the scene's files, the state it resumes), each can be written
//! ([`crate::fs::check_writable`]), and a state file that exists is continued
//! (`--resume`) or replaced on request (`--overwrite`), never truncated by surprise.
//! `weld merge` keeps the same rules with [`check_distinct`] and [`check_not_inputs`].

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::fs::{check_writable, output_kind, same_file, shown, FileId, OutputKind};
use crate::image_io::{sibling_path, ImageFormat};
use crate::scene::{Scene, SceneSpec};

use super::RenderRequest;

/// One file a command writes, with what asks for it.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// What asks for the file, as messages name it: `-o`, `--checkpoint`, `--denoise`.
    pub option: String,
    pub path: PathBuf,
}

impl Output {
    pub fn new(option: impl Into<String>, path: impl Into<PathBuf>) -> Output {
        Output {
            option: option.into(),
            path: path.into(),
        }
    }
}

/// One file a command reads, with what it is to messages: `the scene file`.
#[derive(Clone, Debug)]
pub struct Input {
    pub what: String,
    pub path: PathBuf,
}

impl Input {
    pub fn new(what: impl Into<String>, path: impl Into<PathBuf>) -> Input {
        Input {
            what: what.into(),
            path: path.into(),
        }
    }
}

/// Refuses two outputs that name one file (after their links, [`same_file`]).
///
/// # Errors
/// [`Error::Usage`] naming both outputs and the file.
pub fn check_distinct(outputs: &[Output]) -> Result<()> {
    let ids: Vec<FileId> = outputs.iter().map(|o| FileId::of(&o.path)).collect();
    for (i, a) in outputs.iter().enumerate() {
        for (j, b) in outputs.iter().enumerate().skip(i + 1) {
            if ids[i].same(&ids[j]) {
                return Err(Error::usage(format!(
                    "{} '{}' and {} '{}' name one file: each output needs a file of its own",
                    a.option,
                    shown(&a.path),
                    b.option,
                    shown(&b.path)
                )));
            }
        }
    }
    Ok(())
}

/// Refuses an output that is one of `inputs` (after links, [`same_file`]).
///
/// # Errors
/// [`Error::Usage`] naming the output and what the input is.
pub fn check_not_inputs(outputs: &[Output], inputs: &[Input]) -> Result<()> {
    let ids: Vec<FileId> = inputs.iter().map(|i| FileId::of(&i.path)).collect();
    for o in outputs {
        let id = FileId::of(&o.path);
        if let Some(k) = ids.iter().position(|i| i.same(&id)) {
            return Err(Error::usage(format!(
                "{} '{}' names {} ('{}'): an output never replaces an input",
                o.option,
                shown(&o.path),
                inputs[k].what,
                shown(&inputs[k].path)
            )));
        }
    }
    Ok(())
}

/// Checks that every output can be written ([`check_writable`]), before any work.
///
/// # Errors
/// The first output that cannot be written.
pub fn check_all_writable(outputs: &[Output]) -> Result<()> {
    outputs.iter().try_for_each(|o| check_writable(&o.path))
}

/// Refuses a state file `checkpoint` (named by `option`) that exists as a regular file,
/// unless it is the state `resume` continues or `overwrite` asks to replace it; and one
/// that cannot be written.
///
/// # Errors
/// [`Error::Usage`] naming `--resume` and `--overwrite`; what [`check_writable`] refuses.
pub fn check_fresh_state(
    option: &str,
    checkpoint: &Path,
    resume: Option<&Path>,
    overwrite: bool,
) -> Result<()> {
    check_writable(checkpoint)?;
    let continued = resume.is_some_and(|r| same_file(r, checkpoint));
    if continued || overwrite {
        return Ok(());
    }
    let (_, kind) = output_kind(checkpoint)?;
    if kind == OutputKind::Regular {
        let name = shown(checkpoint);
        return Err(Error::usage(format!(
            "{option} '{name}' exists and would be replaced: give --resume '{name}' to continue its render, or --overwrite to replace it"
        )));
    }
    Ok(())
}

impl RenderRequest {
    /// Every file a render of this request writes: the image (`-o`), its output variables'
    /// sibling files (formats other than EXR), the denoised image, the state.
    pub fn outputs(&self) -> Vec<Output> {
        let mut out = vec![Output::new("-o", &self.output)];
        let exr = matches!(ImageFormat::from_path(&self.output), Ok(ImageFormat::Exr));
        if !exr {
            for a in &self.aovs {
                out.push(Output::new(
                    format!("the output variable {}", a.name()),
                    sibling_path(&self.output, a.name()),
                ));
            }
        }
        if self.denoise {
            out.push(Output::new(
                "--denoise",
                sibling_path(&self.output, "denoised"),
            ));
        }
        if let Some(c) = &self.plan.checkpoint {
            out.push(Output::new(self.state_option(), c));
        }
        out
    }

    /// How messages name the state file: `--checkpoint`, or where its path came from.
    pub(super) fn state_option(&self) -> &'static str {
        state_option(self.plan.checkpoint_from)
    }

    /// The inputs known before the scene is loaded: the scene file and the resumed state
    /// (which the state file may continue in place).
    fn known_inputs(&self) -> Vec<Input> {
        let mut inputs = Vec::new();
        if let Some(SceneSpec::File(p)) = &self.scene {
            inputs.push(Input::new("the scene file", p));
        }
        if let Some(r) = &self.plan.resume {
            inputs.push(Input::new("the state --resume reads", r));
        }
        inputs
    }

    /// The outputs' rules that need no scene: distinct files, none the scene file, none
    /// the resumed state (but the state file continuing it).
    pub(super) fn check_outputs_early(&self) -> Result<()> {
        let outputs = self.outputs();
        check_distinct(&outputs)?;
        let inputs = self.known_inputs();
        let resume = self.plan.resume.as_deref();
        let continuing = |o: &&Output| {
            self.plan.checkpoint.as_deref() == Some(o.path.as_path())
                && resume.is_some_and(|r| same_file(r, &o.path))
        };
        let others: Vec<Output> = outputs.iter().filter(|o| !continuing(o)).cloned().collect();
        check_not_inputs(&others, &inputs)
    }

    /// Refuses an output of this request ([`RenderRequest::outputs`]) that is one of the
    /// files `scene` was loaded from ([`Scene::inputs`]): for a client that writes the
    /// image, before it renders.
    ///
    /// # Errors
    /// [`Error::Usage`] naming the output and the input.
    pub fn check_outputs(&self, scene: &Scene) -> Result<()> {
        check_not_inputs(&self.outputs(), &scene_inputs(scene))
    }

    /// [`RenderRequest::check_outputs`] for the state file alone: what the library writes
    /// itself.
    pub(super) fn check_state_output(&self, scene: &Scene) -> Result<()> {
        match &self.plan.checkpoint {
            Some(c) => {
                check_not_inputs(&[Output::new(self.state_option(), c)], &scene_inputs(scene))
            }
            None => Ok(()),
        }
    }
}

/// The files `scene` was loaded from, as inputs.
fn scene_inputs(scene: &Scene) -> Vec<Input> {
    scene
        .inputs
        .iter()
        .map(|p| Input::new("one of the scene's files", p))
        .collect()
}

/// Where a state file's path came from: how messages name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateFrom {
    /// `--checkpoint FILE`.
    Checkpoint,
    /// `--resume FILE` without `--checkpoint`: the resumed file, continued.
    Resume,
    /// A range or part without either: `OUTPUT.state`.
    Default,
}

/// How messages name a state file whose path came `from`.
pub fn state_option(from: StateFrom) -> &'static str {
    match from {
        StateFrom::Checkpoint => "--checkpoint",
        StateFrom::Resume => "--resume",
        StateFrom::Default => "the state file (OUTPUT.state of a range or part)",
    }
}
