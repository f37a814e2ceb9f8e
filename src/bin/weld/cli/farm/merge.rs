//! `weld merge STATE... -o OUT.exr [--state OUT.state]`: adds the states of parts of one
//! render ([`weld::state::merge`]) into its image and, optionally, its merged state. The
//! image, its output variables' sibling files and the state are distinct files, none of
//! them one of the states merged ([`weld::request::outputs`]).

use weld::aov::{layers, Aov};
use weld::error::{Error, Result};
use weld::image_io::{sibling_path, write_image_with_layers, ImageFormat};
use weld::request::outputs::{check_all_writable, check_distinct, check_not_inputs, Input, Output};
use weld::state::{merge, show, State};

use super::super::options::MergeArgs;

pub fn run(a: &MergeArgs) -> Result<()> {
    let format = ImageFormat::from_path(&a.output)?;
    let mut outputs = vec![Output::new("-o", &a.output)];
    if let Some(s) = &a.state {
        outputs.push(Output::new("--state", s));
    }
    let inputs: Vec<Input> = a
        .states
        .iter()
        .map(|p| Input::new("one of the states merged", p))
        .collect();
    check_distinct(&outputs)?;
    check_not_inputs(&outputs, &inputs)?;
    check_all_writable(&outputs)?;
    let states = a
        .states
        .iter()
        .map(|p| State::read(p))
        .collect::<Result<Vec<_>>>()?;
    let names: Vec<String> = a.states.iter().map(|p| p.display().to_string()).collect();
    let merged = merge(&states, &names).map_err(|e| Error::usage(format!("merge: {e}")))?;
    for g in &merged.gaps {
        eprintln!(
            "weld: warning: no state holds iterations {} (a part missing?)",
            show(g)
        );
    }
    let state = merged.state;
    // The output variables the parts summed (`--aov`) go with the image, as `weld render`
    // writes them, and with them the variance (always in the sums).
    let acc = state.accumulator();
    let mut aovs: Vec<Aov> = Aov::ALL
        .into_iter()
        .filter(|a| {
            a.accumulator_channel()
                .is_some_and(|c| acc.channel(c).is_some())
        })
        .collect();
    if !aovs.is_empty() {
        aovs.push(Aov::Variance);
    }
    // Formats other than EXR put the output variables in sibling files.
    if format != ImageFormat::Exr {
        for v in &aovs {
            outputs.push(Output::new(
                format!("the output variable {}", v.name()),
                sibling_path(&a.output, v.name()),
            ));
        }
        check_distinct(&outputs)?;
        check_not_inputs(&outputs, &inputs)?;
        check_all_writable(&outputs)?;
    }
    if let Some(w) = weld::aov::clamped_variance_warning(acc, &aovs) {
        eprintln!("weld: warning: {w}");
    }
    write_image_with_layers(&a.output, &acc.image(), &layers(acc, &aovs))?;
    if let Some(s) = &a.state {
        state.write(s)?;
    }
    let ranges: Vec<String> = state.ranges().iter().map(show).collect();
    eprintln!(
        "merged {} states: {} iterations ({}) -> {}{}",
        states.len(),
        state.accumulator().iterations(),
        ranges.join(", "),
        a.output.display(),
        a.state
            .as_ref()
            .map(|s| format!(", state {}", s.display()))
            .unwrap_or_default()
    );
    Ok(())
}
