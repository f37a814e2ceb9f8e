//! The page of `weld compare` (`DIR/index.html`): each algorithm's image beside its
//! false-colour map of the relative error against the reference, and the plot of relMSE
//! against time (`DIR/relmse.svg`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use weld::error::Result;
use weld::fs::write_file_atomic;
use weld::image_io::{rel_mse, write_image, Image};
use weld::math::Rgb;
use weld::transport::Algorithm;

use super::plot::plot_svg;
use super::{escape, LOAD_CHECK_SCRIPT};
use crate::text::count;

/// What the page shows of one algorithm's render.
pub struct Run {
    pub algorithm: Algorithm,
    /// The final image.
    pub image: Image,
    pub iterations: u64,
    pub seconds: f64,
    /// The mean relative standard error of the image, where it can be estimated.
    pub mrse: Option<f64>,
    /// Its curve of (seconds, relMSE) against the reference, every point positive.
    pub curve: Vec<(f64, f64)>,
}

/// Where the reference of a page comes from.
pub enum ReferenceSource {
    File(PathBuf),
    /// The most converged image of the run: this algorithm's.
    MostConverged(Algorithm),
}

/// Relative errors shown at the top of the false-colour scale.
pub const ERROR_SCALE_MAX: f64 = 1.0;

/// The false-colour map of the per-pixel relative error |x - ref| / sqrt(ref^2 + 0.01)
/// (the square root of relMSE's per-pixel term), averaged over the colour channels: black
/// (0) through purple and orange to yellow ([`ERROR_SCALE_MAX`] and above).
pub fn error_map(img: &Image, reference: &Image) -> Image {
    let data = img
        .data
        .iter()
        .zip(&reference.data)
        .map(|(p, r)| {
            let e: f64 = p
                .to_array()
                .into_iter()
                .zip(r.to_array())
                .map(|(x, r)| {
                    let (x, r) = (f64::from(x), f64::from(r));
                    (x - r).abs() / (r * r + 0.01).sqrt()
                })
                .sum::<f64>()
                / 3.0;
            false_colour((e / ERROR_SCALE_MAX).clamp(0.0, 1.0) as f32)
        })
        .collect();
    Image {
        width: img.width,
        height: img.height,
        data,
    }
}

/// A colour for t in [0, 1] (linear RGB; an inferno-like ramp, given in sRGB).
fn false_colour(t: f32) -> Rgb {
    const STOPS: [(f32, f32, f32); 5] = [
        (0.0, 0.0, 0.02),
        (0.34, 0.06, 0.43),
        (0.73, 0.21, 0.33),
        (0.98, 0.55, 0.04),
        (0.99, 1.0, 0.64),
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let lerp = |a: f32, b: f32| (a + (b - a) * f).powf(2.2);
    Rgb::new(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

/// The files [`write_page`] writes into its directory for `algorithms`, so that a
/// command can check them before it renders.
pub fn page_files(algorithms: &[Algorithm]) -> Vec<String> {
    let mut files: Vec<String> = algorithms
        .iter()
        .flat_map(|a| {
            [
                format!("{}.png", a.name()),
                format!("{}-error.png", a.name()),
            ]
        })
        .collect();
    files.extend(["reference.png", "relmse.svg", "index.html"].map(String::from));
    files
}

/// Writes the images, error maps, plot and `index.html` of a comparison into `dir`;
/// returns the page's path.
pub fn write_page(
    dir: &Path,
    title: &str,
    runs: &[Run],
    reference: &Image,
    source: &ReferenceSource,
) -> Result<PathBuf> {
    let mut curves = Vec::new();
    let mut rows = String::new();
    for run in runs {
        let alg = run.algorithm;
        let name = alg.name();
        let image = &run.image;
        write_image(&dir.join(format!("{name}.png")), image)?;
        write_image(
            &dir.join(format!("{name}-error.png")),
            &error_map(image, reference),
        )?;
        let e = rel_mse(image, reference)?;
        let mrse = run
            .mrse
            .map(|v| format!("{:.2} %", 100.0 * v))
            .unwrap_or_else(|| "n/a".into());
        let _ = writeln!(
            rows,
            "<tr><th>{name}<br><span class=\"meta\">{}</span></th>\
<td><img src=\"{name}.png\" alt=\"{name}\"></td><td><img src=\"{name}-error.png\" alt=\"{name} error\"></td>\
<td class=\"meta\">{}<br>{:.2} s<br>relMSE {e:.3e}<br>mean rel. std. error {mrse}</td></tr>",
            alg.description(),
            count(run.iterations, "iteration"),
            run.seconds,
        );
        curves.push((name.to_string(), run.curve.clone()));
    }
    write_image(&dir.join("reference.png"), reference)?;
    let svg = plot_svg(title, &curves)?;
    write_file_atomic(&dir.join("relmse.svg"), svg.as_bytes())?;
    let note = match source {
        ReferenceSource::File(p) => format!("Reference: {}.", escape(&p.display().to_string())),
        ReferenceSource::MostConverged(a) => format!(
            "No reference was given: the reference is the most converged image of the run (the {} image, lowest mean relative standard error), so its own error is not an error against the truth, and its curve ends before its last point.",
            a.name()
        ),
    };
    let html = format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Weld comparison</title>\n\
<style>body{{font-family:sans-serif;background:#222;color:#ddd}} td,th{{padding:4px;vertical-align:top}} \
img{{width:320px;image-rendering:pixelated}} img.plot{{width:640px;background:#fff}} .meta{{font-size:12px;color:#aaa}}</style>\n\
</head><body>\n<h1>Weld comparison: {}</h1>\n<p>{note}</p>\n\
<p>Error maps: per-pixel relative error |x - ref| / sqrt(ref<sup>2</sup> + 0.01), mean over the colour channels, from black (0) to yellow ({ERROR_SCALE_MAX} or more). The plot samples each render at powers of two of the iterations and where its time ran out.</p>\n\
<p><img class=\"plot\" src=\"relmse.svg\" alt=\"relMSE against time\"></p>\n\
<table>\n<tr><th>algorithm</th><th>image</th><th>relative error</th><th></th></tr>\n{rows}\
<tr><th>reference</th><td><img src=\"reference.png\" alt=\"reference\"></td><td></td><td></td></tr>\n</table>\n{LOAD_CHECK_SCRIPT}</body></html>\n",
        escape(title)
    );
    let index = dir.join("index.html");
    write_file_atomic(&index, html.as_bytes())?;
    Ok(index)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_false_colour_ramp_runs_from_black_to_yellow() {
        assert!(false_colour(0.0).max_element() < 0.01);
        let top = false_colour(1.0);
        assert!(top.x > 0.9 && top.y > 0.9 && top.z < 0.5);
        assert_eq!(false_colour(2.0), top);
    }
}
