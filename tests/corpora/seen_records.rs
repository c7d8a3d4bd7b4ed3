//! Known answers on *seen* blind sets (the sixth run's and later ones, read after their runs): what later freezes
//! changed, checked on the sets that showed the need. The sets are regenerated from their seeds by the blind generator
//! (deterministic); single records are analysed through the job path (`recording_analysis`, as `boresim analyze` runs
//! it), whole sets reconciled as the corpus does. The truth is the generator's own (`truth.json`).

use crate::blind;

use boresim::documents::recordings::DirResolver;
use boresim::documents::{JobDocument, JobResultDoc, to_spec};
use boresim::jobs;
use boresim::physics::{NeverCancel, NoProgress};
use serde_json::{Value, json};

/// Analyse `file` of the blind set (`seed`, `effect`) and return its analysis document.
fn analyse(seed: u64, effect: &'static str, file: &str) -> Value {
    let dir = tempfile::tempdir().expect("temp dir");
    blind::generate_set(seed, &blind::SetKind::Effect(effect), dir.path()).expect("blind set");
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("manifest.json")).unwrap()).unwrap();
    let m = &manifest["measurement"];
    let lp = &m["anti_alias"];
    let rec = manifest["recordings"].as_array().unwrap().iter().find(|r| r["file"] == file).expect("record");
    let job = json!({
        "kind": "recording_analysis",
        "recordings": [{
            "file": file,
            "format": "csv",
            "time_column": "time_s",
            "channels": [
                {"column": "force_N", "quantity": "force", "unit": "N"},
                {"column": "accel_m_s2", "quantity": "acceleration", "unit": "m/s2"}
            ],
            "overhang_m": rec["overhang_m"],
            "sensor_from_tip_m": m["sensor_position_from_tip_m"],
            "impact_from_tip_m": m["impact_position_from_tip_m"],
            "chain": {"lowpass": {"corner_hz": lp["corner_Hz"], "order": lp["order"], "type": lp["type"],
                                  "channels": lp["channels"]}}
        }]
    });
    let doc: JobDocument = serde_json::from_value(job).expect("job document");
    let files = DirResolver(dir.path().to_path_buf());
    let spec = to_spec(&doc, &files).map_err(|e| format!("{} ({})", e.reason, e.pointer)).expect("spec");
    let out = jobs::run(&spec, &NoProgress, &NeverCancel).expect("analysis");
    let v = serde_json::to_value(JobResultDoc::from(&out)).unwrap();
    v["recordings"][0].clone()
}

fn mode_frequencies(a: &Value) -> Vec<f64> {
    a["modes"].as_array().unwrap().iter().map(|m| m["frequency_hz"]["value"].as_f64().unwrap()).collect()
}

#[test]
fn a_weak_line_the_time_domain_does_not_see_is_not_a_mode() {
    // Timoshenko set 6670397023079860691, L/D 8.54: true modes 498.1 and 3069.6 Hz (truth.json); a 1.1x, 1.2 Hz
    // wide, undecayed line at 2518 Hz passed the spectral test and was explained by a sensor resonance
    let a = analyse(6670397023079860691, "timoshenko", "LD8.54_hit1.csv");
    let f = mode_frequencies(&a);
    assert!(f.iter().any(|&x| (x / 498.15 - 1.0).abs() < 1e-3), "{f:?}");
    assert!(f.iter().all(|&x| (x / 2518.2 - 1.0).abs() > 0.01), "the noise line is a mode: {f:?}");
    let rejected = a["rejected_lines"].as_array().unwrap();
    assert!(
        rejected.iter().any(|r| (r["frequency_hz"].as_f64().unwrap() / 2518.2 - 1.0).abs() < 1e-3
            && r["reason"].as_str().unwrap().contains("not seen in the time domain")),
        "{rejected:?}"
    );
}

#[test]
fn mirrored_sidebands_of_a_soft_friction_hit_are_one_mode() {
    // dry-friction set 12456814349781335540, the soft repeat hit at L/D 7.43: the decay was fitted as 662/667/672 Hz
    // (sidebands 5 Hz either side, conjugate, opposing the main line), which trapped the calibration at half the
    // true bushing modulus
    let a = analyse(12456814349781335540, "amplitude_dependent_damping", "LD7.43_hit2.csv");
    let f = mode_frequencies(&a);
    let near: Vec<f64> = f.iter().copied().filter(|&x| (x / 667.3 - 1.0).abs() < 0.03).collect();
    assert_eq!(near.len(), 1, "{f:?}");
    assert!((near[0] / 667.3 - 1.0).abs() < 2e-3, "{near:?}");
    let warned = a["warnings"].as_array().unwrap().iter().any(|w| w.to_string().contains("not exponential"));
    assert!(warned, "{:?}", a["warnings"]);
}

/// Reconcile the whole blind set (`seed`, `effect`) as the corpus does.
fn reconcile_set(seed: u64, effect: &'static str) -> crate::support::scoring::Outcome {
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = blind::generate_set(seed, &blind::SetKind::Effect(effect), dir.path()).expect("blind set");
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("manifest.json")).unwrap()).unwrap();
    let files = DirResolver(dir.path().to_path_buf());
    crate::support::scoring::run_job(
        truth.effect.clone(),
        seed,
        truth.form.clone(),
        crate::support::adapter::reconcile_job(&manifest, ""),
        &files,
        std::time::Instant::now(),
    )
}

#[test]
fn a_direction_check_off_the_bars_range_does_not_fail_the_job() {
    // clamp-mouth-spring set 5662557242915455472 of the seventh blind run failed as a job: the direction check put a
    // candidate's fitted mouth land (hundreds of times the modulus) on the baseline calibrated at its bound, a
    // Winkler modulus of 4e15 N/m² that the bar rejects; that check is now skipped, and the job answers
    let out = reconcile_set(5662557242915455472, "clamp_mouth_spring");
    assert!(out.error.is_none(), "{:?}", out.error);
}

#[test]
fn hits_of_one_configuration_are_matched_together() {
    // machine-base set 16055589084737910407 of the ninth blind run (housing 2.13 kg at 1482 Hz): the soft hit at
    // L/D 9.99 shows one mode fewer than the hard hit, was solved for one mode fewer, so the two were not pooled and
    // its 22.4 kHz mode went to the 13.8 kHz model mode (chi2/n 1.6e4 at the true housing, missed); solved for the
    // same modes, the hits are matched together and the housing is named
    let out = reconcile_set(16055589084737910407, "machine_base_mode");
    assert!(out.error.is_none(), "{:?}", out.error);
    assert_eq!(out.chosen, vec!["machine_base_mode".to_string()], "{}", out.verdict);
}
