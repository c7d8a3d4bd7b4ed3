//! Recording-set manifest: the JSON a client sends with its files. The ONLY serde file of the
//! recordings family — domain types stay free of serde; these DTOs are converted and validated
//! into them, and every validation error names the offending field as a JSON pointer
//! (RFC 6901, e.g. `/recordings/2/channels/0/unit`).
//!
//! ```json
//! { "bar": {..opaque..}, "clamp": {..opaque..},
//!   "recordings": [ { "file": "hit1.csv", "format": "csv",
//!       "channels": [ {"column": "force_N", "quantity": "force", "unit": "N", "calibration": 1.0},
//!                     {"index": 2, "quantity": "acceleration", "unit": "g"} ],
//!       "sample_rate_hz": 12800, "time_column": "time_s",
//!       "overhang_m": 0.3, "sensor_from_tip_m": 0.01, "impact_from_tip_m": 0.0, "notes": "" } ],
//!   "options": { "kind": "impact", "frequency_range_hz": [50, 5000], "max_modes": 3 } }
//! ```
//!
//! Unknown fields are rejected (`deny_unknown_fields`), so a typo never silently falls back to
//! a default. Deserialisation is done level by level (manifest, then each recording, then each
//! channel) so that a type error also gets the pointer of the element it occurred in. `bar` and
//! `clamp` are passed through untouched for the modal-model side of the service.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

use crate::formats::units::{parse_quantity, parse_unit};
use crate::formats::{ChannelSpec, ColumnRef, FormatError, FormatKind, RecordingSpec};
use crate::physics::signal::{
    AnalysisKind, AnalysisOptions, ExponentialWindow, FilterChannels, FilterKind, Lowpass, MeasurementChain,
    RecordingMeta, SpectrumWindow,
};

/// Top level of the manifest JSON.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestDto {
    #[serde(default)]
    pub bar: Value,
    #[serde(default)]
    pub clamp: Value,
    pub recordings: Vec<Value>,
    #[serde(default)]
    pub options: Option<Value>,
}

/// A column by its header name or by its 0-based index (the schema of `time_column`; the entry keeps the raw JSON so
/// that a bad value is reported with its own pointer and message).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(untagged)]
pub enum ColumnRefDoc {
    Name(String),
    Index(usize),
}

/// One recording entry. Its `channels`, `time_column` and `chain` are kept as raw JSON and validated one level at a
/// time (so that every error names its own element's pointer); the OpenAPI document gives their real schemas.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RecordingDto {
    /// Path or upload id.
    pub file: String,
    pub format: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[schema(value_type = Vec<ChannelDto>)]
    pub channels: Vec<Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_rate_hz: Option<f64>,
    /// Column name or index of the time column/row.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<ColumnRefDoc>)]
    pub time_column: Option<Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overhang_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor_from_tip_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impact_from_tip_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notes: Option<String>,
    /// The measurement chain as far as it is known: `{"lowpass": {"corner_hz", "order", "type":
    /// "butterworth"|"bessel", "channels": "both"|"response"|"force"}, "sensor_mass_kg"}`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<ChainDto>)]
    pub chain: Option<Value>,
}

/// A declared measurement chain.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ChainDto {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lowpass: Option<LowpassDto>,
    /// Mass of the sensor [kg] (the model carries it at the sensor position).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor_mass_kg: Option<f64>,
}

/// A declared analog low-pass filter.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LowpassDto {
    /// −3 dB corner [Hz].
    pub corner_hz: f64,
    /// Filter order (1…10).
    pub order: u32,
    /// `butterworth` (default) or `bessel`.
    #[serde(default, rename = "type", skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// `both` (default: H1 is unaffected), `response` or `force`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channels: Option<String>,
}

impl ChainDto {
    /// Validates into the domain chain; `p` is the chain's pointer.
    pub fn to_chain(&self, p: &str) -> Result<MeasurementChain, FormatError> {
        let lowpass = match &self.lowpass {
            None => None,
            Some(l) => {
                let kind = match l.kind.as_deref().unwrap_or("butterworth") {
                    "butterworth" => FilterKind::Butterworth,
                    "bessel" => FilterKind::Bessel,
                    other => {
                        return Err(err(
                            format!("{p}/lowpass/type"),
                            format!("unknown filter type '{other}' (butterworth, bessel)"),
                        ));
                    }
                };
                let channels = match l.channels.as_deref().unwrap_or("both") {
                    "both" => FilterChannels::Both,
                    "response" => FilterChannels::Response,
                    "force" => FilterChannels::Force,
                    other => {
                        return Err(err(
                            format!("{p}/lowpass/channels"),
                            format!("unknown channel set '{other}' (both, response, force)"),
                        ));
                    }
                };
                if !(l.corner_hz.is_finite() && l.corner_hz > 0.0) {
                    return Err(err(
                        format!("{p}/lowpass/corner_hz"),
                        format!("{} must be finite and > 0", l.corner_hz),
                    ));
                }
                if !(1..=10).contains(&l.order) {
                    return Err(err(format!("{p}/lowpass/order"), format!("{} must be 1…10", l.order)));
                }
                Some(
                    Lowpass::new(l.corner_hz, l.order, kind, channels)
                        .map_err(|e| err(format!("{p}/lowpass"), e.to_string()))?,
                )
            }
        };
        if let Some(m) = self.sensor_mass_kg
            && !(m.is_finite() && m >= 0.0)
        {
            return Err(err(format!("{p}/sensor_mass_kg"), format!("{m} must be finite and >= 0")));
        }
        Ok(MeasurementChain { lowpass, sensor_mass_kg: self.sensor_mass_kg.filter(|m| *m > 0.0) })
    }
}

/// One channel mapping.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ChannelDto {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub column: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub index: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub quantity: String,
    pub unit: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<f64>,
}

/// The exponential window of impact records: `"auto"`, `"off"`, or its time constant in seconds (> 0).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(untagged)]
pub enum ExponentialWindowDoc {
    Mode(ExponentialWindowModeDoc),
    TimeConstantS(f64),
}

/// `auto` (chosen from the decay) or `off`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ExponentialWindowModeDoc {
    Auto,
    Off,
}

/// Analysis options; every field optional (defaults of [`AnalysisOptions`]).
#[derive(Debug, Clone, Default, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OptionsDto {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_range_hz: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_modes: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_prominence_db: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectrum_window: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zero_pad_factor: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub require_force: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trigger_fraction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub double_hit_fraction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_pretrigger_s: Option<f64>,
    /// `"auto"`, `"off"` or a time constant in seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<ExponentialWindowDoc>)]
    pub exponential_window: Option<Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_coherence: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_power_min_bins: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parametric_fit: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cutting_threshold_rms_m_s2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_plot_points: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub significance_level: Option<f64>,
    /// Decay-window length [cycles] for the amplitude-dependence test (default 15).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycles_per_window: Option<f64>,
    /// Shortest window [cycles] a short decay is cut into to still get eight (default 2; at most
    /// `cycles_per_window`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_cycles_per_window: Option<f64>,
    /// Probability that pure noise yields a mode in one impact record (default 1e-3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub false_alarm_rate: Option<f64>,
}

/// A validated manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Manifest {
    pub bar: Value,
    pub clamp: Value,
    pub recordings: Vec<RecordingSpec>,
    pub options: AnalysisOptions,
}

fn err(pointer: impl Into<String>, reason: impl Into<String>) -> FormatError {
    FormatError::Manifest { pointer: pointer.into(), reason: reason.into() }
}

fn from_value<T: for<'de> Deserialize<'de>>(v: Value, pointer: &str) -> Result<T, FormatError> {
    serde_json::from_value(v).map_err(|e| err(pointer, e.to_string()))
}

fn positive(v: Option<f64>, pointer: String) -> Result<Option<f64>, FormatError> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => Err(err(pointer, format!("{x} must be finite and > 0"))),
        other => Ok(other),
    }
}

fn non_negative(v: Option<f64>, pointer: String) -> Result<Option<f64>, FormatError> {
    match v {
        Some(x) if !(x.is_finite() && x >= 0.0) => Err(err(pointer, format!("{x} must be finite and >= 0"))),
        other => Ok(other),
    }
}

fn fraction(v: Option<f64>, pointer: String) -> Result<Option<f64>, FormatError> {
    match v {
        Some(x) if !(x > 0.0 && x < 1.0) => Err(err(pointer, format!("{x} must lie strictly between 0 and 1"))),
        other => Ok(other),
    }
}

impl ChannelDto {
    /// Validates into a channel mapping; `p` is this channel's pointer.
    pub fn to_spec(&self, p: &str) -> Result<ChannelSpec, FormatError> {
        let column = match (&self.column, self.index) {
            (Some(c), None) => ColumnRef::Name(c.clone()),
            (None, Some(i)) => ColumnRef::Index(i),
            (Some(_), Some(_)) => {
                return Err(err(format!("{p}/column"), "give either 'column' or 'index', not both"));
            }
            (None, None) => {
                return Err(err(format!("{p}/column"), "'column' (name) or 'index' is required"));
            }
        };
        let quantity = parse_quantity(&self.quantity).ok_or_else(|| {
            err(
                format!("{p}/quantity"),
                format!("unknown quantity '{}' (force, acceleration, velocity, displacement)", self.quantity),
            )
        })?;
        let (unit_q, scale) = parse_unit(&self.unit).map_err(|e| err(format!("{p}/unit"), e.to_string()))?;
        if unit_q != quantity {
            return Err(err(
                format!("{p}/unit"),
                format!("'{}' is a unit of {}, but quantity is {}", self.unit, unit_q.name(), quantity.name()),
            ));
        }
        let calibration = self.calibration.unwrap_or(1.0);
        if !calibration.is_finite() || calibration == 0.0 {
            return Err(err(format!("{p}/calibration"), format!("{calibration} must be finite and non-zero")));
        }
        Ok(ChannelSpec {
            column,
            name: self.name.clone(),
            quantity,
            unit: self.unit.clone(),
            unit_scale_to_si: scale,
            calibration,
        })
    }
}

impl RecordingDto {
    /// Validates into a recording spec; `p` is this recording's pointer.
    pub fn to_spec(&self, p: &str) -> Result<RecordingSpec, FormatError> {
        if self.file.trim().is_empty() {
            return Err(err(format!("{p}/file"), "must not be empty"));
        }
        let format = FormatKind::from_name(&self.format).map_err(|e| err(format!("{p}/format"), e.to_string()))?;
        let channels = self
            .channels
            .iter()
            .enumerate()
            .map(|(j, v)| {
                let cp = format!("{p}/channels/{j}");
                from_value::<ChannelDto>(v.clone(), &cp)?.to_spec(&cp)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let time_column = match &self.time_column {
            None | Some(Value::Null) => None,
            Some(Value::String(s)) => Some(ColumnRef::Name(s.clone())),
            Some(Value::Number(n)) => {
                Some(ColumnRef::Index(n.as_u64().ok_or_else(|| {
                    err(format!("{p}/time_column"), format!("{n} is not a non-negative integer index"))
                })? as usize))
            }
            Some(other) => {
                return Err(err(format!("{p}/time_column"), format!("{other} is neither a column name nor an index")));
            }
        };
        Ok(RecordingSpec {
            file: self.file.clone(),
            format,
            channels,
            sample_rate_hz: positive(self.sample_rate_hz, format!("{p}/sample_rate_hz"))?,
            time_column,
            meta: RecordingMeta {
                overhang_m: positive(self.overhang_m, format!("{p}/overhang_m"))?,
                sensor_from_tip_m: non_negative(self.sensor_from_tip_m, format!("{p}/sensor_from_tip_m"))?,
                impact_from_tip_m: non_negative(self.impact_from_tip_m, format!("{p}/impact_from_tip_m"))?,
                notes: self.notes.clone().unwrap_or_default(),
                chain: match &self.chain {
                    None => MeasurementChain::default(),
                    Some(v) => {
                        from_value::<ChainDto>(v.clone(), &format!("{p}/chain"))?.to_chain(&format!("{p}/chain"))?
                    }
                },
            },
        })
    }
}

impl OptionsDto {
    /// Applies the given fields over the defaults.
    pub fn to_options(&self) -> Result<AnalysisOptions, FormatError> {
        let mut o = AnalysisOptions::default();
        if let Some(k) = &self.kind {
            o.kind = match k.as_str() {
                "auto" => AnalysisKind::Auto,
                "impact" => AnalysisKind::Impact,
                "free_decay" => AnalysisKind::FreeDecay,
                "cutting" => AnalysisKind::Cutting,
                other => {
                    return Err(err("/options/kind", format!("'{other}' (auto, impact, free_decay, cutting)")));
                }
            };
        }
        if let Some([lo, hi]) = self.frequency_range_hz {
            if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi > lo) {
                return Err(err("/options/frequency_range_hz", format!("[{lo}, {hi}] needs 0 <= low < high")));
            }
            o.frequency_range_hz = Some((lo, hi));
        }
        if let Some(m) = self.max_modes {
            if m == 0 || m > 50 {
                return Err(err("/options/max_modes", format!("{m} must be between 1 and 50")));
            }
            o.max_modes = m;
        }
        if let Some(v) = non_negative(self.min_prominence_db, "/options/min_prominence_db".into())? {
            o.min_prominence_db = v;
        }
        if let Some(w) = &self.spectrum_window {
            o.spectrum_window = match w.as_str() {
                "none" => SpectrumWindow::None,
                "hann" => SpectrumWindow::Hann,
                other => {
                    return Err(err("/options/spectrum_window", format!("'{other}' (none, hann)")));
                }
            };
        }
        if let Some(z) = self.zero_pad_factor {
            if z == 0 || z > 64 {
                return Err(err("/options/zero_pad_factor", format!("{z} must be between 1 and 64")));
            }
            o.zero_pad_factor = z;
        }
        if let Some(b) = self.require_force {
            o.require_force = b;
        }
        if let Some(v) = fraction(self.trigger_fraction, "/options/trigger_fraction".into())? {
            o.trigger_fraction = v;
        }
        if let Some(v) = fraction(self.double_hit_fraction, "/options/double_hit_fraction".into())? {
            o.double_hit_fraction = v;
        }
        if let Some(v) = non_negative(self.min_pretrigger_s, "/options/min_pretrigger_s".into())? {
            o.min_pretrigger_s = v;
        }
        if let Some(e) = &self.exponential_window {
            o.exponential_window = match e {
                Value::String(s) if s == "auto" => ExponentialWindow::Auto { end_value: 0.01 },
                Value::String(s) if s == "off" => ExponentialWindow::Off,
                Value::Number(n) => match n.as_f64() {
                    Some(tau_s) if tau_s.is_finite() && tau_s > 0.0 => ExponentialWindow::TimeConstant { tau_s },
                    _ => {
                        return Err(err("/options/exponential_window", format!("time constant {n} must be > 0 s")));
                    }
                },
                other => {
                    return Err(err(
                        "/options/exponential_window",
                        format!("{other}: use \"auto\", \"off\" or a time constant in s"),
                    ));
                }
            };
        }
        if let Some(v) = fraction(self.min_coherence, "/options/min_coherence".into())? {
            o.min_coherence = v;
        }
        if let Some(v) = positive(self.half_power_min_bins, "/options/half_power_min_bins".into())? {
            o.half_power_min_bins = v;
        }
        if let Some(b) = self.parametric_fit {
            o.parametric_fit = b;
        }
        if let Some(v) = positive(self.cutting_threshold_rms_m_s2, "/options/cutting_threshold_rms_m_s2".into())? {
            o.cutting_threshold_rms_m_s2 = v;
        }
        if let Some(m) = self.max_plot_points {
            if m < 16 {
                return Err(err("/options/max_plot_points", format!("{m} must be >= 16")));
            }
            o.max_plot_points = m;
        }
        if let Some(v) = fraction(self.significance_level, "/options/significance_level".into())? {
            o.amplitude_dependence.significance_level = v;
        }
        if let Some(v) = positive(self.cycles_per_window, "/options/cycles_per_window".into())? {
            o.amplitude_dependence.cycles_per_window = v;
            // windows shorter than the default minimum asked for: the minimum follows unless it is given too
            let a = &mut o.amplitude_dependence;
            a.min_cycles_per_window = a.min_cycles_per_window.min(v);
        }
        if let Some(v) = positive(self.min_cycles_per_window, "/options/min_cycles_per_window".into())? {
            o.amplitude_dependence.min_cycles_per_window = v;
        }
        let a = &o.amplitude_dependence;
        if a.min_cycles_per_window > a.cycles_per_window {
            return Err(err(
                "/options/min_cycles_per_window",
                format!("{} must not exceed cycles_per_window ({})", a.min_cycles_per_window, a.cycles_per_window),
            ));
        }
        if let Some(v) = fraction(self.false_alarm_rate, "/options/false_alarm_rate".into())? {
            o.false_alarm_rate = v;
        }
        Ok(o)
    }
}

/// Parses and validates a manifest JSON text.
pub fn parse_manifest(json: &str) -> Result<Manifest, FormatError> {
    let top: ManifestDto = serde_json::from_str(json).map_err(|e| err("", e.to_string()))?;
    if top.recordings.is_empty() {
        return Err(err("/recordings", "at least one recording is required"));
    }
    let recordings = top
        .recordings
        .into_iter()
        .enumerate()
        .map(|(i, v)| {
            let p = format!("/recordings/{i}");
            from_value::<RecordingDto>(v, &p)?.to_spec(&p)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let options = match top.options {
        None | Some(Value::Null) => AnalysisOptions::default(),
        Some(v) => from_value::<OptionsDto>(v, "/options")?.to_options()?,
    };
    Ok(Manifest { bar: top.bar, clamp: top.clamp, recordings, options })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::signal::Quantity;

    const GOOD: &str = r#"{
      "bar": {"diameter_m": 0.02}, "clamp": null,
      "recordings": [
        {"file": "a.csv", "format": "csv", "time_column": "time_s",
         "channels": [{"column": "force_N", "quantity": "force", "unit": "N"},
                      {"index": 2, "quantity": "acceleration", "unit": "g", "calibration": 2.0}],
         "overhang_m": 0.3, "notes": "first"}
      ],
      "options": {"kind": "impact", "frequency_range_hz": [50, 5000], "exponential_window": 0.2}
    }"#;

    #[test]
    fn good_manifest() {
        let m = parse_manifest(GOOD).unwrap();
        assert_eq!(m.bar["diameter_m"], 0.02);
        let r = &m.recordings[0];
        assert_eq!(r.format, FormatKind::Csv);
        assert_eq!(r.channels[1].quantity, Quantity::Acceleration);
        assert_eq!(r.channels[1].unit_scale_to_si, 9.80665);
        assert_eq!(r.channels[1].calibration, 2.0);
        assert_eq!(r.meta.overhang_m, Some(0.3));
        assert_eq!(m.options.kind, AnalysisKind::Impact);
        assert_eq!(m.options.exponential_window, ExponentialWindow::TimeConstant { tau_s: 0.2 });
    }

    #[test]
    fn errors_carry_json_pointers() {
        let cases = [
            (GOOD.replace("\"unit\": \"g\"", "\"unit\": \"gee\""), "/recordings/0/channels/1/unit"),
            (GOOD.replace("\"unit\": \"N\"", "\"unit\": \"g\""), "/recordings/0/channels/0/unit"),
            (GOOD.replace("\"format\": \"csv\"", "\"format\": \"xlsx\""), "/recordings/0/format"),
            (GOOD.replace("\"overhang_m\": 0.3", "\"overhang_m\": -1"), "/recordings/0/overhang_m"),
            (GOOD.replace("\"notes\"", "\"nots\""), "/recordings/0"),
            (GOOD.replace("[50, 5000]", "[5000, 50]"), "/options/frequency_range_hz"),
            (GOOD.replace("\"kind\": \"impact\"", "\"kind\": \"hammer\""), "/options/kind"),
            (GOOD.replace("{\"index\": 2, ", "{"), "/recordings/0/channels/1/column"),
            (
                GOOD.replace("\"exponential_window\"", "\"min_cycles_per_window\": 20, \"exponential_window\""),
                "/options/min_cycles_per_window",
            ),
            (
                GOOD.replace("\"exponential_window\"", "\"min_cycles_per_window\": 0, \"exponential_window\""),
                "/options/min_cycles_per_window",
            ),
        ];
        for (json, pointer) in cases {
            let e = parse_manifest(&json).unwrap_err();
            match &e {
                FormatError::Manifest { pointer: p, .. } => assert_eq!(p, pointer, "{e}"),
                other => panic!("{other}"),
            }
        }
        // short windows alone: the minimum follows them
        let short = GOOD.replace("\"exponential_window\"", "\"cycles_per_window\": 1.5, \"exponential_window\"");
        let a = parse_manifest(&short).unwrap().options.amplitude_dependence;
        assert_eq!((a.cycles_per_window, a.min_cycles_per_window), (1.5, 1.5));
    }
}
