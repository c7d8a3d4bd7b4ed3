//! Property test: the exact dynamic-stiffness path agrees with the independent FEM path on random bars, never missing
//! or duplicating a mode — including soft clamps (ω² > k/ρA for the lowest, nearly rigid modes) and modes sitting on
//! the branch frequency ω² = k/(ρA).

use boresim::physics::beam::{BoringBar, ModalSolution, fem};
use proptest::prelude::*;

const RHO_A: f64 = 7860.0 * 1.64e-4;
const EI: f64 = 2.0e11 * 2.84e-9;

/// FEM elements so that β·h ≤ 0.2 for the clamp's decay and the 5th mode's wavelength.
fn fem_elements(bar: &BoringBar, k: f64, f5_hz: f64) -> usize {
    let beta_w = (k / (4.0 * EI)).powf(0.25);
    let w5 = 2.0 * std::f64::consts::PI * f5_hz;
    let beta_5 = ((RHO_A * w5 * w5 + k) / EI).powf(0.25);
    ((bar.tip_z_m() * beta_w.max(beta_5) / 0.2).ceil() as usize).clamp(80, 600)
}

fn check(l1: f64, l2: f64, k: f64) -> Result<(), TestCaseError> {
    let mut bar = BoringBar::thesis(l1, k);
    bar.clamp = boresim::physics::beam::ClampSpec::Winkler {
        segments: vec![boresim::physics::beam::ClampSegment { length_m: l2, winkler_modulus_n_m2: k }],
    };
    let model = bar.beam_model().unwrap();
    let exact = ModalSolution::solve(&model, 5).unwrap();
    let freqs: Vec<f64> = exact.modes().iter().map(|m| m.frequency_hz).collect();
    for w in freqs.windows(2) {
        prop_assert!(w[1] > w[0], "modes must be strictly increasing: {freqs:?}");
    }
    let n = fem_elements(&bar, k, freqs[4]);
    let f = fem::solve(&model, 5, n).unwrap();
    for (i, (a, b)) in freqs.iter().zip(&f.frequencies_hz).enumerate() {
        prop_assert!((a / b - 1.0).abs() < 1e-3, "L1 {l1} L2 {l2} k {k:e}: mode {} exact {a} FEM {b} (n={n})", i + 1);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn exact_matches_fem(l1 in 0.02f64..0.3, l2 in 0.01f64..0.2, log_k in 6.0f64..12.0) {
        check(l1, l2, 10f64.powf(log_k))?;
    }
}

#[test]
fn very_soft_clamp_rigid_modes() {
    // nearly rigid bounce/rock modes far below the bending modes
    check(0.3, 0.01, 1.0e6).unwrap();
    check(0.02, 0.2, 1.0e6).unwrap();
}

#[test]
fn very_stiff_clamp() {
    check(0.3, 0.2, 1.0e12).unwrap();
    check(0.02, 0.01, 1.0e12).unwrap();
}

/// Choose k so that mode `m` sits exactly on ω² = k/ρA, where a naive determinant sign scan loses it.
#[test]
fn mode_on_the_branch_frequency() {
    for (l1, l2, mode) in [(0.112, 0.105, 2usize), (0.2, 0.05, 3), (0.05, 0.15, 2)] {
        let g = |k: f64| {
            let mut bar = BoringBar::thesis(l1, k);
            bar.clamp = boresim::physics::beam::ClampSpec::Winkler {
                segments: vec![boresim::physics::beam::ClampSegment { length_m: l2, winkler_modulus_n_m2: k }],
            };
            let s = ModalSolution::solve(&bar.beam_model().unwrap(), mode + 1).unwrap();
            s.modes()[mode].omega_rad_s - (k / RHO_A).sqrt()
        };
        // ω_m(k) − √(k/ρA) changes sign between a soft and a stiff clamp
        let (mut a, mut b) = (1.0e5f64, 1.0e13f64);
        assert!(g(a) > 0.0 && g(b) < 0.0, "case L1 {l1} L2 {l2} mode {mode}: g(a) {} g(b) {}", g(a), g(b));
        for _ in 0..80 {
            let m = (a * b).sqrt();
            if g(m) > 0.0 { a = m } else { b = m }
        }
        let k = (a * b).sqrt();
        let branch_hz = (k / RHO_A).sqrt() / (2.0 * std::f64::consts::PI);
        check(l1, l2, k).unwrap();
        let mut bar = BoringBar::thesis(l1, k);
        bar.clamp = boresim::physics::beam::ClampSpec::Winkler {
            segments: vec![boresim::physics::beam::ClampSegment { length_m: l2, winkler_modulus_n_m2: k }],
        };
        let s = ModalSolution::solve(&bar.beam_model().unwrap(), mode + 1).unwrap();
        assert!((s.modes()[mode].frequency_hz / branch_hz - 1.0).abs() < 1e-9, "mode on the branch");
    }
}
