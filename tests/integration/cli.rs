//! The `boresim` binary end to end: the shipped thesis examples reproduce Tables 2 and 4, bad documents exit 2.

use std::process::Command;

use serde_json::Value;

fn boresim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_boresim"))
}

fn run_example(name: &str) -> Value {
    let path = format!("{}/examples/thesis/{name}", env!("CARGO_MANIFEST_DIR"));
    let out = boresim().args(["run", &path, "--quiet"]).output().expect("runs");
    assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("JSON result")
}

fn table(key: &str, sub: &str) -> Vec<f64> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/thesis/tables.json");
    let t: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    t[key][sub].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect()
}

#[test]
fn shipped_examples_reproduce_tables_2_and_4() {
    let (f1, f2) = (table("table2_eigenfrequencies_hz", "f1"), table("table2_eigenfrequencies_hz", "f2"));
    let f4 = table("table4_first_frequency_hz", "model");
    for (i, ld) in (3..=9).enumerate() {
        let r = run_example(&format!("modal_table2_ld{ld}.json"));
        assert_eq!(r["kind"], "modal");
        let m = r["modes"].as_array().unwrap();
        let (a, b) = (m[0]["frequency_hz"].as_f64().unwrap(), m[1]["frequency_hz"].as_f64().unwrap());
        assert!((a / f1[i] - 1.0).abs() < 5e-4 && (b / f2[i] - 1.0).abs() < 5e-4, "Table 2 L/D {ld}: {a} {b}");
        let r = run_example(&format!("modal_table4_ld{ld}.json"));
        let a = r["modes"][0]["frequency_hz"].as_f64().unwrap();
        assert!((a / f4[i] - 1.0).abs() < 5e-4, "Table 4 L/D {ld}: {a}");
    }
}

#[test]
fn out_flag_writes_the_result_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.json");
    let path = format!("{}/examples/thesis/modal_table2_ld7.json", env!("CARGO_MANIFEST_DIR"));
    let st = boresim().args(["run", &path, "--quiet", "--out"]).arg(&out).status().unwrap();
    assert!(st.success());
    let v: Value = serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
    let phi = v["modes"][0]["phi_at_points"].as_array().unwrap();
    assert!((phi[0].as_f64().unwrap() / 4.935 - 1.0).abs() < 0.01);
    assert!((phi[1].as_f64().unwrap() / 3.395 - 1.0).abs() < 0.01);
}

fn run_doc(doc: &str) -> (i32, String) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("job.json");
    std::fs::write(&p, doc).unwrap();
    let out = boresim().args(["run", "--quiet"]).arg(&p).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

const GOOD_BAR: &str = r#""bar": {"overhang_m": 0.112, "diameter_m": 0.016, "area_m2": 1.64e-4,
    "second_moment_m4": 2.84e-9, "density_kg_m3": 7860, "youngs_modulus_pa": 2.0e11, "poisson_ratio": 0.33}"#;

#[test]
fn bad_documents_exit_2_naming_the_field() {
    let clamp = r#""clamp": {"length_m": 0.105, "winkler_modulus_n_m2": 4.25e10}"#;
    let cases = [
        (
            format!(r#"{{"kind":"modal",{GOOD_BAR},"clamp":{{"length_m":0.105,"winkler_modulus_n_m2":0}},"modes":2}}"#),
            "/clamp/winkler_modulus_n_m2",
        ),
        (
            format!(
                r#"{{"kind":"modal",{GOOD_BAR},"clamp":{{"length_m":0.105,"winkler_modulus_n_m2":-1}},"modes":2}}"#
            ),
            "/clamp/winkler_modulus_n_m2",
        ),
        (format!(r#"{{"kind":"modal",{GOOD_BAR},{clamp},"modes":11}}"#), "/modes"),
        (format!(r#"{{"kind":"modal",{GOOD_BAR},{clamp},"modes":0}}"#), "/modes"),
        (format!(r#"{{"kind":"modal",{},{clamp},"modes":2}}"#, GOOD_BAR.replace("0.112", "0")), "/bar/overhang_m"),
        (format!(r#"{{"kind":"modal",{},{clamp},"modes":2}}"#, GOOD_BAR.replace("0.112", "-0.1")), "/bar/overhang_m"),
        (
            format!(
                r#"{{"kind":"modal",{GOOD_BAR},{clamp},"modes":2,"model":{{"bore":{{"inner_diameter_m":0.02,"length_m":0.1}}}}}}"#
            ),
            "/model/bore/inner_diameter_m",
        ),
        (
            format!(r#"{{"kind":"modal",{},{clamp},"modes":2}}"#, GOOD_BAR.replace("2.0e11", "1e30")),
            "/bar/youngs_modulus_pa",
        ),
        (
            format!(r#"{{"kind":"modal",{GOOD_BAR},"clamp":{{"length_m":0.105}},"modes":2}}"#),
            "/clamp/winkler_modulus_n_m2",
        ),
    ];
    for (doc, field) in cases {
        let (code, err) = run_doc(&doc);
        assert_eq!(code, 2, "{field}: {err}");
        assert!(err.contains(field), "stderr should name {field}: {err}");
    }
    // malformed JSON and unknown fields are input errors too
    let (code, err) = run_doc(r#"{"kind":"modal", "bar": "#);
    assert_eq!(code, 2, "{err}");
    let (code, err) = run_doc(&format!(r#"{{"kind":"modal",{GOOD_BAR},{clamp},"modes":2,"overhang":1}}"#));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("overhang"), "{err}");
    let (code, _) = run_doc(&format!(r#"{{"kind":"nonsense",{GOOD_BAR},{clamp},"modes":2}}"#));
    assert_eq!(code, 2);
}

/// Shape errors inside a `kind`-tagged document name the field as a JSON pointer (the service's parser, not serde's
/// line/column), and a wrong command line is EX_USAGE (64), not the bad-document code 2.
#[test]
fn shape_errors_are_pointers_and_usage_errors_exit_64() {
    let clamp = r#""clamp": {"length_m": 0.105, "winkler_modulus_n_m2": 4.25e10}"#;
    let (code, err) = run_doc(&format!(r#"{{"kind":"modal",{GOOD_BAR},{clamp},"modes":"two"}}"#));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("(/modes)"), "{err}");
    let (code, err) =
        run_doc(&format!(r#"{{"kind":"modal",{},{clamp},"modes":2}}"#, GOOD_BAR.replace("7860", "\"x\"")));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("(/bar/density_kg_m3)"), "{err}");
    let out = boresim().args(["run", "--no-such-flag", "x.json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(64), "{}", String::from_utf8_lossy(&out.stderr));
    let out = boresim().arg("--help").output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("Exit codes"));
}

/// `boresim analyze MANIFEST.json` on the real steel-cantilever record: the documented modes within 1 %.
#[test]
fn analyze_reads_a_manifest_and_finds_the_documented_modes() {
    let m = format!("{}/tests/data/real/steel-cantilever-impulse/manifest.json", env!("CARGO_MANIFEST_DIR"));
    let out = boresim().args(["analyze", &m, "--quiet"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let modes = v["recordings"][0]["modes"].as_array().unwrap();
    for (m, documented) in modes.iter().zip([6.62, 41.4, 117.5]) {
        let f = m["frequency_hz"]["value"].as_f64().unwrap();
        assert!((f / documented - 1.0).abs() < 0.01, "{f} vs {documented}");
    }
    // a missing file is an input error naming the recording's file field
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("m.json");
    std::fs::write(&bad, r#"{"recordings": [{"file": "nope.csv", "format": "csv", "channels": []}]}"#).unwrap();
    let out = boresim().args(["analyze", "--quiet"]).arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/recordings/0"));
}
