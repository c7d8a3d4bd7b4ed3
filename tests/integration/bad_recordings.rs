//! One table of bad recordings: each must give an error or a warning that names the
//! problem. The table prints every message (run with `--nocapture`) so they can be reviewed.

use crate::common;

use boresim::documents::manifest::parse_manifest;
use boresim::formats::csv_reader::{CsvOptions, TimeSpec, read_csv};
use boresim::formats::cutpro_frf::read_cutpro_frf;
use boresim::formats::lvm::{LvmOptions, read_lvm};
use boresim::formats::npy::{NpyLayout, parse_npy, write_npy_f64};
use boresim::formats::uff::read_uff58;
use boresim::formats::wav::{WavOptions, read_wav};
use boresim::formats::{ChannelSpec, ColumnRef, FormatKind, Limits};
use boresim::physics::signal::{
    AnalysisOptions, Channel, IrregularSeries, Quantity, Recording, RecordingData, RecordingMeta, ResampleOptions,
    TimeSeries, analyze_recording, resample_uniform,
};
use common::synth::{MODES, SynthSpec, generate};

/// Error text, or the warnings' text joined, of an outcome.
fn text<T, E: std::fmt::Display>(r: Result<T, E>) -> String {
    match r {
        Ok(_) => "OK (no error)".into(),
        Err(e) => e.to_string(),
    }
}

fn analysis_text(rec: Recording, opts: AnalysisOptions) -> String {
    match analyze_recording(&rec, &opts) {
        Ok(a) => a.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>().join(" | "),
        Err(e) => e.to_string(),
    }
}

fn rec(channels: Vec<Channel>, fs: f64) -> Recording {
    Recording {
        name: "bad".into(),
        data: RecordingData::TimeSeries(TimeSeries::new(fs, 0.0, channels).unwrap()),
        meta: RecordingMeta::default(),
    }
}

fn hammer(spec: &SynthSpec) -> (Vec<f64>, Vec<f64>) {
    generate(&MODES, spec)
}

fn opts() -> AnalysisOptions {
    AnalysisOptions {
        frequency_range_hz: Some((50.0, 5500.0)),
        max_modes: 3,
        parametric_fit: false,
        ..AnalysisOptions::default()
    }
}

fn npy_header(descr: &str, shape: &str, body: &[u8]) -> Vec<u8> {
    let header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}\n");
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(body);
    out
}

/// (name, case producing the error or warning text, substring that must appear).
type Case = (&'static str, Box<dyn Fn() -> String>, &'static str);

#[test]
fn bad_recordings_table() {
    let csv = |s: &str, o: &CsvOptions| text(read_csv(s.as_bytes(), o));
    let cases: Vec<Case> = vec![
        (
            "wrong units string",
            Box::new(|| text(ChannelSpec::new(ColumnRef::Index(1), Quantity::Acceleration, "furlong/s2"))),
            "unit 'furlong/s2': unknown unit",
        ),
        (
            "unit of the wrong quantity",
            Box::new(|| text(ChannelSpec::new(ColumnRef::Index(1), Quantity::Force, "g"))),
            "is a unit of acceleration, but the channel is force",
        ),
        ("empty file", Box::new(move || csv("", &CsvOptions::default())), "csv: file is empty"),
        (
            "NaN inside",
            Box::new(move || csv("time_s,accel_g\n0,1\n0.001,NaN\n0.002,1\n", &CsvOptions::default())),
            "line 3, column 'accel_g': value is NaN or infinite",
        ),
        (
            "non-monotonic time",
            Box::new(move || csv("time_s,accel_g\n0,1\n0.002,1\n0.001,1\n", &CsvOptions::default())),
            "time stamps must strictly increase: line 4",
        ),
        (
            "mismatched channel count",
            Box::new(move || csv("time_s,force_N,accel_g\n0,1,2\n0.001,1\n", &CsvOptions::default())),
            "line 3 has 2 fields, expected 3",
        ),
        ("unsupported format", Box::new(|| text(FormatKind::from_name("xlsx"))), "unsupported format 'xlsx'"),
        (
            "too large",
            Box::new(move || {
                let body: String = (0..20).map(|i| format!("{},{}\n", i as f64 * 1e-3, i)).collect();
                let o = CsvOptions { limits: Limits { max_samples: 10, max_channels: 4 }, ..CsvOptions::default() };
                csv(&format!("time_s,accel_g\n{body}"), &o)
            }),
            "more than the limit of 10",
        ),
        (
            "zero sample rate",
            Box::new(move || {
                csv("accel_g\n1\n2\n", &CsvOptions { time: TimeSpec::SampleRate(0.0), ..CsvOptions::default() })
            }),
            "sample rate 0 Hz is invalid",
        ),
        (
            "negative sample rate",
            Box::new(move || {
                csv("accel_g\n1\n2\n", &CsvOptions { time: TimeSpec::SampleRate(-12800.0), ..CsvOptions::default() })
            }),
            "sample rate -12800 Hz is invalid",
        ),
        (
            "single sample",
            Box::new(|| {
                analysis_text(rec(vec![Channel::new("accel", Quantity::Acceleration, 1.0, vec![0.5])], 12800.0), opts())
            }),
            "channel 'accel': 1 samples, at least 64 needed",
        ),
        (
            "all-zero signal",
            Box::new(|| {
                analysis_text(
                    rec(vec![Channel::new("accel", Quantity::Acceleration, 1.0, vec![0.0; 4096])], 12800.0),
                    opts(),
                )
            }),
            "channel 'accel' is all zero / constant",
        ),
        (
            "missing header column",
            Box::new(move || {
                let o = CsvOptions {
                    channels: vec![
                        ChannelSpec::new(ColumnRef::Name("accel_g".into()), Quantity::Acceleration, "g").unwrap(),
                    ],
                    ..CsvOptions::default()
                };
                csv("time_s,force_N\n0,1\n0.001,2\n0.002,3\n", &o)
            }),
            "column 'accel_g' not found (available: time_s, force_N)",
        ),
        (
            "truncated npy",
            Box::new(|| {
                let mut b = write_npy_f64(&[2, 100], &vec![0.5; 200]).unwrap();
                b.truncate(b.len() - 100);
                text(parse_npy(&b, &Limits::default()))
            }),
            "npy: truncated: data of shape [2, 100] <f8 needs 1600 bytes, only 1500 present",
        ),
        (
            "bad npy dtype",
            Box::new(|| text(parse_npy(&npy_header("<c16", "(4,)", &[0; 64]), &Limits::default()))),
            "unsupported dtype '<c16'",
        ),
        (
            "NaN in npy",
            Box::new(|| {
                text(parse_npy(
                    &write_npy_f64(&[2, 3], &[0.0, 1.0, 2.0, 3.0, 4.0, f64::NAN]).unwrap(),
                    &Limits::default(),
                ))
            }),
            "element (1, 2) is NaN or infinite",
        ),
        (
            "npy without time row or rate",
            Box::new(|| {
                let a = parse_npy(&write_npy_f64(&[2, 3], &[0.0; 6]).unwrap(), &Limits::default()).unwrap();
                text(a.to_sampled(&NpyLayout {
                    signals_are_rows: true,
                    time_signal: None,
                    sample_rate_hz: None,
                    channels: vec![ChannelSpec::new(ColumnRef::Index(1), Quantity::Acceleration, "g").unwrap()],
                }))
            }),
            "no time signal and no sample rate given",
        ),
        (
            "lvm without header end",
            Box::new(|| {
                text(read_lvm("LabVIEW Measurement\t\nWriter_Version\t2\nSeparator\tTab\n", &LvmOptions::default()))
            }),
            "no '***End_of_Header***' line closing the file header",
        ),
        (
            "lvm with unknown unit",
            Box::new(|| {
                text(read_lvm(
                    "LabVIEW Measurement\t\n***End_of_Header***\t\nY_Unit_Label\tVolts\t\n***End_of_Header***\t\nX_Value\tCh\n0\t1\n0.1\t2\n0.2\t3\n",
                    &LvmOptions::default(),
                ))
            }),
            "Y_Unit_Label of channel 'Ch' is not a known unit",
        ),
        (
            "UFF with wrong dataset number",
            Box::new(|| {
                text(read_uff58(b"    -1\n  2411\n         1         0         0\n    -1\n", &Limits::default()))
            }),
            "no dataset 58 found (datasets present: 2411)",
        ),
        (
            "UFF truncated inside the header",
            Box::new(|| text(read_uff58(b"    -1\n    58\nid1\nid2\n", &Limits::default()))),
            "file ends inside header record 3",
        ),
        (
            "frf with non-numeric line",
            Box::new(|| text(read_cutpro_frf("# f re im\n10 1e-6 -1e-6\n20 abc -1e-6\n", &Limits::default()))),
            "line 3, column 'real_m_per_n': 'abc' is not a number",
        ),
        (
            "frf with decreasing frequency",
            Box::new(|| text(read_cutpro_frf("20 1e-6 -1e-6\n10 1e-6 -1e-6\n", &Limits::default()))),
            "frequency 10 Hz does not increase",
        ),
        (
            "wav that is not a wav",
            Box::new(|| {
                text(read_wav(
                    b"RIFF\x10\x00\x00\x00WAVEjunk",
                    &WavOptions {
                        channels: vec![ChannelSpec::new(ColumnRef::Index(0), Quantity::Force, "N").unwrap()],
                        full_scale_v: 1.0,
                        limits: Limits::default(),
                    },
                ))
            }),
            "wav:",
        ),
        (
            "manifest with bad unit",
            Box::new(|| {
                text(parse_manifest(
                    r#"{"recordings":[{"file":"a.csv","format":"csv","channels":[{"column":"a","quantity":"acceleration","unit":"m/s3"}]}]}"#,
                ))
            }),
            "manifest /recordings/0/channels/0/unit: unit 'm/s3'",
        ),
        (
            "force channel missing when H1 requested",
            Box::new(|| {
                let (_, a) = hammer(&SynthSpec::acceptance(1.0));
                analysis_text(
                    rec(vec![Channel::new("accel", Quantity::Acceleration, 1.0, a)], 12800.0),
                    AnalysisOptions { require_force: true, ..opts() },
                )
            }),
            "force channel missing: H1/H2 estimation",
        ),
        (
            "clipped signal",
            Box::new(|| {
                let (_, a) = hammer(&SynthSpec::acceptance(1.0));
                let max = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let clipped: Vec<f64> = a.iter().map(|v| v.clamp(-0.4 * max, 0.4 * max)).collect();
                analysis_text(rec(vec![Channel::new("accel", Quantity::Acceleration, 1.0, clipped)], 12800.0), opts())
            }),
            "Clipping [accel]",
        ),
        (
            "double hit",
            Box::new(|| {
                let mut s = SynthSpec::acceptance(1.0);
                s.hits = vec![(0.02, 200.0), (0.045, 80.0)];
                let (f, a) = hammer(&s);
                analysis_text(
                    rec(
                        vec![
                            Channel::new("force", Quantity::Force, 1.0, f),
                            Channel::new("accel", Quantity::Acceleration, 1.0, a),
                        ],
                        12800.0,
                    ),
                    opts(),
                )
            }),
            "DoubleHit [force]: hit 0: second force pulse of 40 %",
        ),
        (
            "too-short pre-trigger",
            Box::new(|| {
                let mut s = SynthSpec::acceptance(1.0);
                s.hits = vec![(0.0002, 200.0)];
                let (f, a) = hammer(&s);
                analysis_text(
                    rec(
                        vec![
                            Channel::new("force", Quantity::Force, 1.0, f),
                            Channel::new("accel", Quantity::Acceleration, 1.0, a),
                        ],
                        12800.0,
                    ),
                    opts(),
                )
            }),
            "ShortPretrigger [force]",
        ),
        (
            "low coherence",
            Box::new(|| {
                // An unmeasured second impact 0.3-0.6 s after each measured one (varying delay): the
                // response is no longer a linear function of the measured force.
                let mut s = SynthSpec::acceptance(5.0);
                s.hits = (0..5).map(|k| (0.02 + k as f64, 200.0)).collect();
                let (f, _) = hammer(&s);
                let delay_s = [0.30, 0.37, 0.45, 0.52, 0.61];
                s.hits.extend((0..5).map(|k| (0.02 + delay_s[k] + k as f64, 160.0)));
                let (_, a) = hammer(&s);
                analysis_text(
                    rec(
                        vec![
                            Channel::new("force", Quantity::Force, 1.0, f),
                            Channel::new("accel", Quantity::Acceleration, 1.0, a),
                        ],
                        12800.0,
                    ),
                    opts(),
                )
            }),
            "LowCoherence [accel]: coherence 0.",
        ),
        (
            "irregular time stamps",
            Box::new(|| {
                let t: Vec<f64> = (0..500).map(|k| k as f64 * 1e-3 + if k > 250 { 0.02 } else { 0.0 }).collect();
                let y: Vec<f64> = t.iter().map(|x| (40.0 * x).sin()).collect();
                let s =
                    IrregularSeries { time_s: t, channels: vec![Channel::new("a", Quantity::Acceleration, 1.0, y)] };
                match resample_uniform(&s, &ResampleOptions::default()) {
                    Ok((_, w)) => w.iter().map(|w| w.to_string()).collect::<Vec<_>>().join(" | "),
                    Err(e) => e.to_string(),
                }
            }),
            "SamplingGap: gap of 21.00 ms at t = 0.2500 s",
        ),
    ];
    assert!(cases.len() >= 20, "only {} cases", cases.len());
    let mut failures = Vec::new();
    for (name, case, expected) in &cases {
        let got = case();
        println!("{name:<40} -> {got}");
        if !got.contains(expected) {
            failures.push(format!("{name}: expected '{expected}' in '{got}'"));
        }
    }
    assert!(failures.is_empty(), "{} cases failed:\n{}", failures.len(), failures.join("\n"));
    println!("{} bad recordings, all reported", cases.len());
}
