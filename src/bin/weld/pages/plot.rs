//! The log-log plot of relMSE against time that `weld compare` and `weld report` show,
//! as SVG.

use weld::error::{Error, Result};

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
}
