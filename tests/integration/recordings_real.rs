//! Real recordings (copied under `tests/data/real/`, provenance in each folder's README):
//! steel cantilever free decay (LabVIEW), aluminium strip MEMS decays at four overhangs
//! (irregular sampling, one saturated), and five hammer hits with force (pyFRF showcase).
//! Figures are printed (run with `--nocapture`) and the documented values asserted.

use boresim::formats::RecordingSpec;
use boresim::formats::read::{ReadOptions, read_recording};
use boresim::formats::{ChannelSpec, ColumnRef, FormatKind, read_path};
use boresim::physics::signal::{
    AnalysisOptions, Quantity, Recording, RecordingAnalysis, RecordingData, RecordingMeta, TimeSeries, WarningCode,
    analyze_recording,
};

fn data(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/real")).join(rel)
}

fn spec(format: FormatKind, channels: Vec<ChannelSpec>, time: Option<ColumnRef>) -> RecordingSpec {
    RecordingSpec {
        file: String::new(),
        format,
        channels,
        sample_rate_hz: None,
        time_column: time,
        meta: RecordingMeta::default(),
    }
}

fn print_analysis(a: &RecordingAnalysis) {
    println!(
        "== {} ({:?}), fs = {:?} Hz, start {:?} s, hits {}",
        a.name, a.kind, a.sample_rate_hz, a.analysis_start_s, a.hits
    );
    for m in &a.modes {
        let fmt = |d: &Option<boresim::physics::signal::DampingEstimate>| match d {
            Some(d) => {
                format!("{:.5}±{:.5}{}", d.damping_ratio, d.std_uncertainty, if d.valid { "" } else { "(invalid)" })
            }
            None => "-".into(),
        };
        println!(
            "  f = {:.4} ± {:.4} Hz (peak {:.4}, prom {:.1} dB) zeta: logdec {} | half-power {} | hilbert {} | parametric {}{}",
            m.frequency_hz.value,
            m.frequency_hz.std_uncertainty,
            m.peak_frequency_hz,
            m.prominence_db,
            fmt(&m.damping.log_decrement),
            fmt(&m.damping.half_power),
            fmt(&m.damping.hilbert_envelope),
            fmt(&m.damping.parametric),
            m.coherence_at_peak.map_or(String::new(), |c| format!(" coherence {c:.4}")),
        );
        if let Some(ad) = &m.amplitude_dependence {
            println!(
                "      amplitude dependence: slope {:.3e} ± {:.1e} per {}, p = {:.3}, significant = {}",
                ad.slope_per_unit, ad.slope_std_error, ad.amplitude_unit, ad.p_value, ad.significant
            );
        }
    }
    for w in &a.warnings {
        println!("  warning: {w}");
    }
}

fn closest(a: &RecordingAnalysis, f: f64) -> f64 {
    a.modes
        .iter()
        .map(|m| m.frequency_hz.value)
        .min_by(|x, y| (x - f).abs().total_cmp(&(y - f).abs()))
        .unwrap_or(f64::NAN)
}

#[test]
fn steel_cantilever_lvm_modes() {
    let bytes = read_path(&data("steel-cantilever-impulse/timeseries_data.lvm")).unwrap();
    let (rec, warnings) =
        read_recording("steel-cantilever", &bytes, &spec(FormatKind::Lvm, vec![], None), &ReadOptions::default())
            .unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let RecordingData::TimeSeries(ts) = &rec.data else { panic!() };
    println!(
        "steel: {} samples at {:.4} Hz (time column), unit scale {}",
        ts.len(),
        ts.sample_rate_hz,
        ts.channels[0].unit_scale_to_si
    );
    assert!((ts.sample_rate_hz - 1651.61).abs() < 0.05);
    assert_eq!(ts.channels[0].unit_scale_to_si, 9.80665);
    let opts = AnalysisOptions { frequency_range_hz: Some((2.0, 200.0)), max_modes: 6, ..AnalysisOptions::default() };
    let a = analyze_recording(&rec, &opts).unwrap();
    print_analysis(&a);
    for documented in [6.62, 41.4, 117.5] {
        let f = closest(&a, documented);
        println!("steel: documented {documented} Hz -> found {f:.3} Hz ({:+.2} %)", 100.0 * (f / documented - 1.0));
        assert!((f / documented - 1.0).abs() < 0.01, "{documented}: {f}");
    }
}

fn points_data() -> Vec<(u32, f64, u32)> {
    let text = std::fs::read_to_string(data("al-cantilever-overhang-mems/points_data.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().unwrap(), f[1].parse().unwrap(), f[2].parse().unwrap())
        })
        .collect()
}

#[test]
fn aluminium_strip_mems_first_mode() {
    let table = points_data();
    for length_cm in [30u32, 40, 50, 60] {
        let bytes = read_path(&data(&format!("al-cantilever-overhang-mems/L{length_cm}cm_ID2cm_adxl357.npy"))).unwrap();
        let accel = ChannelSpec::new(ColumnRef::Index(1), Quantity::Acceleration, "g").unwrap().with_name("accel_z");
        let (rec, warnings) = read_recording(
            &format!("L{length_cm}"),
            &bytes,
            &spec(FormatKind::Npy, vec![accel], Some(ColumnRef::Index(0))),
            &ReadOptions::default(),
        )
        .unwrap();
        let RecordingData::TimeSeries(ts) = &rec.data else { panic!() };
        println!("L{length_cm}: resampled to {:.2} Hz, {} samples; read warnings:", ts.sample_rate_hz, ts.len());
        for w in &warnings {
            println!("  {w}");
        }
        assert!(warnings.iter().any(|w| w.code == WarningCode::IrregularSampling));
        assert!(warnings.iter().any(|w| w.code == WarningCode::SamplingGap));
        assert!((ts.sample_rate_hz - 3994.6).abs() < 0.5);
        let f1 = table.iter().find(|r| r.0 == length_cm && r.2 == 1).unwrap().1;
        let f2 = table.iter().find(|r| r.0 == length_cm && r.2 == 2).unwrap().1;
        let opts = AnalysisOptions {
            frequency_range_hz: Some((0.6 * f1, 1.6 * f2)),
            max_modes: 4,
            ..AnalysisOptions::default()
        };
        let a = analyze_recording(&rec, &opts).unwrap();
        print_analysis(&a);
        let found1 = closest(&a, f1);
        let found2 = closest(&a, f2);
        println!(
            "L{length_cm}: mode 1 documented {f1} Hz found {found1:.3} Hz ({:+.2} %); mode 2 documented {f2} Hz closest {found2:.3} Hz ({:+.2} %)",
            100.0 * (found1 / f1 - 1.0),
            100.0 * (found2 / f2 - 1.0)
        );
        assert!((found1 / f1 - 1.0).abs() < 0.02, "L{length_cm}: {found1} vs {f1}");
        if length_cm == 30 {
            assert!(a.has_warning(WarningCode::Clipping), "L30 is saturated 0.10-0.47 s");
            assert!(a.analysis_start_s.unwrap() > 0.47);
        } else {
            assert!(!a.has_warning(WarningCode::Clipping));
        }
    }
}

#[test]
fn pyfrf_five_hammer_hits_h1() {
    let mut parts = Vec::new();
    for k in 1..=5 {
        let bytes = read_path(&data(&format!("pyfrf-hammer-impacts/measurements_{k}.npy"))).unwrap();
        let channels = vec![
            ChannelSpec::new(ColumnRef::Index(1), Quantity::Force, "N").unwrap().with_name("force"),
            ChannelSpec::new(ColumnRef::Index(2), Quantity::Acceleration, "m/s2").unwrap().with_name("response"),
        ];
        let (rec, warnings) = read_recording(
            &format!("hit{k}"),
            &bytes,
            &spec(FormatKind::Npy, channels, Some(ColumnRef::Index(0))),
            &ReadOptions::default(),
        )
        .unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let RecordingData::TimeSeries(ts) = rec.data else { panic!() };
        assert!((ts.sample_rate_hz - 25_600.0).abs() < 1e-6);
        parts.push(ts);
    }
    let all = TimeSeries::concatenate(&parts).unwrap();
    let rec =
        Recording { name: "pyfrf 5 hits".into(), data: RecordingData::TimeSeries(all), meta: RecordingMeta::default() };
    let opts = AnalysisOptions {
        frequency_range_hz: Some((20.0, 5000.0)),
        max_modes: 8,
        min_prominence_db: 10.0,
        ..AnalysisOptions::default()
    };
    let a = analyze_recording(&rec, &opts).unwrap();
    print_analysis(&a);
    assert_eq!(a.hits, 5);
    // The main peaks: the three largest receptance peaks.
    let mut by_amp: Vec<_> = a.modes.iter().collect();
    by_amp.sort_by(|x, y| y.amplitude.total_cmp(&x.amplitude));
    for m in by_amp.iter().take(3) {
        let c = m.coherence_at_peak.unwrap();
        println!("pyfrf main peak {:.2} Hz |H| {:.3e} m/N coherence {:.4}", m.peak_frequency_hz, m.amplitude, c);
        assert!(c >= 0.99, "coherence {c} at {} Hz", m.peak_frequency_hz);
    }
}

#[test]
fn steel_manifest_read_and_integration_to_displacement() {
    // The manifest path end to end: JSON -> validated spec -> reader -> analysis.
    let manifest = boresim::documents::manifest::parse_manifest(
        r#"{"bar": {"length_m": 0.759}, "recordings": [
              {"file": "steel-cantilever-impulse/timeseries_data.lvm", "format": "lvm",
               "channels": [{"column": "Acceleration", "quantity": "acceleration", "unit": "g"}],
               "overhang_m": 0.759, "notes": "free decay, no force"}],
            "options": {"frequency_range_hz": [2, 200], "max_modes": 6}}"#,
    )
    .unwrap();
    let spec = &manifest.recordings[0];
    let bytes = read_path(&data(&spec.file)).unwrap();
    let (rec, _) = read_recording("steel", &bytes, spec, &ReadOptions::default()).unwrap();
    assert_eq!(rec.meta.overhang_m, Some(0.759));
    let a = analyze_recording(&rec, &manifest.options).unwrap();
    assert!((closest(&a, 41.4) / 41.4 - 1.0).abs() < 0.01);
    // Thesis Figs. 10-12 procedure: acceleration -> velocity -> displacement with drift control
    // (cut-off at half the first mode). Check: over 3-8 s the displacement is dominated by
    // mode 1, so its RMS equals the mode-1 band of the acceleration divided by ω1².
    let RecordingData::TimeSeries(ts) = &rec.data else { panic!() };
    let fs = ts.sample_rate_hz;
    let acc = ts.channels[0].samples_si();
    let f1 = closest(&a, 6.62);
    let integ = boresim::physics::signal::integrate_acceleration(
        &acc,
        fs,
        0.5 * f1,
        boresim::physics::signal::IntegrationMethod::FrequencyDomain,
    )
    .unwrap();
    assert_eq!(integ.warnings[0].code, WarningCode::DriftRemoved);
    let band = boresim::physics::signal::Band::around(f1, 1.5, 1.0);
    let a1 = boresim::physics::signal::bandpass_zero_phase(&acc, fs, &[band]).unwrap();
    let (i0, i1) = ((3.0 * fs) as usize, (8.0 * fs) as usize);
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let w1 = 2.0 * std::f64::consts::PI * f1;
    let d_rms = rms(&integ.displacement_m[i0..i1]);
    let expected = rms(&a1[i0..i1]) / (w1 * w1);
    let peak_mm = 1e3 * integ.displacement_m.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    println!(
        "steel integration: peak displacement {peak_mm:.3} mm; RMS 3-8 s {:.4} mm vs mode-1 accel/ω² {:.4} mm",
        1e3 * d_rms,
        1e3 * expected
    );
    assert!((d_rms / expected - 1.0).abs() < 0.1);
}
