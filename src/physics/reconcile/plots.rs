//! Before/after plots of a reconciliation as SVG strings (plotters' SVG backend, no fonts or files needed): frequency
//! per mode across the records, the relative frequency error with the measurement's ±σ, FRF overlays and damping
//! against amplitude. Pure functions of the numbers; the CLI writes the strings to files, the service stores them
//! in the result document.

use plotters::prelude::*;

/// One measured mode of one record, with the two models' predictions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyPoint {
    pub x: f64,
    /// 1-based model mode (baseline matching): points of one mode are connected.
    pub model_mode: usize,
    pub measured_hz: f64,
    pub sigma_hz: f64,
    pub baseline_hz: f64,
    pub after_hz: f64,
}

/// Measured and modelled |receptance| of one record.
#[derive(Debug, Clone, PartialEq)]
pub struct FrfOverlay {
    pub record: String,
    pub frequency_hz: Vec<f64>,
    pub measured: Vec<f64>,
    pub baseline: Vec<f64>,
    pub after: Vec<f64>,
}

/// ζ of one decay window against the mode's displacement amplitude at the sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct DampingPoint {
    pub record: String,
    pub displacement_m: f64,
    pub measured: f64,
    pub sigma: f64,
    pub baseline: f64,
    pub after: f64,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("plot: {e:?}")
}

fn span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        v.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !lo.is_finite() || !hi.is_finite() {
        (0.0, 1.0)
    } else if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5 * lo.abs().max(1.0), hi + 0.5 * hi.abs().max(1.0))
    }
}

fn modes_of(points: &[FrequencyPoint]) -> Vec<usize> {
    let mut m: Vec<usize> = points.iter().map(|p| p.model_mode).collect();
    m.sort_unstable();
    m.dedup();
    m
}

/// Frequency of every measured mode across the records: measured ± σ, baseline (thin) and after (thick).
pub fn frequencies(points: &[FrequencyPoint], x_label: &str, after_label: &str) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (x0, x1) = span(points.iter().map(|p| p.x));
        let pad = 0.05 * (x1 - x0).max(1e-9);
        let (y0, y1) =
            span(points.iter().flat_map(|p| [p.measured_hz, p.baseline_hz, p.after_hz]).filter(|v| *v > 0.0));
        let mut chart = ChartBuilder::on(&root)
            .caption("Frequencies: measured ± u, calibrated baseline, after", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((x0 - pad)..(x1 + pad), ((0.8 * y0)..(1.25 * y1)).log_scale())
            .map_err(err)?;
        chart.configure_mesh().x_desc(x_label).y_desc("frequency [Hz]").draw().map_err(err)?;
        for (k, m) in modes_of(points).into_iter().enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            let mut pts: Vec<&FrequencyPoint> = points.iter().filter(|p| p.model_mode == m).collect();
            pts.sort_by(|a, b| a.x.total_cmp(&b.x));
            chart
                .draw_series(LineSeries::new(pts.iter().map(|p| (p.x, p.baseline_hz)), c.mix(0.5).stroke_width(1)))
                .map_err(err)?
                .label(format!("mode {m}: baseline"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.mix(0.5).stroke_width(1)));
            chart
                .draw_series(LineSeries::new(pts.iter().map(|p| (p.x, p.after_hz)), c.stroke_width(3)))
                .map_err(err)?
                .label(format!("mode {m}: {after_label}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3)));
            chart
                .draw_series(pts.iter().map(|p| {
                    PathElement::new(
                        vec![(p.x, p.measured_hz - p.sigma_hz), (p.x, p.measured_hz + p.sigma_hz)],
                        BLACK.stroke_width(2),
                    )
                }))
                .map_err(err)?;
            chart.draw_series(pts.iter().map(|p| Circle::new((p.x, p.measured_hz), 4, BLACK.filled()))).map_err(err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Relative frequency error (model/measured − 1) in %, before (×) and after (●), with the measurement's ±σ.
pub fn frequency_errors(points: &[FrequencyPoint], x_label: &str, after_label: &str) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let e = |m: f64, p: f64| 100.0 * (m / p - 1.0);
        let (x0, x1) = span(points.iter().map(|p| p.x));
        let pad = 0.05 * (x1 - x0).max(1e-9);
        let (y0, y1) = span(points.iter().flat_map(|p| {
            let s = 100.0 * p.sigma_hz / p.measured_hz;
            [e(p.baseline_hz, p.measured_hz), e(p.after_hz, p.measured_hz), s, -s]
        }));
        let ypad = 0.1 * (y1 - y0).max(1e-6);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Frequency error of the model: baseline (×) and after (●); bars: measurement ± u",
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((x0 - pad)..(x1 + pad), (y0 - ypad)..(y1 + ypad))
            .map_err(err)?;
        chart.configure_mesh().x_desc(x_label).y_desc("model / measured − 1 [%]").draw().map_err(err)?;
        chart.draw_series(LineSeries::new([(x0 - pad, 0.0), (x1 + pad, 0.0)], BLACK.mix(0.4))).map_err(err)?;
        for (k, m) in modes_of(points).into_iter().enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            let mut pts: Vec<&FrequencyPoint> = points.iter().filter(|p| p.model_mode == m).collect();
            pts.sort_by(|a, b| a.x.total_cmp(&b.x));
            chart
                .draw_series(pts.iter().map(|p| {
                    let s = 100.0 * p.sigma_hz / p.measured_hz;
                    PathElement::new(vec![(p.x, -s), (p.x, s)], c.mix(0.6).stroke_width(6))
                }))
                .map_err(err)?;
            chart
                .draw_series(
                    pts.iter().map(|p| Cross::new((p.x, e(p.baseline_hz, p.measured_hz)), 5, c.stroke_width(2))),
                )
                .map_err(err)?
                .label(format!("mode {m}: baseline"))
                .legend(move |(x, y)| Cross::new((x + 8, y), 5, c.stroke_width(2)));
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|p| (p.x, e(p.after_hz, p.measured_hz))),
                    c.stroke_width(2),
                ))
                .map_err(err)?;
            chart
                .draw_series(pts.iter().map(|p| Circle::new((p.x, e(p.after_hz, p.measured_hz)), 4, c.filled())))
                .map_err(err)?
                .label(format!("mode {m}: {after_label}"))
                .legend(move |(x, y)| Circle::new((x + 8, y), 4, c.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Measured |H| (black) against the baseline (red) and the chosen model (blue).
pub fn frf(o: &FrfOverlay, after_label: &str) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (x0, x1) = span(o.frequency_hz.iter().copied());
        let (y0, y1) = span(o.measured.iter().chain(&o.baseline).chain(&o.after).copied().filter(|v| *v > 0.0));
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("FRF at the sensor, {}", o.record), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, ((0.5 * y0)..(2.0 * y1)).log_scale())
            .map_err(err)?;
        chart.configure_mesh().x_desc("frequency [Hz]").y_desc("|receptance| [m/N]").draw().map_err(err)?;
        let series = [
            (&o.measured, BLACK, "measured".to_string(), 2),
            (&o.baseline, PALETTE[1], "baseline".to_string(), 1),
            (&o.after, PALETTE[0], after_label.to_string(), 2),
        ];
        for (vals, c, label, w) in series {
            let pts: Vec<(f64, f64)> =
                o.frequency_hz.iter().zip(vals.iter()).filter(|(_, v)| **v > 0.0).map(|(f, v)| (*f, *v)).collect();
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(w)))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(w)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// ζ per decay window against amplitude: measured ± u, baseline (constant) and after, per record.
pub fn damping(points: &[DampingPoint], after_label: &str) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let um = |p: &DampingPoint| 1e6 * p.displacement_m;
        let (x0, x1) = span(points.iter().map(um));
        let (y0, y1) =
            span(points.iter().flat_map(|p| [p.measured - p.sigma, p.measured + p.sigma, p.baseline, p.after]));
        let ypad = 0.1 * (y1 - y0).max(1e-9);
        let xpad = 0.05 * (x1 - x0).max(1e-12);
        let mut chart = ChartBuilder::on(&root)
            .caption("Mode 1 damping over the decay: measured windows, baseline, after", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d((x0 - xpad).max(0.0)..(x1 + xpad), (y0 - ypad)..(y1 + ypad))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("displacement amplitude at the sensor [µm]")
            .y_desc("damping ratio ζ [–]")
            .draw()
            .map_err(err)?;
        let mut recs: Vec<&str> = points.iter().map(|p| p.record.as_str()).collect();
        recs.dedup();
        for (k, r) in recs.iter().enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            let mut pts: Vec<&DampingPoint> = points.iter().filter(|p| p.record == *r).collect();
            pts.sort_by(|a, b| a.displacement_m.total_cmp(&b.displacement_m));
            chart
                .draw_series(pts.iter().map(|p| {
                    PathElement::new(vec![(um(p), p.measured - p.sigma), (um(p), p.measured + p.sigma)], c.mix(0.6))
                }))
                .map_err(err)?;
            chart
                .draw_series(pts.iter().map(|p| Circle::new((um(p), p.measured), 3, c.filled())))
                .map_err(err)?
                .label(r.to_string())
                .legend(move |(x, y)| Circle::new((x + 8, y), 3, c.filled()));
            chart.draw_series(LineSeries::new(pts.iter().map(|p| (um(p), p.baseline)), c.mix(0.4))).map_err(err)?;
            chart.draw_series(LineSeries::new(pts.iter().map(|p| (um(p), p.after)), c.stroke_width(2))).map_err(err)?;
        }
        let _ = after_label;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}
