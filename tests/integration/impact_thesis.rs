//! Validation of the impact-damper jobs on the thesis's L/D = 7 case (Section 4.2.3, Table 7): the linear limit
//! (standard bar) against Eq. (52), the energy ledger of the 11-ball case, determinism across thread counts, and
//! the bad inputs of the issue, each named by its JSON pointer.

use boresim::documents::{JobDocument, JobResultDoc};
use boresim::jobs::{self, JobOutput, JobSpec};
use boresim::physics::{NeverCancel, NoProgress};
use serde_json::{Value, json};

fn example(name: &str) -> Value {
    let p = format!("{}/examples/thesis/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn spec(v: &Value) -> Result<JobSpec, boresim::documents::DtoError> {
    let doc: JobDocument = serde_json::from_value(v.clone()).expect("parses");
    JobSpec::try_from(&doc)
}

fn run(v: &Value) -> Value {
    let out = jobs::run(&spec(v).unwrap(), &NoProgress, &NeverCancel).unwrap();
    serde_json::to_value(JobResultDoc::from(&out)).unwrap()
}

/// Issue 3, Done-when 1: the standard bar's |G|max is Eq. (52) within 0.5 % (the linear limit is exact).
#[test]
fn standard_bar_peak_is_eq52() {
    let r = run(&example("frf_sweep_table7_standard.json"));
    let zeta: f64 = 0.0045;
    let eq52 = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
    let g = r["peak"]["gain"].as_f64().unwrap();
    assert!((g / eq52 - 1.0).abs() < 0.005, "|G|max {g} vs Eq. 52 {eq52}");
    let z = r["peak"]["zeta_eq"].as_f64().unwrap();
    assert!((z / zeta - 1.0).abs() < 0.005, "ζ_eq {z}");
}

/// Issue 3, Done-when 3: the ledger of the L/D = 7, 11-ball case closes within 0.1 % of the input work.
#[test]
fn ledger_closes_on_the_11_ball_case() {
    let r = run(&example("forced_response_ld7_id_ratio098.json"));
    let e = &r["energy"];
    let err = e["balance_relative_error"].as_f64().unwrap();
    assert!(err < 1e-3, "ledger {e}");
    // the damper dissipates: contact + friction losses are a large share of the input work
    let w = e["external_work_j"].as_f64().unwrap();
    let loss = e["contact_dissipation_j"].as_f64().unwrap() + e["friction_loss_j"].as_f64().unwrap();
    assert!(loss > 0.2 * w, "damper loss {loss} of {w}");
    assert_eq!(r["balls"].as_array().unwrap().len(), 11);
    let solver = &r["solver"];
    for k in ["steps", "rejected_steps", "rhs_evaluations", "contacts", "min_step_s"] {
        assert!(solver[k].as_f64().unwrap() > 0.0, "{k} reported");
    }
}

/// Results do not depend on the number of threads (parts are independent and merged in index order).
#[test]
fn sweep_is_identical_for_any_thread_count() {
    let mut doc = example("frf_sweep_table7_impact_damper.json");
    doc["frequency_ratio"] = json!({"from": 0.96, "to": 1.0, "count": 3});
    doc["ensemble"] = json!(2);
    doc["simulation"] = json!({"transient_periods": 20, "measured_periods": 40});
    let s = spec(&doc).unwrap();
    let on = |threads: usize| -> String {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let out = pool.install(|| jobs::run(&s, &NoProgress, &NeverCancel).unwrap());
        serde_json::to_string(&JobResultDoc::from(&out)).unwrap()
    };
    assert_eq!(on(1), on(2));
    // and equals the merge of its parts run one by one
    let parts: Vec<_> =
        (0..jobs::parts(&s)).map(|i| jobs::run_part(&s, i, &NoProgress, &NeverCancel).unwrap()).collect();
    let merged = jobs::merge(&s, parts).unwrap();
    assert!(matches!(merged, JobOutput::FrfSweep(_)));
    assert_eq!(serde_json::to_string(&JobResultDoc::from(&merged)).unwrap(), on(2));
}

/// Issue 3, Done-when 7: bad inputs are rejected with a message naming the field.
#[test]
fn bad_damper_inputs_name_their_field() {
    let base = example("forced_response_ld7_id_ratio098.json");
    let cases: Vec<(&str, Value, &str)> = vec![
        ("/damper/positions_from_tip_m", json!([0.03, 0.035, 0.05]), "/damper/positions_from_tip_m/1"),
        ("/damper/ball_diameter_m", json!(0.009), "/damper/ball_diameter_m"),
        ("/damper/positions_from_tip_m", json!([0.03, 0.05, 0.5]), "/damper/positions_from_tip_m/2"),
        ("/damper/restitution", json!(0.0), "/damper/restitution"),
        ("/damper/restitution", json!(1.2), "/damper/restitution"),
        ("/damper/friction_coefficient", json!(-0.1), "/damper/friction_coefficient"),
        ("/damper/cavity_diameter_m", json!(0.02), "/damper/cavity_diameter_m"),
        ("/damper/balls", json!(0), "/damper/balls"),
        ("/modal_damping", json!([0.0045, 1.5]), "/modal_damping/1"),
        ("/excitation/frequency_ratio", json!(-1.0), "/excitation/frequency_ratio"),
        ("/ensemble", json!(0), "/ensemble"),
        ("/simulation", json!({"measured_periods": 0}), "/simulation/measured_periods"),
    ];
    for (path, value, expected) in cases {
        let mut doc = base.clone();
        let (parent, key) = path.rsplit_once('/').unwrap();
        if key == "positions_from_tip_m" {
            doc["damper"]["balls"] = json!(value.as_array().unwrap().len());
        }
        doc.pointer_mut(if parent.is_empty() { "" } else { parent }).unwrap()[key] = value;
        let err = spec(&doc).expect_err(expected);
        assert_eq!(err.pointer, expected, "{path}: {}", err.reason);
    }
    // 11 balls from Eq. (50) do not fit a 40 mm overhang: the balls leave the bar
    let mut doc = base.clone();
    doc["bar"]["overhang_m"] = json!(0.04);
    doc["clamp"]["length_m"] = json!(0.01);
    assert_eq!(spec(&doc).unwrap_err().pointer, "/damper/balls");
    // non-finite forces cannot be written in JSON: the document does not parse
    let text = serde_json::to_string(&base).unwrap().replace("1.78", "1e999");
    assert!(serde_json::from_str::<JobDocument>(&text).is_err());
}
