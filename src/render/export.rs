//! Exports of a result document into files other tools open: CSV tables (one per table a result has), CutPro `.frf`
//! text and UFF 58 (58b, binary doubles) of the FRF a result carries. Numbers are written in Rust's shortest round-trip form, so a
//! file read back gives the document's values bit for bit.

use rustfft::num_complex::Complex64;

use super::RenderError;
use crate::documents::JobResultDoc;
use crate::documents::forced_result::FrfSweepResultDoc;
use crate::documents::map::MapParameterDoc;
use crate::documents::modal::ModalResultDoc;
use crate::documents::stability::{StabilityBandDoc, StabilityResultDoc};
use crate::formats::cutpro_frf::write_cutpro_frf;
use crate::formats::uff::{AxisInfo, Uff58, UffValues};
use crate::formats::uff_write::write_uff58_binary;
use crate::physics::signal::{Frf, FrfKind};

/// A table: a name, its column headers (quantity with its unit) and its rows.
pub struct Table {
    pub name: &'static str,
    pub title: &'static str,
    pub columns: Vec<String>,
    pub rows: Vec<Vec<Cell>>,
}

/// One value of a table.
pub enum Cell {
    Num(f64),
    Int(i64),
    Text(String),
    Empty,
}

impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::Num(v)
    }
}
impl From<usize> for Cell {
    fn from(v: usize) -> Self {
        Cell::Int(v as i64)
    }
}
impl From<u64> for Cell {
    fn from(v: u64) -> Self {
        Cell::Int(v as i64)
    }
}
impl From<u32> for Cell {
    fn from(v: u32) -> Self {
        Cell::Int(i64::from(v))
    }
}
impl From<Option<f64>> for Cell {
    fn from(v: Option<f64>) -> Self {
        v.map_or(Cell::Empty, Cell::Num)
    }
}
impl From<&str> for Cell {
    fn from(v: &str) -> Self {
        Cell::Text(v.to_owned())
    }
}
impl From<String> for Cell {
    fn from(v: String) -> Self {
        Cell::Text(v)
    }
}
impl From<bool> for Cell {
    fn from(v: bool) -> Self {
        Cell::Text(if v { "true" } else { "false" }.into())
    }
}

/// A number in its shortest round-trip form; exponent notation outside 1e-4..1e7 so a spreadsheet shows it whole.
pub fn number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e7).contains(&a) || !v.is_finite() { format!("{v}") } else { format!("{v:e}") }
}

fn cols(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| (*s).to_owned()).collect()
}

macro_rules! row {
    ($($v:expr),* $(,)?) => { vec![$(Cell::from($v)),*] };
}

/// Every table of a result, in a stable order (the first is the one `format=csv` gives without `table`).
pub fn tables(doc: &JobResultDoc) -> Vec<Table> {
    match doc {
        JobResultDoc::Modal(m) => modal_tables(m),
        JobResultDoc::ForcedResponse(f) => {
            let ts = &f.time_series;
            vec![
                Table {
                    name: "time_series",
                    title: "Tip displacement against time",
                    columns: cols(&["t_s", "tip_x_m", "tip_y_m"]),
                    rows: (0..ts.t_s.len()).map(|i| row![ts.t_s[i], ts.tip_x_m[i], ts.tip_y_m[i]]).collect(),
                },
                Table {
                    name: "balls",
                    title: "Balls: class, impacts and speeds",
                    columns: cols(&[
                        "ball",
                        "position_from_tip_m",
                        "trajectory_class",
                        "impacts_measured",
                        "impacts_total",
                        "contact_fraction",
                        "mean_impact_speed_m_s",
                        "max_impact_speed_m_s",
                        "impact_axis_deg",
                    ]),
                    rows: f
                        .balls
                        .iter()
                        .enumerate()
                        .map(|(k, b)| {
                            row![
                                k + 1,
                                b.position_from_tip_m,
                                u32::from(b.trajectory_class),
                                b.impacts_measured,
                                b.impacts_total,
                                b.contact_fraction,
                                b.mean_impact_speed_m_s,
                                b.max_impact_speed_m_s,
                                b.impact_axis_deg
                            ]
                        })
                        .collect(),
                },
                Table {
                    name: "members",
                    title: "Ensemble members",
                    columns: cols(&["member", "rms_x_m", "rms_y_m", "impacts", "ledger_relative_error"]),
                    rows: f
                        .members
                        .iter()
                        .enumerate()
                        .map(|(k, r)| row![k, r.rms_x_m, r.rms_y_m, r.impacts, r.ledger_relative_error])
                        .collect(),
                },
            ]
        }
        JobResultDoc::FrfSweep(s) => vec![sweep_table(s)],
        JobResultDoc::ParametricMap(m) => {
            let mut columns: Vec<String> = m.axes.iter().map(|a| parameter_name(a.parameter).to_owned()).collect();
            columns.insert(0, "cell".into());
            columns.extend(cols(&["peak_rms_x_m", "peak_frequency_ratio", "peak_gain", "zeta_eq"]));
            let rows = m
                .cells
                .iter()
                .map(|c| {
                    let mut r = vec![Cell::from(c.index)];
                    r.extend(c.values.iter().map(|v| Cell::Num(*v)));
                    r.extend(row![c.peak_rms_x_m, c.peak_frequency_ratio, c.peak_gain, c.zeta_eq]);
                    r
                })
                .collect();
            vec![Table { name: "cells", title: "Map cells", columns, rows }]
        }
        JobResultDoc::Stability(s) => {
            let mut t = stability_tables(s);
            t.extend(s.band.as_ref().map(band_table));
            t
        }
        JobResultDoc::Cutting(c) => {
            let d = &c.detail;
            let e = &c.envelope;
            vec![
                Table {
                    name: "detail",
                    title: "End of the run: tool displacement, acceleration and chip thickness against time",
                    columns: cols(&[
                        "t_s",
                        "normal_displacement_m",
                        "tangent_displacement_m",
                        "normal_acceleration_m_s2",
                        "chip_thickness_m",
                    ]),
                    rows: (0..d.normal_displacement_m.len())
                        .map(|i| {
                            row![
                                d.from_s + i as f64 * d.sample_interval_s,
                                d.normal_displacement_m[i],
                                d.tangent_displacement_m[i],
                                d.normal_acceleration_m_s2[i],
                                d.chip_thickness_m[i]
                            ]
                        })
                        .collect(),
                },
                Table {
                    name: "envelope",
                    title: "The whole run: min and max per time bucket",
                    columns: cols(&[
                        "t_s",
                        "normal_displacement_min_m",
                        "normal_displacement_max_m",
                        "normal_acceleration_min_m_s2",
                        "normal_acceleration_max_m_s2",
                    ]),
                    rows: (0..e.time_s.len())
                        .map(|i| {
                            row![
                                e.time_s[i],
                                e.normal_displacement_min_m[i],
                                e.normal_displacement_max_m[i],
                                e.normal_acceleration_min_m_s2[i],
                                e.normal_acceleration_max_m_s2[i]
                            ]
                        })
                        .collect(),
                },
            ]
        }
        JobResultDoc::CuttingScan(c) => vec![
            Table {
                name: "cells",
                title: "Simulated cells",
                columns: cols(&[
                    "spindle_speed_rpm",
                    "depth_of_cut_m",
                    "verdict",
                    "verdict_basis",
                    "growth_rate_per_s",
                    "chatter_frequency_hz",
                    "rms_acceleration_m_s2",
                    "out_of_cut_fraction",
                    "linear_limit_m",
                ]),
                rows: c
                    .cells
                    .iter()
                    .map(|k| {
                        row![
                            k.spindle_speed_rpm,
                            k.depth_of_cut_m,
                            k.verdict.as_str(),
                            k.verdict_basis.as_str(),
                            k.growth_rate_per_s,
                            k.chatter_frequency_hz,
                            k.rms_acceleration_m_s2,
                            k.out_of_cut_fraction,
                            k.linear_limit_m
                        ]
                    })
                    .collect(),
            },
            Table {
                name: "boundary",
                title: "Simulated and linear limit per speed",
                columns: cols(&["spindle_speed_rpm", "stable_depth_m", "chatter_depth_m", "depth_m", "linear_limit_m"]),
                rows: c
                    .boundary
                    .iter()
                    .map(|b| {
                        row![b.spindle_speed_rpm, b.stable_depth_m, b.chatter_depth_m, b.depth_m, b.linear_limit_m]
                    })
                    .collect(),
            },
        ],
        JobResultDoc::OverhangLimit(o) => vec![Table {
            name: "overhangs",
            title: "Margins per overhang: linear and simulated",
            columns: cols(&[
                "length_to_diameter",
                "overhang_m",
                "balls",
                "linear_limit_m",
                "linear_margin",
                "linear_stable",
                "simulated_verdict",
                "growth_rate_per_s",
                "rms_acceleration_m_s2",
                "mode1_frequency_hz",
                "mode1_damping_ratio",
            ]),
            rows: o
                .cases
                .iter()
                .map(|c| {
                    row![
                        c.length_to_diameter,
                        c.overhang_m,
                        c.balls.map_or(Cell::Empty, Cell::from),
                        c.linear_limit_m,
                        c.linear_margin,
                        c.linear_stable,
                        c.simulated_verdict.as_str(),
                        c.growth_rate_per_s,
                        c.rms_acceleration_m_s2,
                        c.modes.first().map(|m| m.natural_frequency_hz),
                        c.modes.first().map(|m| m.damping_ratio)
                    ]
                })
                .collect(),
        }],
        JobResultDoc::RecordingAnalysis(r) => {
            let z = |d: &Option<crate::documents::recordings::DampingDoc>| d.as_ref().map(|d| d.damping_ratio);
            vec![
                Table {
                    name: "modes",
                    title: "Identified modes per recording",
                    columns: cols(&[
                        "file",
                        "mode",
                        "frequency_hz",
                        "frequency_std_hz",
                        "zeta_log_decrement",
                        "zeta_half_power",
                        "zeta_hilbert_envelope",
                        "zeta_parametric",
                        "zeta_modal_fit",
                        "amplitude",
                        "amplitude_unit",
                        "coherence_at_peak",
                        "dynamic_stiffness_n_m",
                    ]),
                    rows: r
                        .recordings
                        .iter()
                        .flat_map(|rec| {
                            rec.modes.iter().enumerate().map(move |(j, m)| {
                                row![
                                    rec.file.as_str(),
                                    j + 1,
                                    m.frequency_hz.value,
                                    m.frequency_hz.std_uncertainty,
                                    z(&m.damping.log_decrement),
                                    z(&m.damping.half_power),
                                    z(&m.damping.hilbert_envelope),
                                    z(&m.damping.parametric),
                                    z(&m.damping.modal_fit),
                                    m.amplitude,
                                    m.amplitude_unit.as_str(),
                                    m.coherence_at_peak,
                                    m.stiffness.as_ref().map(|s| s.dynamic_stiffness_n_m)
                                ]
                            })
                        })
                        .collect(),
                },
                Table {
                    name: "spectra",
                    title: "Spectrum or H1 of each recording",
                    columns: cols(&["file", "frequency_hz", "magnitude", "magnitude_unit", "phase_rad", "coherence"]),
                    rows: r
                        .recordings
                        .iter()
                        .flat_map(|rec| {
                            let p = &rec.plot;
                            (0..p.frequency_hz.len()).map(move |i| {
                                row![
                                    rec.file.as_str(),
                                    p.frequency_hz[i],
                                    p.magnitude[i],
                                    p.magnitude_unit.as_str(),
                                    p.phase_rad.as_ref().and_then(|v| v.get(i).copied()),
                                    p.coherence.as_ref().and_then(|v| v.get(i).copied())
                                ]
                            })
                        })
                        .collect(),
                },
            ]
        }
        JobResultDoc::Reconcile(r) => vec![
            Table {
                name: "comparisons",
                title: "Measured against baseline and reconciled model",
                columns: cols(&[
                    "record",
                    "mode",
                    "measured_hz",
                    "measured_sigma_hz",
                    "baseline_hz",
                    "after_hz",
                    "measured_damping",
                    "baseline_damping",
                    "after_damping",
                    "measured_peak_m_n",
                    "baseline_peak_m_n",
                    "after_peak_m_n",
                ]),
                rows: r
                    .comparisons
                    .iter()
                    .map(|c| {
                        row![
                            c.record.as_str(),
                            c.mode,
                            c.measured_hz,
                            c.measured_sigma_hz,
                            c.baseline_hz,
                            c.after_hz,
                            c.measured_damping,
                            c.baseline_damping,
                            c.after_damping,
                            c.measured_peak_m_n,
                            c.baseline_peak_m_n,
                            c.after_peak_m_n
                        ]
                    })
                    .collect(),
            },
            Table {
                name: "residuals",
                title: "Normalised residuals per feature",
                columns: cols(&[
                    "record",
                    "mode",
                    "model_mode",
                    "kind",
                    "window",
                    "frequency_hz",
                    "measured",
                    "sigma",
                    "baseline",
                    "after",
                    "residual_baseline",
                    "residual_after",
                ]),
                rows: r
                    .residual_map
                    .iter()
                    .map(|x| {
                        row![
                            x.record.as_str(),
                            x.mode,
                            x.model_mode,
                            x.kind.as_str(),
                            x.window.map_or(Cell::Empty, Cell::from),
                            x.frequency_hz,
                            x.measured,
                            x.sigma,
                            x.baseline,
                            x.after,
                            x.residual_baseline,
                            x.residual_after
                        ]
                    })
                    .collect(),
            },
            Table {
                name: "models",
                title: "Scored explanations",
                columns: cols(&["label", "accepted", "chi2", "n_features", "n_parameters", "delta_bic", "heldout_rms"]),
                rows: std::iter::once(&r.baseline)
                    .chain(&r.ranked)
                    .map(|m| {
                        row![
                            m.label.as_str(),
                            m.accepted,
                            m.chi2,
                            m.n_features,
                            m.n_parameters,
                            m.delta_bic,
                            m.heldout_rms
                        ]
                    })
                    .collect(),
            },
        ],
    }
}

/// The envelope and lobes of a stability result.
fn stability_tables(s: &StabilityResultDoc) -> Vec<Table> {
    vec![
        Table {
            name: "envelope",
            title: "Stability limit (envelope)",
            columns: cols(&["spindle_speed_rpm", "depth_m", "chatter_frequency_hz", "lobe_index"]),
            rows: s
                .envelope
                .iter()
                .map(|p| row![p.spindle_speed_rpm, p.depth_m, p.chatter_frequency_hz, p.lobe_index])
                .collect(),
        },
        Table {
            name: "lobes",
            title: "Stability lobes",
            columns: cols(&["lobe_index", "spindle_speed_rpm", "depth_m", "chatter_frequency_hz"]),
            rows: s
                .lobes
                .iter()
                .flat_map(|l| {
                    l.points.iter().map(move |p| row![l.index, p.spindle_speed_rpm, p.depth_m, p.chatter_frequency_hz])
                })
                .collect(),
        },
    ]
}

/// A stability result's band: per speed the nominal limit, every Monte Carlo quantile, every linearised quantile and
/// the linearised σ (columns named by probability, e.g. `monte_carlo_p0.05_depth_m`).
fn band_table(b: &StabilityBandDoc) -> Table {
    let mut columns = cols(&["spindle_speed_rpm", "nominal_depth_m"]);
    columns.extend(b.probabilities.iter().map(|p| format!("monte_carlo_p{p}_depth_m")));
    columns.extend(b.probabilities.iter().map(|p| format!("linearised_p{p}_depth_m")));
    columns.push("linearised_std_m".into());
    let rows = (0..b.spindle_speed_rpm.len())
        .map(|s| {
            let mut r = row![b.spindle_speed_rpm[s], b.nominal_depth_m[s]];
            r.extend(b.monte_carlo_depth_m.iter().map(|q| Cell::from(q.get(s).copied())));
            r.extend(b.linearised_depth_m.iter().map(|q| Cell::from(q.get(s).copied())));
            r.push(Cell::from(b.linearised_std_m[s]));
            r
        })
        .collect();
    Table { name: "band", title: "Uncertainty band of the stability limit", columns, rows }
}

fn parameter_name(p: MapParameterDoc) -> &'static str {
    match p {
        MapParameterDoc::GapMultiplier => "gap_multiplier",
        MapParameterDoc::ForceMultiplier => "force_multiplier",
        MapParameterDoc::Balls => "balls",
        MapParameterDoc::OverhangLd => "overhang_ld",
        MapParameterDoc::Restitution => "restitution",
        MapParameterDoc::FrictionCoefficient => "friction_coefficient",
    }
}

fn modal_tables(m: &ModalResultDoc) -> Vec<Table> {
    let mut t = vec![Table {
        name: "modes",
        title: "Modes",
        columns: cols(&[
            "mode",
            "frequency_hz",
            "omega_rad_s",
            "tip_phi_per_sqrt_kg",
            "tip_modal_stiffness_n_m",
            "tip_modal_mass_kg",
        ]),
        rows: m
            .modes
            .iter()
            .map(|x| {
                row![x.number, x.frequency_hz, x.omega_rad_s, x.tip_phi, x.tip_modal_stiffness_n_m, x.tip_modal_mass_kg]
            })
            .collect(),
    }];
    if let Some(first) = m.modes.first()
        && m.modes.iter().all(|x| x.shape.z_m == first.shape.z_m)
    {
        let mut columns = vec!["z_m".to_owned()];
        columns.extend(m.modes.iter().map(|x| format!("phi_{}_per_sqrt_kg", x.number)));
        let rows = (0..first.shape.z_m.len())
            .map(|i| {
                let mut r = vec![Cell::Num(first.shape.z_m[i])];
                r.extend(m.modes.iter().map(|x| Cell::Num(x.shape.phi[i])));
                r
            })
            .collect();
        t.push(Table { name: "shapes", title: "Mode shapes", columns, rows });
    }
    if let Some(f) = &m.frf {
        t.push(Table {
            name: "frf",
            title: "Receptance FRF",
            columns: cols(&["frequency_hz", "real_m_n", "imag_m_n", "magnitude_m_n", "phase_rad"]),
            rows: (0..f.frequency_hz.len())
                .map(|i| {
                    let v = Complex64::new(f.real_m_n[i], f.imag_m_n[i]);
                    row![f.frequency_hz[i], f.real_m_n[i], f.imag_m_n[i], v.norm(), v.arg()]
                })
                .collect(),
        });
    }
    t
}

fn sweep_table(s: &FrfSweepResultDoc) -> Table {
    let stat = |g: &Option<crate::documents::forced_result::StatsDoc>,
                f: fn(&crate::documents::forced_result::StatsDoc) -> f64| { g.as_ref().map(f) };
    Table {
        name: "points",
        title: "Sweep points",
        columns: cols(&[
            "frequency_ratio",
            "frequency_hz",
            "gain_mean",
            "gain_std",
            "gain_min",
            "gain_max",
            "rms_x_mean_m",
            "rms_y_mean_m",
            "standard_gain",
            "standard_rms_x_m",
            "receptance_real_m_n",
            "receptance_imag_m_n",
            "standard_receptance_real_m_n",
            "standard_receptance_imag_m_n",
            "contacts",
            "max_ledger_error",
        ]),
        rows: s
            .points
            .iter()
            .map(|p| {
                row![
                    p.frequency_ratio,
                    p.frequency_hz,
                    stat(&p.gain, |g| g.mean),
                    stat(&p.gain, |g| g.std),
                    stat(&p.gain, |g| g.min),
                    stat(&p.gain, |g| g.max),
                    stat(&p.rms_x_m, |g| g.mean),
                    stat(&p.rms_y_m, |g| g.mean),
                    p.standard_gain,
                    p.standard_rms_x_m,
                    p.receptance_real_m_n,
                    p.receptance_imag_m_n,
                    p.standard_receptance_real_m_n,
                    p.standard_receptance_imag_m_n,
                    p.contacts,
                    p.max_ledger_error
                ]
            })
            .collect(),
    }
}

/// A table as CSV (RFC 4180, header row first, empty fields for absent values).
pub fn csv(t: &Table) -> Result<Vec<u8>, RenderError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&t.columns).map_err(|e| RenderError::Draw(format!("csv: {e}")))?;
    for r in &t.rows {
        let fields: Vec<String> = r
            .iter()
            .map(|c| match c {
                Cell::Num(v) => number(*v),
                Cell::Int(i) => i.to_string(),
                Cell::Text(s) => s.clone(),
                Cell::Empty => String::new(),
            })
            .collect();
        w.write_record(&fields).map_err(|e| RenderError::Draw(format!("csv: {e}")))?;
    }
    w.into_inner().map_err(|e| RenderError::Draw(format!("csv: {e}")))
}

/// What FRF a result can export, or why not.
pub(super) enum FrfExport {
    /// A complex receptance (m/N).
    Complex(Frf, String),
    /// A real-valued magnitude FRF (dimensionless gain) with its description.
    Magnitude { frequency_hz: Vec<f64>, gain: Vec<f64>, name: String },
}

pub(super) fn frf_of(doc: &JobResultDoc) -> Result<FrfExport, String> {
    match doc {
        JobResultDoc::Modal(m) => {
            let f = m.frf.as_ref().ok_or_else(|| "this modal result has no FRF: give `frf` in the job".to_owned())?;
            let values = f.real_m_n.iter().zip(&f.imag_m_n).map(|(r, i)| Complex64::new(*r, *i)).collect();
            let title = format!(
                "boresim modal receptance, response {} m and force {} m from the tip",
                f.output_from_tip_m, f.input_from_tip_m
            );
            Ok(FrfExport::Complex(
                Frf { frequency_hz: f.frequency_hz.clone(), values, kind: FrfKind::Receptance },
                title,
            ))
        }
        JobResultDoc::FrfSweep(s) => {
            // the first-harmonic receptance (damped bar's ensemble mean, else the standard bar's) when every point
            // has it; results stored before it was computed fall back to the RMS gain
            let damped = s.points.first().is_some_and(|p| p.gain.is_some());
            let complex: Option<Vec<Complex64>> = s
                .points
                .iter()
                .map(|p| {
                    let (re, im) = if damped {
                        (p.receptance_real_m_n, p.receptance_imag_m_n)
                    } else {
                        (p.standard_receptance_real_m_n, p.standard_receptance_imag_m_n)
                    };
                    Some(Complex64::new(re?, im?))
                })
                .collect();
            if let Some(values) = complex.filter(|v| !v.is_empty()) {
                let title = format!(
                    "boresim frf_sweep first-harmonic tip receptance X/F_x, {}",
                    if damped {
                        format!("impact-damper bar, mean of up to {} members", s.ensemble)
                    } else {
                        "standard bar".into()
                    }
                );
                let frequency_hz = s.points.iter().map(|p| p.frequency_hz).collect();
                return Ok(FrfExport::Complex(Frf { frequency_hz, values, kind: FrfKind::Receptance }, title));
            }
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter_map(|p| p.gain.as_ref().map(|g| g.mean).or(p.standard_gain).map(|g| (p.frequency_hz, g)))
                .collect();
            if pts.is_empty() {
                return Err("the sweep has no gain values".into());
            }
            Ok(FrfExport::Magnitude {
                frequency_hz: pts.iter().map(|p| p.0).collect(),
                gain: pts.iter().map(|p| p.1).collect(),
                name: "boresim frf_sweep gain |X|/X_static (ensemble mean)".into(),
            })
        }
        other => Err(format!("a {} result carries no FRF", super::kind_of(other))),
    }
}

/// CutPro `.frf` text of a complex receptance.
pub(super) fn cutpro(doc: &JobResultDoc) -> Result<Vec<u8>, RenderError> {
    match frf_of(doc).map_err(RenderError::NotAvailable)? {
        FrfExport::Complex(frf, title) => Ok(write_cutpro_frf(&frf, &title)?.into_bytes()),
        FrfExport::Magnitude { .. } => Err(RenderError::NotAvailable(
            "this sweep result was stored without its first-harmonic receptance (an older result: |X|/X_static per \
             frequency, no phase); CutPro's .frf needs a complex receptance, and a magnitude written as one would be \
             read as zero phase — run the sweep again, or take format=uff58 (real-valued) or format=csv"
                .into(),
        )),
    }
}

/// UFF 58 of the result's FRF — complex receptance (function type 4, m/N) or real-valued gain — as dataset 58b
/// (binary doubles): the ASCII form of pyuff's layout keeps 6 significant digits of an uneven abscissa, so only the
/// binary form gives the values back exactly.
pub(super) fn uff58(doc: &JobResultDoc) -> Result<Vec<u8>, RenderError> {
    let mut d = match frf_of(doc).map_err(RenderError::NotAvailable)? {
        FrfExport::Complex(frf, title) => Uff58::frf(&title, &frf),
        FrfExport::Magnitude { frequency_hz, gain, name } => {
            let one = Frf {
                frequency_hz: frequency_hz.clone(),
                values: vec![Complex64::new(1.0, 0.0); frequency_hz.len()],
                kind: FrfKind::Receptance,
            };
            let mut d = Uff58::frf(&name, &one);
            d.ordinate = AxisInfo { label: "gain |X|/X_static".into(), units_label: "-".into(), ..AxisInfo::default() };
            d.ordinate_denominator = AxisInfo { label: "none".into(), units_label: "-".into(), ..AxisInfo::default() };
            d.ordinate_data_type = 4;
            d.values = UffValues::Real(gain);
            d
        }
    };
    d.binary = true;
    Ok(write_uff58_binary(&d)?)
}
