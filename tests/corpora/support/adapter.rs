//! What a user of the rig writes: a `reconcile` job document from a hammer-test set's manifest (the schema of the
//! public control set `tests/data/hammer-ld3-9-control/manifest.json`: bar data, the believed clamp, the acquisition
//! with its anti-alias filter, and one entry per recording), and a resolver that serves the set's files.
//!
//! The document is the thesis model as believed — Euler–Bernoulli bar in a uniform bushing (a declared coolant hole
//! taken out of A and I, a declared sensor mass carried by the model), the clamp modulus uncertain over 1e9–1e13 N/m²,
//! modal damping uncertain (per configuration: one configuration per overhang), leave one configuration out, every
//! candidate. The declared filter goes into each recording's `chain` (order 8 when the manifest gives none, type
//! Butterworth unless it says Bessel, both channels unless it says otherwise).

use std::collections::BTreeMap;

use boresim::documents::recordings::FileResolver;
use serde_json::{Value, json};

/// Files held in memory (a generated set), by name.
pub struct MemoryFiles(pub BTreeMap<String, Vec<u8>>);

impl FileResolver for MemoryFiles {
    fn read(&self, file: &str) -> Result<Vec<u8>, String> {
        self.0.get(file).cloned().ok_or_else(|| format!("no file '{file}' in the set"))
    }
}

fn num(v: &Value, key: &str) -> Option<f64> {
    v.get(key).and_then(Value::as_f64)
}

/// The job document for a set's manifest; `file_prefix` is prepended to every file name (a path relative to where
/// the document is resolved).
pub fn reconcile_job(manifest: &Value, file_prefix: &str) -> Value {
    let bar = &manifest["bar"];
    let meas = &manifest["measurement"];
    let d = num(bar, "D_m").unwrap_or(0.016);
    let coolant = num(bar, "bore_diameter_m").unwrap_or(0.0);
    let pi = std::f64::consts::PI;
    let area = num(bar, "A_m2").unwrap_or(pi / 4.0 * d * d) - pi / 4.0 * coolant * coolant;
    let second = num(bar, "I_m4").unwrap_or(pi / 64.0 * d.powi(4)) - pi / 64.0 * coolant.powi(4);
    let clamp = &bar["clamp"];
    let l2 = num(clamp, "clamped_length_L2_m").unwrap_or(0.105);
    // the control set's manifest names the thesis values in a note; a user takes the Table 2 one
    let believed = num(clamp, "believed_winkler_modulus_n_m2").unwrap_or(4.25e10);
    let recs = manifest["recordings"].as_array().cloned().unwrap_or_default();
    let first_overhang = recs.first().and_then(|r| num(r, "overhang_m")).unwrap_or(0.1);
    let mut bar_doc = json!({"overhang_m": first_overhang, "diameter_m": d, "area_m2": area,
        "second_moment_m4": second, "density_kg_m3": num(bar, "rho_kg_m3").unwrap_or(7860.0),
        "youngs_modulus_pa": num(bar, "E_Pa").unwrap_or(2.0e11), "poisson_ratio": num(bar, "poisson").unwrap_or(0.3)});
    if coolant > 0.0 {
        bar_doc["bore_diameter_m"] = json!(coolant);
    }
    let aa = &meas["anti_alias"];
    let kind = aa.get("type").and_then(Value::as_str).unwrap_or("").to_lowercase();
    let mut chain = json!({});
    if let Some(corner) = num(aa, "corner_Hz") {
        let channels = match aa.get("channels").and_then(Value::as_str) {
            Some(c) if c.contains("response") || c.contains("accel") => "response",
            Some(c) if c.contains("force") => "force",
            _ => "both",
        };
        chain["lowpass"] = json!({"corner_hz": corner, "order": num(aa, "order").unwrap_or(8.0) as u32,
            "type": if kind.contains("bessel") { "bessel" } else { "butterworth" }, "channels": channels});
    }
    if let Some(m) = num(meas, "sensor_mass_kg") {
        chain["sensor_mass_kg"] = json!(m);
    }
    let sensor_default = num(meas, "sensor_position_from_tip_m").unwrap_or(0.02);
    let impact_default = num(meas, "impact_position_from_tip_m").unwrap_or(0.0);
    let records: Vec<Value> = recs
        .iter()
        .map(|r| {
            let file = r["file"].as_str().unwrap_or_default();
            let ld = num(r, "L_over_D").unwrap_or(0.0);
            json!({
                "name": file.trim_end_matches(".csv"),
                "configuration": format!("L/D {ld}"),
                "overrides": {"bar": {"overhang_m": num(r, "overhang_m").unwrap_or(ld * d)}},
                "recording": {
                    "file": format!("{file_prefix}{file}"), "format": "csv", "time_column": "time_s",
                    "channels": [{"column": "force_N", "quantity": "force", "unit": "N"},
                                 {"column": "accel_m_s2", "quantity": "acceleration", "unit": "m/s2"}],
                    "sensor_from_tip_m": num(r, "sensor_from_tip_m").unwrap_or(sensor_default),
                    "impact_from_tip_m": num(r, "impact_from_tip_m").unwrap_or(impact_default),
                    "chain": chain,
                }
            })
        })
        .collect();
    json!({
        "kind": "reconcile",
        "baseline": {"bar": bar_doc, "clamp": {"length_m": l2, "winkler_modulus_n_m2": believed},
                     "modes": 3, "modal_damping": [0.01]},
        "records": records,
        "uncertain": [{"parameter": "clamp.winkler_modulus_n_m2", "min": 1e9, "max": 1e13, "scale": "log"},
                      {"parameter": "modal_damping", "min": 1e-4, "max": 0.2}],
        "validation": "leave_one_out",
        "candidates": "all"
    })
}
