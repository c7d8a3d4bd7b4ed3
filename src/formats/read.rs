//! One entry point from (bytes, validated manifest entry) to a [`Recording`]: dispatches on
//! the format, applies the channel map, resamples irregular time stamps and returns the
//! warnings produced on the way (`IrregularSampling`, `SamplingGap`).

use super::RecordingSpec;
use super::csv_reader::{CsvOptions, TimeSpec, read_csv};
use super::cutpro_frf::read_cutpro_frf;
use super::lvm::{LvmOptions, read_lvm};
use super::npy::{NpyLayout, parse_npy};
use super::uff::{UffValues, read_uff58};
use super::wav::{WavOptions, read_wav};
use super::{ColumnRef, FormatError, FormatKind, Limits, SampledData};
use crate::physics::signal::{Recording, RecordingData, ResampleOptions, TimeSeries, Warning};

/// Reader settings not carried by the manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadOptions {
    pub limits: Limits,
    pub resample: ResampleOptions,
    /// WAV: volts at normalised full scale.
    pub full_scale_v: f64,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self { limits: Limits::default(), resample: ResampleOptions::default(), full_scale_v: 1.0 }
    }
}

/// Reads `bytes` as described by `spec` into a recording named `name`.
pub fn read_recording(
    name: &str,
    bytes: &[u8],
    spec: &RecordingSpec,
    options: &ReadOptions,
) -> Result<(Recording, Vec<Warning>), FormatError> {
    let sampled: SampledData = match spec.format {
        FormatKind::Csv => {
            let time = match (&spec.time_column, spec.sample_rate_hz) {
                (Some(c), _) => TimeSpec::Column { column: c.clone(), scale_to_s: 1.0 },
                (None, Some(r)) => TimeSpec::SampleRate(r),
                (None, None) => TimeSpec::Auto,
            };
            read_csv(
                bytes,
                &CsvOptions { time, channels: spec.channels.clone(), limits: options.limits, ..CsvOptions::default() },
            )?
        }
        FormatKind::Wav => SampledData::Uniform(read_wav(
            bytes,
            &WavOptions { channels: spec.channels.clone(), full_scale_v: options.full_scale_v, limits: options.limits },
        )?),
        FormatKind::Npy => {
            let arr = parse_npy(bytes, &options.limits)?;
            // A 2-D recording has far fewer signals than samples: the short axis is signals.
            let rows = arr.shape.len() == 2 && arr.shape[0] <= arr.shape[1];
            let time_signal = match &spec.time_column {
                Some(ColumnRef::Index(i)) => Some(*i),
                Some(ColumnRef::Name(n)) => {
                    return Err(FormatError::Invalid {
                        format: "npy",
                        reason: format!("time_column '{n}': npy signals are addressed by index"),
                    });
                }
                None => None,
            };
            arr.to_sampled(&NpyLayout {
                signals_are_rows: rows,
                time_signal,
                sample_rate_hz: spec.sample_rate_hz,
                channels: spec.channels.clone(),
            })?
        }
        FormatKind::Lvm => read_lvm(
            &String::from_utf8_lossy(bytes),
            &LvmOptions { channels: spec.channels.clone(), limits: options.limits },
        )?,
        FormatKind::Uff58 => {
            let sets = read_uff58(bytes, &options.limits)?;
            if let Some(frf_set) = sets.iter().find(|d| matches!(d.values, UffValues::Complex(_))) {
                return Ok((
                    Recording {
                        name: name.to_string(),
                        data: RecordingData::Frf(frf_set.to_frf()?),
                        meta: spec.meta.clone(),
                    },
                    Vec::new(),
                ));
            }
            let mut series: Vec<TimeSeries> = Vec::new();
            for (k, d) in sets.iter().enumerate() {
                if let Some(ch) = spec.channels.iter().find(|c| c.column == ColumnRef::Index(k)) {
                    let SampledData::Uniform(mut ts) = d.to_sampled()? else {
                        return Err(FormatError::Invalid {
                            format: "uff",
                            reason: format!("dataset {k} has uneven abscissa; not combinable"),
                        });
                    };
                    ts.channels[0] = ch.channel(&ts.channels[0].name, ts.channels[0].samples.clone());
                    series.push(ts);
                } else if spec.channels.is_empty() {
                    match d.to_sampled()? {
                        SampledData::Uniform(ts) => series.push(ts),
                        irregular if sets.len() == 1 => {
                            let (ts, w) = irregular.into_uniform(&options.resample)?;
                            return Ok((
                                Recording {
                                    name: name.to_string(),
                                    data: RecordingData::TimeSeries(ts),
                                    meta: spec.meta.clone(),
                                },
                                w,
                            ));
                        }
                        _ => {
                            return Err(FormatError::Invalid {
                                format: "uff",
                                reason: format!("dataset {k} has uneven abscissa; not combinable"),
                            });
                        }
                    }
                }
            }
            let first = series.first().cloned().ok_or_else(|| FormatError::Invalid {
                format: "uff",
                reason: "channel map selects no dataset".into(),
            })?;
            let mut ts = first.clone();
            for s in &series[1..] {
                if s.sample_rate_hz != first.sample_rate_hz || s.len() != first.len() {
                    return Err(FormatError::FieldCount {
                        format: "uff",
                        line: 0,
                        expected: first.len(),
                        found: s.len(),
                    });
                }
                ts.channels.extend(s.channels.iter().cloned());
            }
            SampledData::Uniform(ts)
        }
        FormatKind::CutproFrf => {
            let frf = read_cutpro_frf(&String::from_utf8_lossy(bytes), &options.limits)?;
            return Ok((
                Recording { name: name.to_string(), data: RecordingData::Frf(frf), meta: spec.meta.clone() },
                Vec::new(),
            ));
        }
    };
    let (ts, warnings) = sampled.into_uniform(&options.resample)?;
    Ok((Recording { name: name.to_string(), data: RecordingData::TimeSeries(ts), meta: spec.meta.clone() }, warnings))
}
