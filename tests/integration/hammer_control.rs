//! The public control set `tests/data/hammer-ld3-9-control/` (a copy of `shared/data/hammer-ld3-9-control/`): nine
//! hammer records of the thesis bar at L/D 3…9 recorded the way the thesis recorded (12.8 kHz, 1 s, 4.5 kHz 8th-order
//! low-pass on both channels, accelerometer 20 mm behind the tip), generated from exactly the thesis model
//! (k = 1.1e11 N/m²) with damping that differs per overhang and **no concealed effect** (its README gives the truth).
//!
//! Asserted (issue 11, Done when 1), through the same documents a user runs (`boresim analyze`, `boresim reconcile`):
//! * the analysis finds f1 at every overhang within 0.1 % of the README's values (L/D 3 included, where the mode
//!   decays in about 25 samples), f2 at L/D 7–9 within 0.1 %, ζ within 5 % of the README's, and no other mode;
//! * reconciled against the thesis model with the bushing modulus uncertain (believed 4.25e10), damping per
//!   configuration: **no missing physics**, χ²/n < 3, k within 5 % of 1.1e11 N/m².

use std::path::PathBuf;

use boresim::documents::recordings::DirResolver;
use boresim::documents::{JobDocument, JobResultDoc, to_spec};
use boresim::jobs;
use boresim::physics::{NeverCancel, NoProgress};
use serde_json::Value;

/// README table: L/D, f1 [Hz], f2 [Hz] (in the band below 5 kHz), ζ.
const TRUTH: [(u32, f64, Option<f64>, f64); 7] = [
    (3, 3247.64, None, 0.025),
    (4, 2029.24, None, 0.02),
    (5, 1386.24, None, 0.01),
    (6, 1006.43, None, 0.0055),
    (7, 763.667, Some(4755.35), 0.0045),
    (8, 599.177, Some(3738.41), 0.0033),
    (9, 482.616, Some(3014.87), 0.0035),
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(doc_path: PathBuf) -> Value {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&doc_path).unwrap()).unwrap();
    if v.get("kind").is_none() {
        v["kind"] = "recording_analysis".into();
    }
    let doc: JobDocument = serde_json::from_value(v).unwrap();
    let dir = doc_path.parent().unwrap().to_path_buf();
    let spec = to_spec(&doc, &DirResolver(dir)).unwrap_or_else(|e| panic!("{} ({})", e.reason, e.pointer));
    let out = jobs::run(&spec, &NoProgress, &NeverCancel).unwrap();
    serde_json::to_value(JobResultDoc::from(&out)).unwrap()
}

#[test]
fn control_set_modes_are_found_at_every_overhang_and_nothing_else() {
    let v = run(root().join("tests/data/hammer-ld3-9-control/analysis.json"));
    for r in v["recordings"].as_array().unwrap() {
        let file = r["file"].as_str().unwrap();
        let ld: u32 = file[2..3].parse().unwrap();
        let (_, f1, f2, zeta) = TRUTH.iter().find(|t| t.0 == ld).copied().unwrap();
        let modes = r["modes"].as_array().unwrap();
        let found: Vec<(f64, f64)> = modes
            .iter()
            .map(|m| {
                (
                    m["frequency_hz"]["value"].as_f64().unwrap(),
                    m["damping"]["modal_fit"]["damping_ratio"].as_f64().unwrap(),
                )
            })
            .collect();
        println!("{file}: {found:?}");
        let expected: Vec<f64> = std::iter::once(f1).chain(f2).collect();
        assert_eq!(found.len(), expected.len(), "{file}: modes {found:?}, expected {expected:?}");
        for ((f, z), e) in found.iter().zip(&expected) {
            assert!((f / e - 1.0).abs() < 1e-3, "{file}: {f} Hz vs {e} Hz");
            assert!((z / zeta - 1.0).abs() < 0.05, "{file}: ζ {z} vs {zeta}");
        }
    }
}

#[test]
fn control_set_reconciles_to_no_missing_physics() {
    let v = run(root().join("examples/reconcile/hammer_control.json"));
    println!("verdict: {}", v["verdict"]);
    let b = &v["baseline"];
    let chi2_n = b["chi2"].as_f64().unwrap() / b["n_features"].as_f64().unwrap();
    let k = b["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "clamp.winkler_modulus_n_m2")
        .and_then(|p| p["value"].as_f64())
        .unwrap();
    println!("chi2/n = {chi2_n:.3}, k = {k:.4e}");
    assert!(v["chosen"].as_array().unwrap().is_empty(), "a missing physics was claimed: {}", v["verdict"]);
    assert!(v["ambiguous_with"].as_array().unwrap().is_empty());
    assert!(v["verdict"].as_str().unwrap().starts_with("No missing physics"), "{}", v["verdict"]);
    assert!(chi2_n < 3.0, "chi2/n = {chi2_n}");
    assert!((k / 1.1e11 - 1.0).abs() < 0.05, "k = {k}");
    assert!(v["skipped"].as_array().unwrap().is_empty());
}
