//! `weld compare`: one scene rendered by several algorithms for the same time, as an HTML
//! page (`DIR/index.html`) with the images, false-colour relative-error maps against a
//! reference, and a log-log plot of relMSE against time (`DIR/relmse.svg`).
//!
//! The curves are sampled during the render at powers of two of the iterations: the
//! render runs in ranges 0..1, 1..2, 2..4, 4..8, ..., each continuing the sums of the one
//! before ([`RenderRequest::accumulator`]), so the image after each range is the accumulator's
//! image at iteration 2^k, the same as an uninterrupted render's. The last point is where
//! the time ran out. Without `--reference` the reference is the run's most converged image
//! (the lowest mean relative standard error), which the page and stderr say.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use weld::error::{quote, Error, Result};
use weld::film::Accumulator;
use weld::image_io::{read_image, rel_mse, write_image, Image};
use weld::math::Rgb;
use weld::render::{Budget, Control, Progress};
use weld::request::{Hooks, RenderRequest};
use weld::scene::Scene;
use weld::transport::observer::NoObserver;
use weld::transport::Algorithm;

use crate::cli::options::{parse_float, CompareArgs, RenderArgs};

/// One point of a convergence curve: the image `seconds` into the render (after a power
/// of two of the iterations, or at its end).
pub struct Point {
    pub seconds: f64,
    pub image: Image,
}

/// A render sampled at powers of two of the iterations.
pub struct Sampled {
    pub points: Vec<Point>,
    pub accumulator: Accumulator,
    pub seconds: f64,
}

impl Sampled {
    /// The final image.
    pub fn image(&self) -> Image {
        self.accumulator.image()
    }
}

/// Renders `request` to `budget`, keeping the image at every power of two of the
/// iterations and at the end ([`Point`]).
pub fn sample_curve(scene: &Scene, request: &RenderRequest, budget: Budget) -> Result<Sampled> {
    let start = Instant::now();
    let mut points = Vec::new();
    let mut accumulator: Option<Accumulator> = None;
    let mut target = 1u64;
    loop {
        let control = Control::new();
        let stop = control.clone();
        let limit = match budget {
            Budget::Iterations(n) => target.min(n),
            Budget::Time(_) => target,
        };
        // A time budget ends the range in progress once the time is spent.
        let mut progress = |_: &Progress| {
            if let Budget::Time(t) = budget {
                if start.elapsed().as_secs_f64() >= t {
                    stop.request_stop();
                }
            }
        };
        let mut range = request.clone().with_budget(Budget::Iterations(limit));
        range.accumulator = accumulator.take();
        let hooks = Hooks {
            control,
            progress: Some(&mut progress),
            observer: &NoObserver,
        };
        let r = range.run(scene, hooks)?;
        let seconds = start.elapsed().as_secs_f64();
        points.push(Point {
            seconds,
            image: r.image,
        });
        let done = r.interrupted
            || match budget {
                Budget::Iterations(n) => r.iterations >= n,
                Budget::Time(t) => seconds >= t,
            };
        accumulator = Some(r.accumulator);
        if done {
            break;
        }
        target = target.saturating_mul(2);
    }
    let accumulator = accumulator.ok_or_else(|| Error::usage("compare: nothing was rendered"))?;
    Ok(Sampled {
        points,
        accumulator,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// One algorithm's curve of (seconds, relMSE) against a reference (points with a relMSE of
/// 0, the reference itself, are left out: a log scale cannot show them).
pub fn rel_mse_curve(s: &Sampled, reference: &Image) -> Result<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    for p in &s.points {
        let e = rel_mse(&p.image, reference)?;
        if e > 0.0 && e.is_finite() {
            out.push((p.seconds.max(1e-6), e));
        }
    }
    Ok(out)
}

/// Colours of the curves, in order (Tableau's ten).
const COLOURS: [(u8, u8, u8); 7] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
];

/// A log-log SVG plot of relMSE against seconds, one named curve each.
pub fn plot_svg(title: &str, curves: &[(String, Vec<(f64, f64)>)]) -> Result<String> {
    use plotters::prelude::*;
    let all: Vec<(f64, f64)> = curves.iter().flat_map(|(_, c)| c.iter().copied()).collect();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in &all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if all.is_empty() {
        (x0, x1, y0, y1) = (0.1, 10.0, 1e-3, 1.0);
    }
    let (x0, x1, y0, y1) = (x0 / 1.5, x1 * 1.5, y0 / 1.5, y1 * 1.5);
    let failed = |e: &dyn std::fmt::Debug| Error::usage(format!("cannot draw the plot: {e:?}"));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| failed(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| failed(&e))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("relMSE")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(|e| failed(&e))?;
        for (i, (name, points)) in curves.iter().enumerate() {
            let (r, g, b) = COLOURS[i % COLOURS.len()];
            let colour = RGBColor(r, g, b);
            chart
                .draw_series(LineSeries::new(
                    points.iter().copied(),
                    colour.stroke_width(2),
                ))
                .map_err(|e| failed(&e))?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| failed(&e))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| failed(&e))?;
        root.present().map_err(|e| failed(&e))?;
    }
    Ok(svg)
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

/// Where the reference of a page comes from.
pub enum ReferenceSource {
    File(PathBuf),
    /// The most converged image of the run: this algorithm's.
    MostConverged(Algorithm),
}

/// The most converged run (lowest mean relative standard error; the most iterations when
/// none can be estimated).
pub fn most_converged(runs: &[(Algorithm, Sampled)]) -> Option<usize> {
    let key = |s: &Sampled| {
        weld::aov::mean_relative_standard_error(&s.accumulator).unwrap_or(f64::INFINITY)
    };
    (0..runs.len()).min_by(|&a, &b| {
        key(&runs[a].1).total_cmp(&key(&runs[b].1)).then(
            runs[b]
                .1
                .accumulator
                .iterations()
                .cmp(&runs[a].1.accumulator.iterations()),
        )
    })
}

/// Writes `text` to `path` through a temporary file (no half-written page).
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    weld::image_io::write_file_atomic(path, text.as_bytes())
}

/// A script that records on the page whether every image loaded and any script error
/// (`data-images`, `data-errors` on the body), for checks in a headless browser.
pub const LOAD_CHECK_SCRIPT: &str = "<script>\nvar weldErrors=[];window.addEventListener('error',function(e){weldErrors.push(String(e.message||e));});\nwindow.addEventListener('load',function(){var bad=[];document.querySelectorAll('img').forEach(function(i){if(!(i.complete&&i.naturalWidth>0)){bad.push(i.getAttribute('src'));}});document.body.setAttribute('data-images',bad.length?'missing '+bad.join(' '):'all loaded');document.body.setAttribute('data-errors',weldErrors.length?weldErrors.join('; '):'none');});\n</script>\n";

/// Parses `-a pt,bpt,vcm`.
fn parse_algorithms(list: &str) -> Result<Vec<Algorithm>> {
    let mut out = Vec::new();
    for name in list.split(',').map(str::trim) {
        let a = Algorithm::parse(name)?;
        if out.contains(&a) {
            return Err(Error::usage(format!(
                "-a: '{}' is given twice",
                quote(name)
            )));
        }
        out.push(a);
    }
    Ok(out)
}

pub fn run(a: &CompareArgs) -> Result<()> {
    let algorithms = parse_algorithms(a.algorithms.as_deref().unwrap_or("pt,bpt,vcm"))?;
    let seconds = match &a.time {
        Some(t) => parse_float("-t", t, 0.0, 1e9, true)?,
        None => 10.0,
    };
    let dir = a.output.clone().unwrap_or_else(|| PathBuf::from("compare"));
    if dir.exists() && !dir.is_dir() {
        return Err(Error::io(&dir, "-o: not a directory"));
    }
    let base = RenderArgs {
        scene: a.scene.clone(),
        resolution: a.resolution.clone(),
        threads: a.threads.clone(),
        ..RenderArgs::default()
    };
    let jobs = algorithms
        .iter()
        .map(|alg| {
            RenderArgs {
                algorithm: Some(alg.name().to_string()),
                ..base.clone()
            }
            .options()
            .and_then(|o| RenderRequest::new(&o))
        })
        .collect::<Result<Vec<_>>>()?;
    let first = &jobs[0];
    let scene = first.load_scene()?;
    let reference_file = match &a.reference {
        Some(p) => {
            let img = read_image(p)?;
            if (img.width, img.height)
                != (first.camera.width as usize, first.camera.height as usize)
            {
                return Err(Error::image(
                    p,
                    format!(
                        "the reference is {}x{}, the renders {}x{}",
                        img.width, img.height, first.camera.width, first.camera.height
                    ),
                ));
            }
            Some(img)
        }
        None => None,
    };
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut runs = Vec::new();
    for job in &jobs {
        let s = sample_curve(&scene, job, Budget::Time(seconds))?;
        eprintln!(
            "{}: {} in {:.2} s",
            job.algorithm.name(),
            crate::cli::count(s.accumulator.iterations(), "iteration"),
            s.seconds
        );
        runs.push((job.algorithm, s));
    }
    let (reference, source) = match reference_file {
        Some(img) => (
            img,
            ReferenceSource::File(a.reference.clone().unwrap_or_default()),
        ),
        None => {
            let i = most_converged(&runs).ok_or_else(|| Error::usage("-a: no algorithm"))?;
            eprintln!(
                "compare: no --reference: the reference is the most converged image of the run ({}); errors are relative to it",
                runs[i].0.name()
            );
            (runs[i].1.image(), ReferenceSource::MostConverged(runs[i].0))
        }
    };
    let title = format!(
        "{} {}x{}, {seconds} s each",
        scene.name, scene.camera.width, scene.camera.height
    );
    let index = write_page(&dir, &title, &runs, &reference, &source)?;
    eprintln!("comparison written to {}", index.display());
    Ok(())
}

/// Writes the images, error maps, plot and `index.html` of a comparison into `dir`;
/// returns the page's path.
pub fn write_page(
    dir: &Path,
    title: &str,
    runs: &[(Algorithm, Sampled)],
    reference: &Image,
    source: &ReferenceSource,
) -> Result<PathBuf> {
    let mut curves = Vec::new();
    let mut rows = String::new();
    for (alg, s) in runs {
        let name = alg.name();
        let image = s.image();
        write_image(&dir.join(format!("{name}.png")), &image)?;
        write_image(
            &dir.join(format!("{name}-error.png")),
            &error_map(&image, reference),
        )?;
        let e = rel_mse(&image, reference)?;
        let mrse = weld::aov::mean_relative_standard_error(&s.accumulator)
            .map(|v| format!("{:.2} %", 100.0 * v))
            .unwrap_or_else(|| "n/a".into());
        let _ = writeln!(
            rows,
            "<tr><th>{name}<br><span class=\"meta\">{}</span></th>\
<td><img src=\"{name}.png\" alt=\"{name}\"></td><td><img src=\"{name}-error.png\" alt=\"{name} error\"></td>\
<td class=\"meta\">{}<br>{:.2} s<br>relMSE {e:.3e}<br>mean rel. std. error {mrse}</td></tr>",
            alg.description(),
            crate::cli::count(s.accumulator.iterations(), "iteration"),
            s.seconds,
        );
        curves.push((name.to_string(), rel_mse_curve(s, reference)?));
    }
    write_image(&dir.join("reference.png"), reference)?;
    write_text(&dir.join("relmse.svg"), &plot_svg(title, &curves)?)?;
    let note = match source {
        ReferenceSource::File(p) => format!("Reference: {}.", html_escape(&p.display().to_string())),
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
        html_escape(title)
    );
    let index = dir.join("index.html");
    write_text(&index, &html)?;
    Ok(index)
}

/// `s` with HTML's special characters escaped.
pub fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plot_is_svg_with_every_curve() {
        let svg = plot_svg(
            "t",
            &[
                ("pt".into(), vec![(0.1, 1.0), (0.2, 0.5), (0.4, 0.25)]),
                ("vcm".into(), vec![(0.1, 0.3), (0.4, 0.1)]),
            ],
        )
        .unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        let texts: Vec<&str> = doc
            .descendants()
            .filter_map(|n| n.text())
            .map(str::trim)
            .collect();
        assert!(
            texts.contains(&"pt") && texts.contains(&"vcm"),
            "legend: {texts:?}"
        );
        // An empty plot still draws.
        roxmltree::Document::parse(&plot_svg("t", &[]).unwrap()).unwrap();
    }

    #[test]
    fn the_false_colour_ramp_runs_from_black_to_yellow() {
        assert!(false_colour(0.0).max_element() < 0.01);
        let top = false_colour(1.0);
        assert!(top.x > 0.9 && top.y > 0.9 && top.z < 0.5);
        assert_eq!(false_colour(2.0), top);
    }
}
