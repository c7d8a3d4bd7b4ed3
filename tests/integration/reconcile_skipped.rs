//! One bad record never fails a reconcile job (issue 11, Done when 3).
//!
//! Records of the public control set (`tests/data/hammer-ld3-9-control/`, the thesis bar with no concealed effect)
//! are reconciled with one of them replaced by a record in which the hammer never hit (force and response are noise
//! only): the job succeeds, names the bad record in `skipped` with its reason, and still concludes no missing
//! physics from the usable ones. When every record is unusable the job fails, and its error names every record.

use std::path::{Path, PathBuf};

use boresim::documents::recordings::DirResolver;
use boresim::documents::{JobDocument, JobResultDoc, to_spec};
use boresim::jobs;
use boresim::physics::{NeverCancel, NoProgress};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The control job with only the named records kept, files made absolute.
fn control_job(keep: &[&str]) -> Value {
    let path = root().join("examples/reconcile/hammer_control.json");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let dir = path.parent().unwrap().to_path_buf();
    let records = v["records"].as_array_mut().unwrap();
    records.retain(|r| keep.contains(&r["name"].as_str().unwrap()));
    assert_eq!(records.len(), keep.len(), "every kept record exists in the example");
    for r in records.iter_mut() {
        let file = dir.join(r["recording"]["file"].as_str().unwrap());
        r["recording"]["file"] = file.canonicalize().unwrap().to_string_lossy().into_owned().into();
    }
    v
}

/// A record in which nothing was hit: the control set's sampling (12.8 kHz, 1 s), noise on both channels.
fn write_no_hit(path: &Path, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = String::from("time_s,force_N,accel_m_s2\n");
    for i in 0..12_800 {
        let n = |rng: &mut ChaCha8Rng| (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0;
        s.push_str(&format!("{:.6},{:.5},{:.5}\n", i as f64 / 12_800.0, 2e-3 * n(&mut rng), 0.5 * n(&mut rng)));
    }
    std::fs::write(path, s).unwrap();
}

fn run(job: Value) -> Result<Value, String> {
    let doc: JobDocument = serde_json::from_value(job).unwrap();
    let spec = to_spec(&doc, &DirResolver(root())).map_err(|e| format!("{} ({})", e.reason, e.pointer))?;
    let out = jobs::run(&spec, &NoProgress, &NeverCancel).map_err(|e| e.to_string())?;
    Ok(serde_json::to_value(JobResultDoc::from(&out)).unwrap())
}

#[test]
fn one_unusable_record_is_skipped_with_its_reason_and_the_job_succeeds() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("LD6_no_hit.csv");
    write_no_hit(&bad, 6);
    let mut job = control_job(&["L/D 6 hit 1", "L/D 7 hit 1", "L/D 8 hit 1", "L/D 9 hit 1"]);
    let rec = job["records"].as_array_mut().unwrap().iter_mut().find(|r| r["name"] == "L/D 6 hit 1").unwrap();
    rec["recording"]["file"] = bad.to_string_lossy().into_owned().into();

    let v = run(job).expect("a job with one unusable record succeeds");
    let skipped = v["skipped"].as_array().unwrap();
    assert_eq!(skipped.len(), 1, "{skipped:?}");
    assert_eq!(skipped[0]["label"], "L/D 6 hit 1");
    let reason = skipped[0]["reason"].as_str().unwrap();
    assert!(reason.contains("hit"), "the reason says what is wrong with the record: {reason}");
    assert!(
        v["verdict"].as_str().unwrap().contains("L/D 6 hit 1"),
        "the verdict names the skipped record: {}",
        v["verdict"]
    );
    assert!(v["chosen"].as_array().unwrap().is_empty(), "no physics claimed from the usable records: {}", v["verdict"]);
}

#[test]
fn a_job_with_no_usable_record_fails_naming_every_record() {
    let tmp = tempfile::tempdir().unwrap();
    let names = ["L/D 7 hit 1", "L/D 8 hit 1", "L/D 9 hit 1"];
    let mut job = control_job(&names);
    for (i, rec) in job["records"].as_array_mut().unwrap().iter_mut().enumerate() {
        let bad = tmp.path().join(format!("no_hit_{i}.csv"));
        write_no_hit(&bad, 100 + i as u64);
        rec["recording"]["file"] = bad.to_string_lossy().into_owned().into();
    }
    let err = run(job).expect_err("no usable record: the job fails");
    for n in names {
        assert!(err.contains(&format!("'{n}'")), "the error names {n}: {err}");
    }
}
