//! `boresim reconcile JOB.json --out result.json --plots-dir DIR` end to end: the result JSON carries the plots as
//! a name → SVG object, each is written to `<name>.svg`, the verdict goes to standard output; a non-reconcile or a
//! bad document exits 2. The job is the thesis Table 4 document restricted to the shear candidate (fast).

use std::process::Command;

use serde_json::Value;

fn boresim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_boresim"))
}

#[test]
fn reconcile_writes_the_result_and_the_plots() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc: Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/reconcile/thesis_table4.json"))
            .unwrap(),
    )
    .unwrap();
    doc["candidates"] = serde_json::json!(["timoshenko"]);
    let job = dir.path().join("t4.json");
    std::fs::write(&job, doc.to_string()).unwrap();
    let out = dir.path().join("result.json");
    let plots = dir.path().join("plots");
    let o = boresim()
        .args(["reconcile", job.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap(), "--plots-dir"])
        .arg(&plots)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("direction check, timoshenko: the data contradict it"), "{stdout}");
    let result: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(result["kind"], "reconcile");
    let map = result["plots"].as_object().unwrap();
    assert!(!map.is_empty());
    for (name, svg) in map {
        let file = std::fs::read_to_string(plots.join(format!("{name}.svg"))).unwrap();
        assert_eq!(file, svg.as_str().unwrap());
        assert!(file.starts_with("<svg"));
    }

    // `boresim reconcile` on another kind, and a bad reconcile document, exit 2
    let modal = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/thesis/modal_table2_ld7.json");
    assert_eq!(boresim().args(["reconcile", modal, "--quiet"]).output().unwrap().status.code(), Some(2));
    doc["records"][0]["measured"]["modes"][0]["frequency_hz"] = serde_json::json!(-5.0);
    std::fs::write(&job, doc.to_string()).unwrap();
    let o = boresim().args(["reconcile", job.to_str().unwrap(), "--quiet"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/records/0/measured/modes/0/frequency_hz"));
}
