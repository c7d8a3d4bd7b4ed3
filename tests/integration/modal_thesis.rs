//! Physics validation of the modal model against the thesis's tables (tests/data/thesis/tables.json, transcribed
//! from the seed thesis) and the independent checks in seed-notes.md.

use boresim::physics::beam::{BoringBar, ModalSolution, fem};
use serde_json::Value;

fn tables() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/thesis/tables.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("tables.json")).expect("valid JSON")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

fn solve(ld: f64, k: f64, modes: usize) -> ModalSolution {
    let bar = BoringBar::thesis(ld * 0.016, k);
    ModalSolution::solve(&bar.beam_model().expect("valid bar"), modes).expect("solves")
}

/// Table 2 (k = 4.25e10 N/m²): printed to 0.1 Hz, truncated; the 0.05 % band of the issue.
#[test]
fn table2_first_and_second_frequencies() {
    let t = tables();
    let t2 = &t["table2_eigenfrequencies_hz"];
    let k = t2["winkler_modulus_n_m2"].as_f64().unwrap();
    let (f1, f2) = (floats(&t2["f1"]), floats(&t2["f2"]));
    for (i, ld) in floats(&t["overhang_ld"]).into_iter().enumerate() {
        let s = solve(ld, k, 2);
        let (m1, m2) = (s.modes()[0].frequency_hz, s.modes()[1].frequency_hz);
        println!("L/D {ld}: f1 {m1:.2} (table {}) f2 {m2:.2} (table {})", f1[i], f2[i]);
        assert!((m1 / f1[i] - 1.0).abs() < 5e-4, "L/D {ld} f1 {m1} vs {}", f1[i]);
        assert!((m2 / f2[i] - 1.0).abs() < 5e-4, "L/D {ld} f2 {m2} vs {}", f2[i]);
    }
}

/// seed-notes: 50-digit reference values of the exact model, 0.1 Hz.
#[test]
fn high_precision_reference_values() {
    for (ld, f1, f2) in [(3.0, 2914.3, 16449.7), (7.0, 725.15, 4489.69), (9.0, 463.2, 2884.9)] {
        let s = solve(ld, 4.25e10, 2);
        assert!((s.modes()[0].frequency_hz - f1).abs() < 0.051 + 1e-5 * f1, "L/D {ld}");
        assert!((s.modes()[1].frequency_hz - f2).abs() < 0.051 + 1e-5 * f2, "L/D {ld}");
    }
}

/// Table 4's model row is reproduced with k = 1.1e11 N/m² (seed-notes), not the 1.0e11 the text states.
#[test]
fn table4_model_row() {
    let t = tables();
    let t4 = &t["table4_first_frequency_hz"];
    let k = t4["model_winkler_modulus_n_m2_that_reproduces_row"].as_f64().unwrap();
    let model = floats(&t4["model"]);
    for (i, ld) in floats(&t["overhang_ld"]).into_iter().enumerate() {
        let f = solve(ld, k, 1).modes()[0].frequency_hz;
        println!("L/D {ld}: f_m {f:.2} (table {})", model[i]);
        assert!((f / model[i] - 1.0).abs() < 5e-4, "L/D {ld}: {f} vs {}", model[i]);
    }
    // and the stated 1.0e11 does not reproduce it (seed-notes: 3215.6 Hz at L/D = 3)
    let f = solve(3.0, 1.0e11, 1).modes()[0].frequency_hz;
    assert!((f - 3215.6).abs() < 0.5, "{f}");
}

/// L/D = 7: mass normalisation over the whole bar and the independent FEM values of seed-notes.
#[test]
fn ld7_mode_shapes() {
    let bar = BoringBar::thesis(0.112, 4.25e10);
    let model = bar.beam_model().unwrap();
    let s = ModalSolution::solve(&model, 2).unwrap();
    // ∫ρAΦ² dz = 1 by an independent fine trapezoid rule on the exact shape
    let rho_a = 7860.0 * 1.64e-4;
    for k in 0..2 {
        let n = 20_001;
        let (z, phi) = s.shape_grid(k, n).unwrap();
        let h = z[1] - z[0];
        let integral: f64 = phi.windows(2).map(|w| 0.5 * h * rho_a * (w[0] * w[0] + w[1] * w[1])).sum();
        assert!((integral - 1.0).abs() < 1e-6, "mode {} ∫ρAΦ² = {integral}", k + 1);
    }
    let tip = s.phi(0, bar.tip_z_m()).unwrap();
    let behind = s.phi(0, bar.z_from_tip(0.029)).unwrap();
    println!("Φ1(tip) = {tip:.4}, Φ1(tip − 29 mm) = {behind:.4}");
    assert!((tip / 4.935 - 1.0).abs() < 0.01);
    assert!((behind / 3.395 - 1.0).abs() < 0.01);
    // and an FEM of the same bar agrees on shapes and frequencies
    let f = fem::solve(&model, 2, 400).unwrap();
    for (m, ff) in s.modes().iter().zip(&f.frequencies_hz) {
        assert!((m.frequency_hz / ff - 1.0).abs() < 1e-5);
    }
    let fem_tip = *f.shapes[0].last().unwrap();
    assert!((fem_tip / tip - 1.0).abs() < 1e-4, "FEM tip Φ {fem_tip}");
}

/// Receptance at the tip from modal superposition peaks at 1/(2ζ k_modal) near resonance (SDOF limit).
#[test]
fn tip_receptance_peak_is_the_modal_sdof_peak() {
    let s = solve(7.0, 4.25e10, 2);
    let bar = BoringBar::thesis(0.112, 4.25e10);
    let m = &s.modes()[0];
    let zeta = 0.0045;
    let h = s.receptance(bar.tip_z_m(), bar.tip_z_m(), m.omega_rad_s, &[zeta, zeta]).unwrap();
    let sdof = 1.0 / (2.0 * zeta * m.tip_modal_stiffness_n_m());
    assert!((h.norm() / sdof - 1.0).abs() < 2e-3, "{} vs {sdof}", h.norm());
}
