//! Plots of a recording analysis, per recording k (1-based in the names): its spectrum or H1 with the identified
//! modes, the coherence of H1, and per mode with an amplitude-dependence test the decay of the windowed amplitude
//! with its exponential fit and the damping against amplitude with its regression line.

use super::chart::{Mark, Marker, RefLine, Series, XyChart, color, tick};
use super::{PlotSpec, RenderError};
use crate::documents::recordings::{RecordedModeDoc, RecordingAnalysisResultDoc, RecordingResultDoc};
use plotters::style::RGBColor;

/// A recording's name in a title: its file name, or an upload's short id (the full hash would not fit).
fn short(file: &str) -> String {
    match file.strip_prefix("upload:") {
        Some(id) => format!("upload {}…", id.chars().take(10).collect::<String>()),
        None => file.rsplit(['/', '\\']).next().unwrap_or(file).to_owned(),
    }
}

pub(super) fn specs(r: &RecordingAnalysisResultDoc) -> Vec<PlotSpec<'_>> {
    let mut v = Vec::new();
    for (i, rec) in r.recordings.iter().enumerate() {
        let k = i + 1;
        let name = short(&rec.file);
        let h1 = rec.plot.coherence.is_some();
        v.push(PlotSpec {
            name: format!("spectrum_{k}"),
            title: format!("{} of {name}", if h1 { "H1" } else { "Spectrum" }),
            draw: Box::new(move || spectrum(rec)),
        });
        if h1 {
            v.push(PlotSpec {
                name: format!("coherence_{k}"),
                title: format!("Coherence of {name}"),
                draw: Box::new(move || coherence(rec)),
            });
        }
        for (j, m) in rec.modes.iter().enumerate() {
            if m.amplitude_dependence.as_ref().is_some_and(|a| !a.windows.is_empty()) {
                let mode = j + 1;
                v.push(PlotSpec {
                    name: format!("decay_{k}_{mode}"),
                    title: format!("Decay of mode {mode} ({:.1} Hz) in {name}", m.frequency_hz.value),
                    draw: Box::new(move || decay(rec, m, mode)),
                });
                v.push(PlotSpec {
                    name: format!("damping_amplitude_{k}_{mode}"),
                    title: format!("Damping against amplitude, mode {mode} in {name}"),
                    draw: Box::new(move || damping_amplitude(rec, m, mode)),
                });
            }
        }
    }
    v
}

fn mode_lines(rec: &RecordingResultDoc) -> Vec<RefLine> {
    rec.modes
        .iter()
        .enumerate()
        .map(|(j, m)| {
            let z =
                m.damping.parametric.as_ref().or(m.damping.log_decrement.as_ref()).or(m.damping.half_power.as_ref());
            RefLine {
                at: m.frequency_hz.value,
                vertical: true,
                label: match z {
                    Some(z) => {
                        format!("mode {}: {:.1} Hz, ζ {:.2} %", j + 1, m.frequency_hz.value, 100.0 * z.damping_ratio)
                    }
                    None => format!("mode {}: {:.1} Hz", j + 1, m.frequency_hz.value),
                },
                color: color(j + 1),
            }
        })
        .collect()
}

fn spectrum(rec: &RecordingResultDoc) -> Result<String, RenderError> {
    let p = &rec.plot;
    let pts = p.frequency_hz.iter().zip(&p.magnitude).map(|(f, m)| (*f, *m)).collect();
    let what = if p.coherence.is_some() { "|H1|" } else { "amplitude" };
    XyChart {
        title: format!("{} of {} ({}, {} hit(s))", what, short(&rec.file), rec.kind, rec.hits),
        x_label: "frequency [Hz]".into(),
        y_label: format!("{what} [{}]", p.magnitude_unit),
        y_log: true,
        series: vec![Series { label: String::new(), points: pts, mark: Mark::Line(1), color: color(0) }],
        lines: mode_lines(rec),
        ..XyChart::default()
    }
    .svg()
}

fn coherence(rec: &RecordingResultDoc) -> Result<String, RenderError> {
    let p = &rec.plot;
    let c = p.coherence.as_ref().ok_or(RenderError::NoData)?;
    let pts = p.frequency_hz.iter().zip(c).map(|(f, g)| (*f, *g)).collect();
    let mut lines = mode_lines(rec);
    lines.push(RefLine { at: 1.0, vertical: false, label: String::new(), color: RGBColor(160, 160, 160) });
    XyChart {
        title: format!("Coherence γ² of {} (low γ²: noise or non-linearity)", short(&rec.file)),
        y_range: Some((0.0, 1.25)),
        x_label: "frequency [Hz]".into(),
        y_label: "coherence γ² [–]".into(),
        series: vec![Series { label: String::new(), points: pts, mark: Mark::Line(1), color: color(2) }],
        lines,
        ..XyChart::default()
    }
    .svg()
}

/// Window amplitudes against the window's mid time, with the least-squares line of ln A on t: A₀·exp(−ζωt), whose
/// ζ is this fit's (the analysis's own ζ per method is in the result).
fn decay(rec: &RecordingResultDoc, m: &RecordedModeDoc, mode: usize) -> Result<String, RenderError> {
    let a = m.amplitude_dependence.as_ref().ok_or(RenderError::NoData)?;
    let pts: Vec<(f64, f64)> = a
        .windows
        .iter()
        .filter(|w| w.mean_amplitude > 0.0)
        .map(|w| (0.5 * (w.start_s + w.end_s), w.mean_amplitude))
        .collect();
    if pts.len() < 2 {
        return Err(RenderError::NoData);
    }
    let n = pts.len() as f64;
    let (mt, ml) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1.ln()).sum::<f64>() / n);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1.ln() - ml)).sum();
    let rate = if sxx > 0.0 { -sxy / sxx } else { 0.0 };
    let omega = std::f64::consts::TAU * m.frequency_hz.value;
    let (t0, t1) = (a.windows[0].start_s, a.windows[a.windows.len() - 1].end_s);
    let fit = [t0, t1].iter().map(|t| (*t, (ml - rate * (t - mt)).exp())).collect();
    XyChart {
        title: format!("Decay of mode {mode} ({:.1} Hz) in {}", m.frequency_hz.value, short(&rec.file)),
        x_label: "time t [s]".into(),
        y_label: format!("window amplitude [{}]", a.amplitude_unit),
        y_log: true,
        series: vec![
            Series::points("windows", pts, color(0)),
            Series::line(format!("fit A₀·exp(−ζωt), ζ = {:.3} %", 100.0 * rate / omega), fit, color(1)),
        ],
        ..XyChart::default()
    }
    .svg()
}

fn damping_amplitude(rec: &RecordingResultDoc, m: &RecordedModeDoc, mode: usize) -> Result<String, RenderError> {
    let a = m.amplitude_dependence.as_ref().ok_or(RenderError::NoData)?;
    let pts: Vec<(f64, f64)> = a.windows.iter().map(|w| (w.mean_amplitude, 100.0 * w.damping_ratio)).collect();
    let (lo, hi) = pts.iter().fold((f64::INFINITY, 0f64), |(l, h), p| (l.min(p.0), h.max(p.0)));
    let lo = lo.min(0.0);
    let line = [lo, hi].iter().map(|x| (*x, 100.0 * (a.damping_at_zero_amplitude + a.slope_per_unit * x))).collect();
    XyChart {
        title: format!(
            "Mode {mode} of {}: slope {} per {} (p = {}, {})",
            short(&rec.file),
            tick(a.slope_per_unit),
            a.amplitude_unit,
            tick(a.p_value),
            if a.significant { "significant" } else { "not significant" }
        ),
        x_label: format!("mean window amplitude [{}]", a.amplitude_unit),
        y_label: "damping ratio ζ [%]".into(),
        series: vec![
            Series::points("windows", pts, color(0)),
            Series::line(format!("ζ₀ + slope·A, ζ₀ = {:.3} %", 100.0 * a.damping_at_zero_amplitude), line, color(1)),
        ],
        markers: Vec::<Marker>::new(),
        ..XyChart::default()
    }
    .svg()
}
