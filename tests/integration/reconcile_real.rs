//! Reconcile on real data (issue 7, "Done when" 2): the three example job documents of `examples/reconcile/`,
//! run through the same path as `boresim run` / `POST /v1/jobs` (job document → DTO with files resolved next to
//! the document → job → result document).
//!
//! * steel cantilever (`tests/data/real/steel-cantilever-impulse`, free decay, ideal clamped beam as baseline);
//! * aluminium strip at 4 overhangs (`tests/data/real/al-cantilever-overhang-mems`, ideal clamped beam);
//! * thesis Table 4 first frequencies with the Table 2/4 model (`tests/data/thesis/tables.json`).
//!
//! What is asserted is what the data say, checked against independent sources: the measured frequencies agree with
//! the ones the data sets' authors documented; the ideal baselines miss beyond noise; every report carries its
//! before/after SVG plots; and on Table 4 the direction of the shear (Timoshenko) effect, computed by the exact
//! modal solve, is opposite to the measured gap at L/D 3–4 — so the report must say the data contradict the shear
//! explanation. The reports are printed for the README (`-- --nocapture`).

use std::path::PathBuf;
use std::time::Instant;

use boresim::documents::recordings::DirResolver;
use boresim::documents::{JobDocument, JobResultDoc, to_spec};
use boresim::jobs;
use boresim::physics::beam::{BeamTheory, BoringBar, ModalSolution};
use boresim::physics::{NeverCancel, NoProgress};
use serde_json::Value;

fn examples() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/reconcile")
}

fn run_example(name: &str) -> Value {
    let t = Instant::now();
    let path = examples().join(format!("{name}.json"));
    let doc: JobDocument = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let spec =
        to_spec(&doc, &DirResolver(examples())).unwrap_or_else(|e| panic!("{name}: {} ({})", e.reason, e.pointer));
    assert_eq!(spec.kind(), "reconcile");
    let out = jobs::run(&spec, &NoProgress, &NeverCancel).unwrap();
    let v = serde_json::to_value(JobResultDoc::from(&out)).unwrap();
    println!("== {name} ({:.1} s)", t.elapsed().as_secs_f64());
    print_report(&v);
    v
}

fn print_report(v: &Value) {
    println!("verdict: {}", v["verdict"].as_str().unwrap());
    for f in v["findings"].as_array().unwrap() {
        println!("  finding: {}", f.as_str().unwrap());
    }
    let b = &v["baseline"];
    println!(
        "  baseline: chi2/n {:.2}, held-out RMS {}, params {}",
        b["chi2"].as_f64().unwrap() / b["n_features"].as_f64().unwrap(),
        b["heldout_rms"],
        b["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| format!("{}={:.4e}", p["name"], p["value"].as_f64().unwrap_or(f64::NAN)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for m in v["ranked"].as_array().unwrap().iter().take(5) {
        println!(
            "  ranked: {:<40} dBIC {:>10.1} held-out {:>8} gain {:>6} accepted {} | {}",
            m["label"].as_str().unwrap(),
            m["delta_bic"].as_f64().unwrap(),
            m["heldout_rms"].as_f64().map_or("-".into(), |x| format!("{x:.2}")),
            m["heldout_gain"].as_f64().map_or("-".into(), |x| format!("{x:.2}")),
            m["accepted"],
            m["explanation"].as_str().unwrap()
        );
    }
    for d in v["direction_checks"].as_array().unwrap() {
        println!("  direction: {} — {}", d["direction"].as_str().unwrap(), d["text"].as_str().unwrap());
    }
    for u in v["unexplained"].as_array().unwrap() {
        println!("  unexplained: {}", u.as_str().unwrap());
    }
    for c in v["comparisons"].as_array().unwrap() {
        println!(
            "  {} mode {}: measured {:.2} Hz, baseline {:.2}, after {:.2}",
            c["record"].as_str().unwrap(),
            c["mode"],
            c["measured_hz"].as_f64().unwrap(),
            c["baseline_hz"].as_f64().unwrap(),
            c["after_hz"].as_f64().unwrap()
        );
    }
}

/// Common to every report: the ideal baseline misses beyond noise, the miss is located, plots are SVG.
fn check_report(v: &Value) {
    assert_eq!(v["kind"], "reconcile");
    assert_eq!(v["baseline"]["consistent_with_noise"], false, "an ideal baseline explains real data within noise?");
    assert!(!v["findings"].as_array().unwrap().is_empty(), "the mismatch must be located");
    let plots = v["plots"].as_object().unwrap();
    assert!(plots.contains_key("frequency_vs_record") && plots.contains_key("frequency_error_vs_record"));
    for (name, svg) in plots {
        let s = svg.as_str().unwrap();
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"), "plot {name} is not an SVG document");
    }
    // a chosen explanation must have passed the acceptance rule against the baseline
    if let Some(chosen) = v["ranked"].as_array().unwrap().iter().find(|m| m["accepted"] == true) {
        assert!(chosen["heldout_gain"].as_f64().unwrap() > 2.0 && chosen["delta_bic"].as_f64().unwrap() > 10.0);
    }
}

fn measured(v: &Value, record: &str, mode: u64) -> f64 {
    v["comparisons"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["record"] == record && c["mode"] == mode)
        .and_then(|c| c["measured_hz"].as_f64())
        .unwrap_or_else(|| panic!("{record} mode {mode} not measured"))
}

#[test]
fn steel_cantilever_against_the_ideal_clamped_beam() {
    let v = run_example("steel_cantilever");
    check_report(&v);
    // the source documents 6.62 Hz, 41.4 Hz and 117.5 Hz from its own FFT of this impulse test
    for (mode, f) in [(1, 6.62), (2, 41.4), (3, 117.5)] {
        let m = measured(&v, "steel free decay", mode);
        assert!((m / f - 1.0).abs() < 0.02, "mode {mode}: {m} Hz vs documented {f} Hz");
    }
}

#[test]
fn aluminium_strip_against_the_ideal_clamped_beam() {
    let v = run_example("al_strip");
    check_report(&v);
    // the source's table of measured frequencies (points_data.csv): mode 1 at every overhang
    let table = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/real/al-cantilever-overhang-mems/points_data.csv"),
    )
    .unwrap();
    for line in table.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (cm, hz, mode): (u32, f64, u64) = (f[0].parse().unwrap(), f[1].parse().unwrap(), f[2].parse().unwrap());
        if mode == 1 {
            let m = measured(&v, &format!("L{cm}cm"), 1);
            assert!((m / hz - 1.0).abs() < 0.03, "L{cm}cm mode 1: {m} Hz vs documented {hz} Hz");
        }
    }
}

#[test]
fn thesis_table4_contradicts_the_shear_explanation() {
    let v = run_example("thesis_table4");
    check_report(&v);
    let tables: Value = serde_json::from_str(
        &std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/thesis/tables.json"))
            .unwrap(),
    )
    .unwrap();
    let t4 = &tables["table4_first_frequency_hz"];
    // the gap the thesis reports: measured above its model at L/D 3 and 4
    for (i, ld) in [3, 4].iter().enumerate() {
        let meas = t4["measured"][i].as_f64().unwrap();
        assert!((measured(&v, &format!("L/D {ld}"), 1) / meas - 1.0).abs() < 1e-9);
        assert!(meas > t4["model"][i].as_f64().unwrap() * 1.05, "Table 4 gap at L/D {ld}");
    }
    // independent of the report: shear + rotary inertia lowers the first frequency of the Table 4 bar at L/D 3
    let mut eb = BoringBar::thesis(3.0 * 0.016, 1.1e11);
    eb.bar.material.youngs_modulus_pa = 2.0e11;
    let mut timo = eb.clone();
    timo.theory = BeamTheory::Timoshenko;
    let f_eb = ModalSolution::solve(&eb.beam_model().unwrap(), 1).unwrap().modes()[0].frequency_hz;
    let f_ti = ModalSolution::solve(&timo.beam_model().unwrap(), 1).unwrap().modes()[0].frequency_hz;
    println!(
        "L/D 3, k = 1.1e11: Euler-Bernoulli {f_eb:.1} Hz, Timoshenko {f_ti:.1} Hz ({:+.1} %)",
        100.0 * (f_ti / f_eb - 1.0)
    );
    assert!(f_ti < f_eb);
    // so the report must say that the data contradict shear, and must not claim it as the explanation
    let shear = v["direction_checks"].as_array().unwrap().iter().find(|d| d["candidate"] == "timoshenko").unwrap();
    assert_eq!(shear["direction"], "contradicts", "{}", shear["text"]);
    assert!(!v["chosen"].as_array().unwrap().iter().any(|c| c == "timoshenko"));
    assert!(v["verdict"].as_str().unwrap().contains("contradict timoshenko"), "{}", v["verdict"]);
}

/// Bad input is a validation error naming the field as a JSON pointer, never a panic.
#[test]
fn bad_reconcile_documents_name_the_field() {
    let base: Value =
        serde_json::from_str(&std::fs::read_to_string(examples().join("thesis_table4.json")).unwrap()).unwrap();
    let steel: Value =
        serde_json::from_str(&std::fs::read_to_string(examples().join("steel_cantilever.json")).unwrap()).unwrap();
    type Edit = fn(&mut Value);
    let cases: Vec<(&str, Value, Edit, &str)> = vec![
        ("no records", base.clone(), |v| v["records"] = serde_json::json!([]), "/records"),
        ("unknown candidate", base.clone(), |v| v["candidates"] = serde_json::json!(["gremlins"]), "/candidates/0"),
        ("min > max", base.clone(), |v| v["uncertain"][0]["min"] = serde_json::json!(1e14), "/uncertain/0/max"),
        (
            "negative sigma",
            base.clone(),
            |v| v["records"][1]["measured"]["modes"][0]["frequency_std_hz"] = serde_json::json!(-1.0),
            "/records/1/measured/modes/0/frequency_std_hz",
        ),
        (
            "sensor off the bar",
            base.clone(),
            |v| v["records"][0]["sensor_from_tip_m"] = serde_json::json!(5.0),
            "/records/0/sensor_from_tip_m",
        ),
        (
            "unknown uncertain parameter",
            base.clone(),
            |v| v["uncertain"][0]["parameter"] = serde_json::json!("bar.colour"),
            "/uncertain/0/parameter",
        ),
        (
            "duplicate record name",
            base.clone(),
            |v| v["records"][1]["name"] = v["records"][0]["name"].clone(),
            "/records/1/name",
        ),
        (
            "missing recording file",
            steel.clone(),
            |v| v["records"][0]["recording"]["file"] = serde_json::json!("no/such/file.lvm"),
            "/records/0/recording/file",
        ),
    ];
    for (what, mut doc, edit, pointer) in cases {
        edit(&mut doc);
        let parsed: Result<JobDocument, _> = serde_json::from_value(doc);
        let err = match parsed {
            Ok(d) => match to_spec(&d, &DirResolver(examples())) {
                Ok(_) => panic!("{what}: accepted"),
                Err(e) => e,
            },
            Err(e) => panic!("{what}: rejected by the parser instead of validation: {e}"),
        };
        assert_eq!(err.pointer, pointer, "{what}: {}", err.reason);
    }
}
