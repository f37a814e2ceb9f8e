//! `weld report`: every preset rendered with every algorithm, as one HTML page.
//!
//! Writes `DIR/index.html` and one PNG per image (`DIR/PRESET-ALGO.png`). With
//! `--reference-dir`, each image's relMSE against `REFDIR/PRESET-*.pfm` (the first
//! match in name order) is shown as well.

use std::path::{Path, PathBuf};

use weld::error::{Error, Result};
use weld::fs::write_file_atomic;
use weld::image_io::{read_image, rel_mse, write_image, Image};
use weld::request::{Options, RenderRequest};
use weld::transport::Algorithm;

use crate::cli::options::{parse_resolution, parse_threads, ReportArgs};
use crate::compare::{most_converged, rel_mse_curve, sample_curve};
use crate::pages::plot::plot_svg;
use crate::pages::report::{write_page, Cell};
use weld::request::parse::parse_budget;

/// What a cell shows of its render.
struct Rendering {
    image: Image,
    iterations: u64,
    seconds: f64,
}

/// The presets a report shows.
pub const PRESETS: [&str; 4] = ["smallvcm-0", "smallvcm-1", "smallvcm-2", "smallvcm-3"];

/// Finds `DIR/PRESET-*.pfm` (first in name order).
fn find_reference(dir: &Path, preset: &str) -> Result<Option<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut found: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(&format!("{preset}-")) && n.ends_with(".pfm"))
        })
        .collect();
    found.sort();
    Ok(found.into_iter().next())
}

pub fn run(a: &ReportArgs) -> Result<()> {
    let budget = parse_budget(a.iterations.as_ref(), a.time.as_ref(), 4)?;
    let (width, height) = parse_resolution(a.resolution.as_deref().unwrap_or("512x512"))?;
    let threads = parse_threads(a.threads.as_ref())?;
    let dir = a.output.clone().unwrap_or_else(|| PathBuf::from("report"));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    if let Some(r) = &a.reference_dir {
        if !r.is_dir() {
            return Err(Error::io(r, "reference directory does not exist"));
        }
    }
    // The presets' own settings (their defaults): each cell is `weld render PRESET -a ALGO`.
    let mut options = Options::new();
    options.resolution = Some((width, height));
    options.threads = Some(threads);
    let settings = RenderRequest::new(&options)?.settings;
    let mut rows = Vec::new();
    let mut plots = Vec::new();
    for preset in PRESETS {
        options.scene = Some(preset.to_string());
        let request = RenderRequest::new(&options)?;
        let scene = request.load_scene()?;
        let reference: Option<Image> = match &a.reference_dir {
            Some(r) => match find_reference(r, preset)? {
                Some(p) => {
                    let img = read_image(&p)?;
                    if img.width as u32 != width || img.height as u32 != height {
                        return Err(Error::image(
                            &p,
                            format!(
                                "reference is {}x{}, the report renders {width}x{height}",
                                img.width, img.height
                            ),
                        ));
                    }
                    Some(img)
                }
                None => None,
            },
            None => None,
        };
        let mut cells = Vec::new();
        let mut runs = Vec::new();
        for algo in Algorithm::ALL {
            // Sampled at powers of two of the iterations for the plot (the same image as
            // one uninterrupted render).
            let cell = RenderRequest {
                algorithm: algo,
                ..request.clone()
            };
            let sampled = sample_curve(&scene, &cell, budget)?;
            let r = Rendering {
                image: sampled.image(),
                iterations: sampled.accumulator.iterations(),
                seconds: sampled.seconds,
            };
            runs.push((algo, sampled));
            let file = format!("{preset}-{}.png", algo.name());
            write_image(&dir.join(&file), &r.image)?;
            let rel = reference
                .as_ref()
                .map(|rf| rel_mse(&r.image, rf))
                .transpose()?;
            let m = r.image.mean();
            eprintln!(
                "{preset} {}: {} iterations in {:.2} s",
                algo.name(),
                r.iterations,
                r.seconds
            );
            cells.push(Cell {
                file,
                iterations: r.iterations,
                seconds: r.seconds,
                rel_mse: rel,
                mean: (m.x + m.y + m.z) / 3.0,
            });
        }
        let plot = format!("{preset}-relmse.svg");
        let (reference, note) = match &reference {
            Some(r) => (r.clone(), "against the reference"),
            None => {
                let i = most_converged(&runs).unwrap_or(0);
                (
                    runs[i].1.image(),
                    "against the most converged image (no reference)",
                )
            }
        };
        let curves = runs
            .iter()
            .map(|(a, s)| Ok((a.name().to_string(), rel_mse_curve(s, &reference)?)))
            .collect::<Result<Vec<_>>>()?;
        let svg = plot_svg(&format!("{preset}: relMSE {note}"), &curves)?;
        write_file_atomic(&dir.join(&plot), svg.as_bytes())?;
        plots.push(plot);
        rows.push((preset, cells));
    }
    let index = write_page(&dir, &rows, &plots, budget, width, height, &settings)?;
    eprintln!("report written to {}", index.display());
    Ok(())
}
