//! The `parametric_map` job: cells are parts, the merged result equals the in-process run, sections and best cells
//! are consistent, and bad axes are rejected by name.

use boresim::documents::{JobDocument, JobResultDoc};
use boresim::jobs::{self, JobSpec};
use boresim::physics::{NeverCancel, NoProgress};
use serde_json::{Value, json};

fn small_map() -> Value {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/thesis/parametric_map_ld7_gap_force.json");
    let mut d: Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    d["axes"] = json!([{"parameter": "gap_multiplier", "values": [0.5, 1.0]},
                       {"parameter": "force_multiplier", "values": [1.0, 2.0]}]);
    d["ensemble"] = json!(1);
    d["simulation"] = json!({"transient_periods": 10, "measured_periods": 20});
    d["search"] = json!({"coarse_points": 3, "refine_steps": 1});
    d
}

fn spec(v: &Value) -> Result<JobSpec, boresim::documents::DtoError> {
    JobSpec::try_from(&serde_json::from_value::<JobDocument>(v.clone()).unwrap())
}

#[test]
fn map_cells_are_parts_and_merge_to_the_whole() {
    let s = spec(&small_map()).unwrap();
    assert_eq!(jobs::parts(&s), 4);
    let whole = serde_json::to_value(JobResultDoc::from(&jobs::run(&s, &NoProgress, &NeverCancel).unwrap())).unwrap();
    let parts: Vec<_> = (0..4).map(|i| jobs::run_part(&s, i, &NoProgress, &NeverCancel).unwrap()).collect();
    // parts survive their JSON round trip (what the store persists)
    let parts: Vec<_> = parts
        .iter()
        .map(|p| {
            let doc = boresim::documents::PartResultDoc::from(p);
            let back: boresim::documents::PartResultDoc =
                serde_json::from_str(&serde_json::to_string(&doc).unwrap()).unwrap();
            jobs::PartOutput::try_from(&back).unwrap()
        })
        .collect();
    let merged = serde_json::to_value(JobResultDoc::from(&jobs::merge(&s, parts).unwrap())).unwrap();
    assert_eq!(whole, merged);
    let cells = whole["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 4);
    // 3 coarse + 1 refinement evaluation per cell, peak = the largest evaluation
    for c in cells {
        let ev = c["evaluations"].as_array().unwrap();
        assert_eq!(ev.len(), 4);
        let top = ev.iter().map(|e| e["rms_x_m"]["mean"].as_f64().unwrap()).fold(0.0, f64::max);
        assert_eq!(top, c["peak_rms_x_m"].as_f64().unwrap());
    }
    let best = whole["best_rms_cell"].as_u64().unwrap() as usize;
    let min = cells.iter().map(|c| c["peak_rms_x_m"].as_f64().unwrap()).fold(f64::INFINITY, f64::min);
    assert_eq!(cells[best]["peak_rms_x_m"].as_f64().unwrap(), min);
    // 2 rows + 2 columns
    assert_eq!(whole["sections"].as_array().unwrap().len(), 4);
}

#[test]
fn bad_axes_name_their_field() {
    let mut d = small_map();
    d["axes"][1]["parameter"] = json!("gap_multiplier");
    assert_eq!(spec(&d).unwrap_err().pointer, "/axes/1/parameter");
    let mut d = small_map();
    d["axes"][0]["values"] = json!([0.5, -1.0]);
    assert_eq!(spec(&d).unwrap_err().pointer, "/axes/0/values/1");
    let mut d = small_map();
    d["axes"] = json!([{"parameter": "balls", "values": [2.5]}]);
    assert_eq!(spec(&d).unwrap_err().pointer, "/axes/0/values/0");
    let mut d = small_map();
    d["search"] = json!({"coarse_points": 2});
    assert_eq!(spec(&d).unwrap_err().pointer, "/search/coarse_points");
    // a gap multiplier that makes the cavity larger than the bar fails for that cell, naming the damper field
    let mut d = small_map();
    d["axes"] = json!([{"parameter": "gap_multiplier", "values": [1.0, 30.0]}]);
    assert_eq!(spec(&d).unwrap_err().pointer, "/damper/cavity_diameter_m");
}
