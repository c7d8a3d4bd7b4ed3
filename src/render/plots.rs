//! The plots of every result kind, drawn from the result document (so the service can draw any stored result, and
//! the CLI the one it just computed). Each kind lists its plots by name and title; a plot is drawn only when asked.
//! Axes are in the units people read off a plot (µm, mm, Hz, rpm); the documents stay SI.

use super::band_plot::band_series;
use super::chart::{Heatmap, Mark, Marker, RefLine, Region, Series, XyChart, color, tick};
use super::recordings;
use super::{Draw, PlotEntry, PlotSpec, RenderError};
use crate::documents::JobResultDoc;
use crate::documents::cutting::{CuttingResultDoc, CuttingScanResultDoc};
use crate::documents::forced_result::{ForcedResponseResultDoc, FrfSweepResultDoc};
use crate::documents::map::{MapParameterDoc, ParametricMapResultDoc};
use crate::documents::modal::ModalResultDoc;
use crate::documents::overhang::OverhangLimitResultDoc;
use crate::documents::stability::{SafeDepthResultDoc, StabilityResultDoc};
use plotters::style::RGBColor;

const UM: f64 = 1e6;
const MM: f64 = 1e3;

fn spec<'a>(name: impl Into<String>, title: impl Into<String>, draw: Draw<'a>) -> PlotSpec<'a> {
    PlotSpec { name: name.into(), title: title.into(), draw }
}

/// Every plot a result has, in a stable order.
pub(super) fn specs(doc: &JobResultDoc) -> Vec<PlotSpec<'_>> {
    match doc {
        JobResultDoc::Modal(m) => modal(m),
        JobResultDoc::ForcedResponse(f) => forced(f),
        JobResultDoc::FrfSweep(s) => sweep(s),
        JobResultDoc::ParametricMap(m) => map(m),
        JobResultDoc::Stability(s) => stability(s),
        JobResultDoc::Cutting(c) => cutting(c),
        JobResultDoc::OverhangLimit(o) => {
            vec![spec("margins", "Stability margin per overhang: linear and simulated", Box::new(move || margins(o)))]
        }
        JobResultDoc::CuttingScan(c) => {
            vec![spec("stability_map", "Simulated stability over the linear lobes", Box::new(move || scan_map(c)))]
        }
        JobResultDoc::RecordingAnalysis(r) => recordings::specs(r),
        JobResultDoc::Reconcile(r) => r
            .plots
            .iter()
            .map(|(name, svg)| spec(name.clone(), reconcile_title(name), Box::new(move || Ok(svg.clone()))))
            .collect(),
    }
}

pub(super) fn entries(doc: &JobResultDoc) -> Vec<PlotEntry> {
    specs(doc).into_iter().map(|s| PlotEntry { name: s.name, title: s.title }).collect()
}

fn reconcile_title(name: &str) -> String {
    match name {
        "frequencies" => "Frequencies: measured, baseline and reconciled".into(),
        "frequency_errors" => "Frequency error of the model, before and after".into(),
        "frf" => "FRF overlays: measured, baseline and reconciled".into(),
        "damping" => "Damping against amplitude".into(),
        other => other.replace('_', " "),
    }
}

// ---------------------------------------------------------------------------------------------------------- modal

fn modal(m: &ModalResultDoc) -> Vec<PlotSpec<'_>> {
    let mut v = vec![spec("mode_shapes", "Mass-normalised mode shapes", Box::new(move || mode_shapes(m)))];
    if m.frf.is_some() {
        v.push(spec("receptance", "Receptance FRF |G| and phase", Box::new(move || receptance(m))));
    }
    v
}

fn mode_shapes(m: &ModalResultDoc) -> Result<String, RenderError> {
    let series = m
        .modes
        .iter()
        .enumerate()
        .map(|(k, mode)| {
            let pts = mode.shape.z_m.iter().zip(&mode.shape.phi).map(|(z, p)| (z * MM, *p)).collect();
            Series::line(format!("mode {}: {:.1} Hz", mode.number, mode.frequency_hz), pts, color(k))
        })
        .collect();
    XyChart {
        title: format!("Mode shapes (clamp {:.0} mm at the back end, tip at the right)", m.clamp_length_m * MM),
        x_label: "axial position from the back end z [mm]".into(),
        y_label: "mass-normalised deflection Φ [1/√kg]".into(),
        series,
        lines: vec![RefLine {
            at: m.clamp_length_m * MM,
            vertical: true,
            label: "clamp mouth".into(),
            color: RGBColor(90, 90, 90),
        }],
        ..XyChart::default()
    }
    .svg()
}

fn receptance(m: &ModalResultDoc) -> Result<String, RenderError> {
    let frf = m.frf.as_ref().ok_or(RenderError::NoData)?;
    let mag: Vec<(f64, f64)> = frf
        .frequency_hz
        .iter()
        .zip(frf.real_m_n.iter().zip(&frf.imag_m_n))
        .map(|(f, (r, i))| (*f, r.hypot(*i)))
        .collect();
    let markers = m
        .modes
        .iter()
        .filter(|mode| frf.frequency_hz.first().is_some_and(|f0| mode.frequency_hz >= *f0))
        .filter(|mode| frf.frequency_hz.last().is_some_and(|f1| mode.frequency_hz <= *f1))
        .map(|mode| RefLine {
            at: mode.frequency_hz,
            vertical: true,
            label: format!("f{} = {:.1} Hz", mode.number, mode.frequency_hz),
            color: RGBColor(120, 120, 120),
        })
        .collect();
    XyChart {
        title: format!(
            "Receptance: response {:.0} mm, force {:.0} mm from the tip",
            frf.output_from_tip_m * MM,
            frf.input_from_tip_m * MM
        ),
        x_label: "frequency [Hz]".into(),
        y_label: "receptance |G| [m/N]".into(),
        y_log: true,
        series: vec![Series::line("|G|", mag, color(0))],
        lines: markers,
        ..XyChart::default()
    }
    .svg()
}

// ----------------------------------------------------------------------------------------------- forced response

fn forced(f: &ForcedResponseResultDoc) -> Vec<PlotSpec<'_>> {
    let mut v = vec![
        spec("tip_orbit", "Tip orbit (Y against X)", Box::new(move || tip_orbit(f))),
        spec("time_series", "Tip displacement against time", Box::new(move || time_series(f))),
    ];
    if !f.balls.is_empty() {
        v.push(spec("ball_trajectories", "Ball trajectories in the cavity", Box::new(move || ball_paths(f))));
        v.push(spec("ball_classes", "Ball trajectory classes (thesis Table 8)", Box::new(move || ball_classes(f))));
    }
    v
}

fn tip_orbit(f: &ForcedResponseResultDoc) -> Result<String, RenderError> {
    let ts = &f.time_series;
    let pts = ts.tip_x_m.iter().zip(&ts.tip_y_m).map(|(x, y)| (x * UM, y * UM)).collect();
    XyChart {
        title: format!("Tip orbit, RMS X {:.2} µm, Y {:.2} µm", f.rms_x_m.mean * UM, f.rms_y_m.mean * UM),
        x_label: "tip displacement X [µm]".into(),
        y_label: "tip displacement Y [µm]".into(),
        equal_aspect: true,
        series: vec![Series { label: String::new(), points: pts, mark: Mark::Line(1), color: color(0) }],
        ..XyChart::default()
    }
    .svg()
}

fn time_series(f: &ForcedResponseResultDoc) -> Result<String, RenderError> {
    let ts = &f.time_series;
    let x = ts.t_s.iter().zip(&ts.tip_x_m).map(|(t, v)| (*t, v * UM)).collect();
    let y = ts.t_s.iter().zip(&ts.tip_y_m).map(|(t, v)| (*t, v * UM)).collect();
    let title = match f.excitation_frequency_hz {
        Some(hz) => format!("Tip displacement, excitation {hz:.1} Hz ({} impacts in all)", f.solver.contacts),
        None => format!("Tip displacement ({} impacts in all)", f.solver.contacts),
    };
    XyChart {
        title,
        x_label: "time t [s]".into(),
        y_label: "tip displacement [µm]".into(),
        series: vec![
            Series { label: "X".into(), points: x, mark: Mark::Line(1), color: color(0) },
            Series { label: "Y".into(), points: y, mark: Mark::Line(1), color: color(1) },
        ],
        ..XyChart::default()
    }
    .svg()
}

fn ball_paths(f: &ForcedResponseResultDoc) -> Result<String, RenderError> {
    let mut series: Vec<Series> = f
        .balls
        .iter()
        .enumerate()
        .map(|(k, b)| Series {
            label: format!("ball {} at {:.0} mm, class {}", k + 1, b.position_from_tip_m * MM, b.trajectory_class),
            points: b.trajectory_x_m.iter().zip(&b.trajectory_y_m).map(|(x, y)| (x * UM, y * UM)).collect(),
            mark: Mark::Line(1),
            color: color(k),
        })
        .collect();
    if let Some(r) = f.model.radial_free_travel_m {
        let circle = (0..=180)
            .map(|i| {
                let a = i as f64 / 180.0 * std::f64::consts::TAU;
                (r * UM * a.cos(), r * UM * a.sin())
            })
            .collect();
        series.push(Series { label: "free travel".into(), points: circle, mark: Mark::Line(2), color: BLACK_RGB });
    }
    XyChart {
        title: "Ball centres relative to the cavity axis".into(),
        x_label: "ball offset X [µm]".into(),
        y_label: "ball offset Y [µm]".into(),
        equal_aspect: true,
        series,
        ..XyChart::default()
    }
    .svg()
}

const BLACK_RGB: RGBColor = RGBColor(0, 0, 0);

fn ball_classes(f: &ForcedResponseResultDoc) -> Result<String, RenderError> {
    let pts = f.balls.iter().map(|b| (b.position_from_tip_m * MM, f64::from(b.trajectory_class))).collect();
    let markers = f
        .balls
        .iter()
        .map(|b| Marker {
            x: b.position_from_tip_m * MM,
            y: f64::from(b.trajectory_class),
            label: format!("{} imp.", b.impacts_measured),
            color: color(0),
        })
        .collect();
    XyChart {
        title: "Trajectory class per ball: 1 collides continuously … 4 few impacts".into(),
        x_label: "ball position from the tip [mm]".into(),
        y_label: "trajectory class [1–4]".into(),
        series: vec![Series { label: String::new(), points: pts, mark: Mark::Points(6), color: color(0) }],
        markers,
        ..XyChart::default()
    }
    .svg()
}

// ------------------------------------------------------------------------------------------------------- sweep

fn sweep(s: &FrfSweepResultDoc) -> Vec<PlotSpec<'_>> {
    let mut v = vec![spec("frf", "Swept FRF: standard and impact-damper bar", Box::new(move || sweep_frf(s)))];
    if s.ensemble > 1 {
        v.push(spec("ensemble_spread", "Spread of the ensemble", Box::new(move || sweep_spread(s))));
    }
    v
}

/// |G|(r) of an SDOF with damping ζ whose peak sits at r_p (static gain 1): the curve Eq. (52) reads ζ_eq from.
fn sdof_curve(r_peak: f64, zeta: f64, ratios: &[f64]) -> Vec<(f64, f64)> {
    let rn = r_peak / (1.0 - 2.0 * zeta * zeta).max(1e-9).sqrt();
    ratios
        .iter()
        .map(|r| {
            let u = r / rn;
            (*r, 1.0 / ((1.0 - u * u).powi(2) + (2.0 * zeta * u).powi(2)).sqrt())
        })
        .collect()
}

fn dense(ratios: &[f64]) -> Vec<f64> {
    let (a, b) = (ratios.first().copied().unwrap_or(0.9), ratios.last().copied().unwrap_or(1.1));
    (0..=200).map(|i| a + (b - a) * i as f64 / 200.0).collect()
}

fn sweep_frf(s: &FrfSweepResultDoc) -> Result<String, RenderError> {
    let ratios: Vec<f64> = s.points.iter().map(|p| p.frequency_ratio).collect();
    let mut series = Vec::new();
    let with_gain: Vec<_> = s.points.iter().filter_map(|p| p.gain.as_ref().map(|g| (p.frequency_ratio, g))).collect();
    if !with_gain.is_empty() {
        if s.ensemble > 1 {
            series.push(Series {
                label: "ensemble min–max".into(),
                points: with_gain.iter().map(|(r, g)| (*r, g.min)).collect(),
                mark: Mark::Band(with_gain.iter().map(|(_, g)| g.max).collect()),
                color: color(1),
            });
        }
        series.push(Series {
            label: format!("impact damper (mean of up to {})", s.ensemble),
            points: with_gain.iter().map(|(r, g)| (*r, g.mean)).collect(),
            mark: Mark::Line(2),
            color: color(1),
        });
        series.push(Series {
            label: String::new(),
            points: with_gain.iter().map(|(r, g)| (*r, g.mean)).collect(),
            mark: Mark::Points(3),
            color: color(1),
        });
    }
    let standard: Vec<(f64, f64)> =
        s.points.iter().filter_map(|p| p.standard_gain.map(|g| (p.frequency_ratio, g))).collect();
    if !standard.is_empty() {
        series.push(Series { label: "standard bar".into(), points: standard, mark: Mark::Line(2), color: color(0) });
    }
    let mut markers = Vec::new();
    let fit = |p: &crate::documents::forced_result::PeakDoc, c: RGBColor, what: &str, series: &mut Vec<Series>| {
        series.push(Series {
            label: format!("SDOF through the {what} peak, ζ = {:.4}", p.zeta_eq),
            points: sdof_curve(p.frequency_ratio, p.zeta_eq, &dense(&ratios)),
            mark: Mark::Line(1),
            color: RGBColor(c.0 / 2 + 100, c.1 / 2 + 100, c.2 / 2 + 100),
        });
        Marker {
            x: p.frequency_ratio,
            y: p.gain,
            label: format!(
                "{what}: |G| {:.1} at Ω/ω1 {:.4}, ζ_eq {:.2} %",
                p.gain,
                p.frequency_ratio,
                100.0 * p.zeta_eq
            ),
            color: c,
        }
    };
    if let Some(sp) = &s.standard_peak {
        markers.push(fit(sp, color(0), "standard", &mut series));
    }
    if with_gain.is_empty() {
        markers.push(fit(&s.peak, color(0), "standard", &mut series));
    } else {
        markers.push(fit(&s.peak, color(1), "damper", &mut series));
    }
    XyChart {
        title: match s.zeta_ratio {
            Some(r) => format!("Dynamic amplification of the tip, ζ_eq ratio {r:.2}"),
            None => "Dynamic amplification of the tip".into(),
        },
        x_label: "frequency ratio Ω/ω1 [–]".into(),
        y_label: "gain |X|/X_static [–]".into(),
        y_log: true,
        series,
        markers,
        ..XyChart::default()
    }
    .svg()
}

fn sweep_spread(s: &FrfSweepResultDoc) -> Result<String, RenderError> {
    let rel: Vec<(f64, f64)> = s
        .points
        .iter()
        .filter_map(|p| p.gain.as_ref().filter(|g| g.mean > 0.0).map(|g| (p.frequency_ratio, 100.0 * g.std / g.mean)))
        .collect();
    let range: Vec<(f64, f64)> = s
        .points
        .iter()
        .filter_map(|p| {
            p.gain.as_ref().filter(|g| g.mean > 0.0).map(|g| (p.frequency_ratio, 100.0 * (g.max - g.min) / g.mean))
        })
        .collect();
    XyChart {
        title: format!("Ensemble spread of the gain (up to {} members)", s.ensemble),
        x_label: "frequency ratio Ω/ω1 [–]".into(),
        y_label: "spread relative to the mean [%]".into(),
        series: vec![
            Series::line("standard deviation / mean", rel, color(1)),
            Series::line("(max − min) / mean", range, color(3)),
        ],
        ..XyChart::default()
    }
    .svg()
}

// --------------------------------------------------------------------------------------------------------- map

fn axis_label(p: MapParameterDoc) -> &'static str {
    match p {
        MapParameterDoc::GapMultiplier => "clearance × base gap [–]",
        MapParameterDoc::ForceMultiplier => "force × base force [–]",
        MapParameterDoc::Balls => "number of balls [–]",
        MapParameterDoc::OverhangLd => "overhang L/D [–]",
        MapParameterDoc::Restitution => "coefficient of restitution e [–]",
        MapParameterDoc::FrictionCoefficient => "friction coefficient μ [–]",
    }
}

fn map(m: &ParametricMapResultDoc) -> Vec<PlotSpec<'_>> {
    let mut v = Vec::new();
    if m.axes.len() >= 2 {
        v.push(spec("peak_rms", "Peak RMS of the tip over the map", Box::new(move || map_heat(m, false))));
        v.push(spec("zeta_eq", "Equivalent damping ζ_eq over the map", Box::new(move || map_heat(m, true))));
    } else {
        v.push(spec("peak_rms", "Peak RMS and ζ_eq along the axis", Box::new(move || map_line(m))));
    }
    v
}

/// The thesis's best region (smallest RMS between 0.30 and 0.60 mm diametral gap for forces up to ~2.5 N) in the
/// map's multiplier coordinates, when the map spans gap × force and knows its base values.
fn thesis_region(m: &ParametricMapResultDoc) -> Option<Region> {
    let base = m.base.as_ref()?;
    let (a0, a1) = (m.axes.first()?.parameter, m.axes.get(1)?.parameter);
    if a0 != MapParameterDoc::GapMultiplier || a1 != MapParameterDoc::ForceMultiplier || base.force_x_n <= 0.0 {
        return None;
    }
    let g = base.diametral_clearance_m;
    if g <= 0.0 {
        return None;
    }
    let f_lo = m.axes[1].values.first().copied().unwrap_or(0.0);
    Some(((0.30e-3 / g, 0.60e-3 / g), (f_lo, 2.5 / base.force_x_n), "thesis: best gap 0.30–0.60 mm, F ≤ 2.5 N".into()))
}

fn map_heat(m: &ParametricMapResultDoc, zeta: bool) -> Result<String, RenderError> {
    let (ax, ay) = (&m.axes[0], &m.axes[1]);
    let n_rest: usize = m.axes.iter().skip(2).map(|a| a.values.len()).product();
    // with a third axis, show its first value (the sections list the rest)
    let cell = |i: usize, j: usize| &m.cells[(i * ay.values.len() + j) * n_rest];
    let z: Vec<Vec<f64>> = (0..ax.values.len())
        .map(|i| {
            (0..ay.values.len())
                .map(|j| if zeta { 100.0 * cell(i, j).zeta_eq } else { cell(i, j).peak_rms_x_m * UM })
                .collect()
        })
        .collect();
    let best = if zeta { m.best_zeta_cell } else { m.best_rms_cell };
    let mut marks = Vec::new();
    if best % n_rest == 0 {
        let b = best / n_rest;
        let (i, j) = (b / ay.values.len(), b % ay.values.len());
        marks.push((i, j, if zeta { "highest ζ_eq".to_owned() } else { "lowest RMS".to_owned() }));
    }
    let third = m.axes.get(2).map(|a| format!(" at {} = {}", axis_label(a.parameter), tick(a.values[0])));
    Heatmap {
        title: format!(
            "{}{}",
            if zeta { "Equivalent damping ζ_eq" } else { "Peak RMS of the tip X" },
            third.unwrap_or_default()
        ),
        x_label: axis_label(ax.parameter).into(),
        y_label: axis_label(ay.parameter).into(),
        z_label: if zeta { "ζ_eq [%]".into() } else { "peak RMS X [µm]".into() },
        x_values: ax.values.clone(),
        y_values: ay.values.clone(),
        z,
        marks,
        region: thesis_region(m),
    }
    .svg()
}

fn map_line(m: &ParametricMapResultDoc) -> Result<String, RenderError> {
    let a = &m.axes[0];
    let rms = a.values.iter().zip(&m.cells).map(|(v, c)| (*v, c.peak_rms_x_m * UM)).collect();
    let best = &m.cells[m.best_rms_cell];
    XyChart {
        title: "Peak RMS of the tip X along the axis".into(),
        x_label: axis_label(a.parameter).into(),
        y_label: "peak RMS X [µm]".into(),
        series: vec![Series::line("peak RMS X", rms, color(0))],
        markers: vec![Marker {
            x: a.values[m.best_rms_cell],
            y: best.peak_rms_x_m * UM,
            label: format!("lowest: {:.2} µm, ζ_eq {:.2} %", best.peak_rms_x_m * UM, 100.0 * best.zeta_eq),
            color: color(1),
        }],
        ..XyChart::default()
    }
    .svg()
}

// --------------------------------------------------------------------------------------------------- stability

fn stability(s: &StabilityResultDoc) -> Vec<PlotSpec<'_>> {
    vec![
        spec("lobes", "Stability lobes and envelope", Box::new(move || lobes(s))),
        spec("chatter_frequency", "Chatter frequency along the envelope", Box::new(move || chatter(s))),
    ]
}

/// Depths in µm when the whole plot stays below 0.1 mm (a slender bar's limits are tens of µm), else in mm.
fn depth_scale(max_m: f64) -> (f64, &'static str) {
    if max_m < 1e-4 { (UM, "µm") } else { (MM, "mm") }
}

fn depth_text(m: f64) -> String {
    if m < 1e-4 { format!("{:.2} µm", m * UM) } else { format!("{:.3} mm", m * MM) }
}

fn lobes(s: &StabilityResultDoc) -> Result<String, RenderError> {
    let top_m = s.envelope.iter().map(|p| p.depth_m).fold(0.0, f64::max);
    let (k, unit) = depth_scale(1.15 * top_m);
    let mut series: Vec<Series> = s
        .lobes
        .iter()
        .map(|l| Series {
            label: String::new(),
            points: l.points.iter().map(|p| (p.spindle_speed_rpm, p.depth_m * k)).collect(),
            mark: Mark::Line(1),
            color: RGBColor(150, 150, 150),
        })
        .collect();
    if let Some(first) = series.first_mut() {
        first.label = "lobes".into();
    }
    if let Some(b) = &s.band {
        series.extend(band_series(b, k));
    }
    series.push(Series::line(
        "stability limit (envelope)",
        s.envelope.iter().map(|p| (p.spindle_speed_rpm, p.depth_m * k)).collect(),
        color(0),
    ));
    let mut zeta = s.zeta_eq.map(|z| format!(", damper ζ_eq {:.2} %", 100.0 * z)).unwrap_or_default();
    if let Some(b) = &s.band {
        zeta.push_str(&format!(", band of {} draws", b.draws));
    }
    // the lobes rise far above the envelope; show the envelope's range
    XyChart {
        y_range: (top_m > 0.0).then_some((0.0, 1.35 * top_m * k)),
        title: format!("Stability lobes: a_lim,min {}{zeta}", depth_text(s.min_depth_m)),
        x_label: "spindle speed n [rpm]".into(),
        y_label: format!("depth of cut a [{unit}]"),
        series,
        lines: vec![RefLine {
            at: s.min_depth_m * k,
            vertical: false,
            label: format!("a_lim,min {}", depth_text(s.min_depth_m)),
            color: color(1),
        }],
        ..XyChart::default()
    }
    .svg()
}

fn chatter(s: &StabilityResultDoc) -> Result<String, RenderError> {
    XyChart {
        title: format!("Chatter frequency at the limit (at a_lim,min: {:.1} Hz)", s.min_depth_chatter_frequency_hz),
        x_label: "spindle speed n [rpm]".into(),
        y_label: "chatter frequency [Hz]".into(),
        series: vec![Series::points(
            "",
            s.envelope.iter().map(|p| (p.spindle_speed_rpm, p.chatter_frequency_hz)).collect(),
            color(2),
        )],
        lines: s
            .modes
            .iter()
            .enumerate()
            .map(|(k, m)| RefLine {
                at: m.natural_frequency_hz,
                vertical: false,
                label: format!("mode {}: {:.1} Hz", k + 1, m.natural_frequency_hz),
                color: RGBColor(120, 120, 120),
            })
            .collect(),
        ..XyChart::default()
    }
    .svg()
}

/// The safe-depth answer as a plot: the envelope over the search range, the chosen speed and its safe depth, the
/// better speeds.
pub fn safe_depth(d: &SafeDepthResultDoc) -> Result<String, RenderError> {
    let top_m = d.envelope.iter().map(|p| p.depth_m).fold(0.0, f64::max);
    let (k, unit) = depth_scale(1.15 * top_m);
    let env: Vec<(f64, f64)> = d.envelope.iter().map(|p| (p.spindle_speed_rpm, p.depth_m * k)).collect();
    let safe: Vec<(f64, f64)> = env.iter().map(|(n, a)| (*n, a / d.safety_factor)).collect();
    let mut markers = vec![Marker {
        x: d.spindle_speed_rpm,
        y: d.safe_depth_m * k,
        label: format!("{:.0} rpm: safe {}", d.spindle_speed_rpm, depth_text(d.safe_depth_m)),
        color: color(1),
    }];
    markers.extend(d.better_speeds.iter().map(|b| Marker {
        x: b.spindle_speed_rpm,
        y: b.safe_depth_m * k,
        label: format!("{:.0} rpm: {}", b.spindle_speed_rpm, depth_text(b.safe_depth_m)),
        color: color(2),
    }));
    XyChart {
        title: format!(
            "Safe depth {} at {:.0} rpm (limit {}, safety factor {})",
            depth_text(d.safe_depth_m),
            d.spindle_speed_rpm,
            depth_text(d.limit_depth_m),
            tick(d.safety_factor)
        ),
        x_label: "spindle speed n [rpm]".into(),
        y_label: format!("depth of cut a [{unit}]"),
        series: vec![
            Series::line("stability limit (envelope)", env, color(0)),
            Series {
                label: "safe depth (limit / safety factor)".into(),
                points: safe,
                mark: Mark::Line(1),
                color: color(2),
            },
        ],
        markers,
        lines: vec![
            RefLine { at: d.spindle_speed_rpm, vertical: true, label: "chosen speed".into(), color: color(1) },
            RefLine {
                at: d.min_depth_m * k,
                vertical: false,
                label: format!("a_lim,min {}", depth_text(d.min_depth_m)),
                color: RGBColor(120, 120, 120),
            },
        ],
        ..XyChart::default()
    }
    .svg()
}

// -------------------------------------------------------------------------------------------------------- cutting

fn cutting(c: &CuttingResultDoc) -> Vec<PlotSpec<'_>> {
    vec![
        spec("vibration", "Tool vibration over the whole run (min/max envelope)", Box::new(move || cut_envelope(c))),
        spec("detail", "End of the run: displacement and chip thickness", Box::new(move || cut_detail(c))),
        spec("acceleration", "Tool acceleration over the whole run (min/max envelope)", Box::new(move || cut_acc(c))),
    ]
}

fn cut_title(c: &CuttingResultDoc) -> String {
    let growth = c.growth.as_ref().map(|g| format!(", growth {:+.2} 1/s", g.rate_per_s)).unwrap_or_default();
    let linear = c.linear.as_ref().map(|l| format!(", a/a_lim {:.2} (linear)", l.depth_ratio)).unwrap_or_default();
    format!("{}: a_p {}, n {:.0} rpm{growth}{linear}", c.verdict, depth_text(c.depth_of_cut_m), c.spindle_speed_rpm)
}

fn cut_envelope(c: &CuttingResultDoc) -> Result<String, RenderError> {
    let e = &c.envelope;
    let t: Vec<f64> = e.time_s.iter().map(|t| t * MM).collect();
    let lower: Vec<(f64, f64)> = t.iter().zip(&e.normal_displacement_min_m).map(|(t, y)| (*t, y * UM)).collect();
    let upper: Vec<f64> = e.normal_displacement_max_m.iter().map(|y| y * UM).collect();
    XyChart {
        title: cut_title(c),
        x_label: "time t [ms]".into(),
        y_label: "tool displacement along the chip-thickness normal y [µm]".into(),
        series: vec![Series {
            label: "min … max of y".into(),
            points: lower,
            mark: Mark::Band(upper),
            color: color(0),
        }],
        lines: vec![
            RefLine {
                at: c.steady_deflection_m * UM,
                vertical: false,
                label: "steady deflection".into(),
                color: color(1),
            },
            RefLine { at: c.settled_from_s * MM, vertical: true, label: "settled window".into(), color: color(7) },
        ],
        ..XyChart::default()
    }
    .svg()
}

fn cut_acc(c: &CuttingResultDoc) -> Result<String, RenderError> {
    let e = &c.envelope;
    let lower: Vec<(f64, f64)> =
        e.time_s.iter().zip(&e.normal_acceleration_min_m_s2).map(|(t, a)| (t * MM, *a)).collect();
    XyChart {
        title: format!(
            "RMS acceleration {:.1} m/s² in the settled window (shop-floor limit {:.0} m/s²)",
            c.rms_acceleration_m_s2, c.rms_acceleration_limit_m_s2
        ),
        x_label: "time t [ms]".into(),
        y_label: "tool acceleration along the normal [m/s²]".into(),
        series: vec![Series {
            label: "min … max of the acceleration".into(),
            points: lower,
            mark: Mark::Band(e.normal_acceleration_max_m_s2.clone()),
            color: color(2),
        }],
        lines: vec![RefLine {
            at: c.settled_from_s * MM,
            vertical: true,
            label: "settled window".into(),
            color: color(7),
        }],
        ..XyChart::default()
    }
    .svg()
}

fn cut_detail(c: &CuttingResultDoc) -> Result<String, RenderError> {
    let d = &c.detail;
    let t = |i: usize| (d.from_s + i as f64 * d.sample_interval_s) * MM;
    let y = d.normal_displacement_m.iter().enumerate().map(|(i, y)| (t(i), y * UM)).collect();
    let h = d.chip_thickness_m.iter().enumerate().map(|(i, h)| (t(i), h * UM)).collect();
    let f = c.chatter_frequency_hz.map(|f| format!(", dominant {f:.1} Hz")).unwrap_or_default();
    XyChart {
        title: format!(
            "Last {:.1} ms{f}; out of the cut {:.1} % of the settled window",
            t(d.normal_displacement_m.len()) - t(0),
            100.0 * c.out_of_cut_fraction
        ),
        x_label: "time t [ms]".into(),
        y_label: "displacement y, chip thickness h [µm]".into(),
        series: vec![
            Series::line("tool displacement y along the normal", y, color(0)),
            Series::line("chip thickness h (< 0: out of the cut)", h, color(1)),
        ],
        lines: vec![RefLine { at: 0.0, vertical: false, label: "h = 0".into(), color: color(7) }],
        ..XyChart::default()
    }
    .svg()
}

fn scan_map(c: &CuttingScanResultDoc) -> Result<String, RenderError> {
    let top = c.depth_of_cut_m.iter().copied().fold(0.0, f64::max);
    let (k, unit) = depth_scale(1.1 * top);
    let pick = |v: &str| -> Vec<(f64, f64)> {
        c.cells.iter().filter(|x| x.verdict == v).map(|x| (x.spindle_speed_rpm, x.depth_of_cut_m * k)).collect()
    };
    let mut series = vec![
        Series::line(
            "linear stability limit (lobes)",
            c.linear_envelope.iter().map(|p| (p.spindle_speed_rpm, p.depth_m * k)).collect(),
            color(0),
        ),
        Series::points("simulated: stable", pick("stable"), color(2)),
        Series::points("simulated: chatter", pick("chatter"), color(1)),
    ];
    let boundary: Vec<(f64, f64)> =
        c.boundary.iter().filter_map(|b| b.depth_m.map(|d| (b.spindle_speed_rpm, d * k))).collect();
    if !boundary.is_empty() {
        series.push(Series { label: "simulated limit".into(), points: boundary, mark: Mark::Line(3), color: color(4) });
    }
    XyChart {
        title: format!("Simulated stability: {} speeds × {} depths", c.spindle_speed_rpm.len(), c.depth_of_cut_m.len()),
        x_label: "spindle speed n [rpm]".into(),
        y_label: format!("depth of cut a_p [{unit}]"),
        series,
        y_range: Some((0.0, 1.1 * top * k)),
        ..XyChart::default()
    }
    .svg()
}

fn margins(o: &OverhangLimitResultDoc) -> Result<String, RenderError> {
    let line: Vec<(f64, f64)> =
        o.cases.iter().filter_map(|c| c.linear_margin.map(|m| (c.length_to_diameter, m))).collect();
    let pick = |v: &str| -> Vec<(f64, f64)> {
        o.cases
            .iter()
            .filter(|c| c.simulated_verdict == v)
            .filter_map(|c| c.linear_margin.map(|m| (c.length_to_diameter, m)))
            .collect()
    };
    let text = |m: Option<f64>| m.map_or("none".to_string(), |m| format!("{:.0} mm", m * MM));
    XyChart {
        title: format!(
            "Longest stable overhang: {} (linear), {} (simulated); a_p {}",
            text(o.longest_stable_linear_m),
            text(o.longest_stable_simulated_m),
            depth_text(o.depth_of_cut_m)
        ),
        x_label: "overhang L/D [-]".into(),
        y_label: "linear margin a_lim / a_p [-]".into(),
        y_log: true,
        series: vec![
            Series::line("linear margin", line, color(0)),
            Series::points("simulated: stable", pick("stable"), color(2)),
            Series::points("simulated: chatter", pick("chatter"), color(1)),
        ],
        lines: vec![RefLine { at: 1.0, vertical: false, label: "limit (margin 1)".into(), color: color(7) }],
        ..XyChart::default()
    }
    .svg()
}
