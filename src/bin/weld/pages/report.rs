//! The page of `weld report` (`DIR/index.html`): a table of every preset rendered with
//! every algorithm, each cell its image and numbers, each row its plot of relMSE against
//! time.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use weld::error::Result;
use weld::fs::write_file_atomic;
use weld::render::Budget;
use weld::transport::{Algorithm, Settings};

use super::LOAD_CHECK_SCRIPT;
use crate::text::describe_budget;

/// One rendered cell of the report.
pub struct Cell {
    /// The image's file name in the report's directory.
    pub file: String,
    pub iterations: u64,
    pub seconds: f64,
    /// Against the preset's reference, where there is one.
    pub rel_mse: Option<f64>,
    /// The mean over pixels and colour channels.
    pub mean: f32,
}

/// Writes `index.html` into `dir` for the `rows` of cells (one per preset, in the order of
/// [`Algorithm::ALL`]) and their `plots` (file names in `dir`); returns the page's path.
pub fn write_page(
    dir: &Path,
    rows: &[(&str, Vec<Cell>)],
    plots: &[String],
    budget: Budget,
    width: u32,
    height: u32,
    settings: &Settings,
) -> Result<PathBuf> {
    let html = page(rows, plots, budget, width, height, settings);
    let index = dir.join("index.html");
    write_file_atomic(&index, html.as_bytes())?;
    Ok(index)
}

fn page(
    rows: &[(&str, Vec<Cell>)],
    plots: &[String],
    budget: Budget,
    w: u32,
    h: u32,
    s: &Settings,
) -> String {
    let mut o = String::new();
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Weld report</title>\n<style>\
body{{font-family:sans-serif;background:#222;color:#ddd}} table{{border-collapse:collapse}} \
td,th{{padding:4px;text-align:center;vertical-align:top}} img{{width:256px;image-rendering:pixelated}} img.plot{{width:480px;background:#fff}} \
.meta{{font-size:12px;color:#aaa}}</style></head><body>\n<h1>Weld: all presets x all algorithms</h1>\n\
<p>{w}x{h}, budget {} per image; max path length {}, radius factor {}, alpha {}, seed {}.</p>\n<table>\n<tr><th>scene</th>",
        describe_budget(budget),
        s.max_path_length,
        s.radius_factor,
        s.radius_alpha,
        s.seed
    );
    for a in Algorithm::ALL {
        let _ = write!(o, "<th>{} ({})</th>", a.name(), a.description());
    }
    o.push_str("<th>relMSE against time</th></tr>\n");
    for ((preset, cells), plot) in rows.iter().zip(plots) {
        let _ = write!(o, "<tr><th>{preset}</th>");
        for c in cells {
            let rel = c
                .rel_mse
                .map(|r| format!("<br>relMSE {r:.4}"))
                .unwrap_or_default();
            let _ = write!(
                o,
                "<td><img src=\"{}\" alt=\"{}\"><div class=\"meta\">{} it, {:.2} s, mean {:.4}{}</div></td>",
                c.file, c.file, c.iterations, c.seconds, c.mean, rel
            );
        }
        let _ = write!(
            o,
            "<td><img class=\"plot\" src=\"{plot}\" alt=\"relMSE against time\"></td>"
        );
        o.push_str("</tr>\n");
    }
    o.push_str("</table>\n");
    o.push_str(LOAD_CHECK_SCRIPT);
    o.push_str("</body></html>\n");
    o
}
