//! Known answers: the simulated boundary against the analytic lobes, the growth rate against the characteristic
//! root, the chip breaking off in chatter, and named errors for bad input.

use super::*;
use crate::physics::progress::{NeverCancel, NoProgress};
use crate::physics::stability::{Mode, limit_depth_at};

const K_F: f64 = 2.0e9;

fn sdof(spindle_speed_rpm: f64, depth_of_cut_m: f64) -> CuttingProblem {
    CuttingProblem {
        modes: vec![Mode::sdof(725.0, 1.2e6, 0.02)],
        force_angle_deg: 0.0,
        specific_cutting_force_n_m2: K_F,
        depth_of_cut_m,
        feed_m_per_rev: 0.1e-3,
        spindle_speed_rpm,
        duration_s: 0.4,
        steps_per_mode_period: DEFAULT_STEPS_PER_MODE_PERIOD,
        rms_acceleration_limit_m_s2: 100.0,
    }
}

/// Two modes of a boring bar seen by an insert (the bar's X and Y bending at 90° to each other, the stiffer one
/// along the normal, a force 30° off the normal).
fn two_mode(spindle_speed_rpm: f64, depth_of_cut_m: f64) -> CuttingProblem {
    CuttingProblem {
        modes: vec![
            Mode { natural_frequency_hz: 690.0, stiffness_n_m: 1.0e6, damping_ratio: 0.015, direction_deg: 60.0 },
            Mode { natural_frequency_hz: 760.0, stiffness_n_m: 1.3e6, damping_ratio: 0.02, direction_deg: -30.0 },
        ],
        force_angle_deg: 30.0,
        ..sdof(spindle_speed_rpm, depth_of_cut_m)
    }
}

fn limit(p: &CuttingProblem) -> crate::physics::stability::EnvelopePoint {
    limit_depth_at(&stability_problem(p), p.spindle_speed_rpm).unwrap()
}

#[test]
fn simulated_boundary_matches_the_analytic_lobes_across_two_lobes() {
    // Lobes 2 and 3 of the 725 Hz mode lie at ~11 000–18 000 rpm; the speeds cover both minima, both flanks and
    // the speed just beside the pocket between them.
    let mut lobes = std::collections::BTreeSet::new();
    for (make, speeds) in [
        (sdof as fn(f64, f64) -> CuttingProblem, &[10_800.0, 12_000.0, 13_600.0, 15_200.0, 16_400.0, 18_000.0][..]),
        (two_mode as fn(f64, f64) -> CuttingProblem, &[12_000.0, 16_000.0][..]),
    ] {
        for &n in speeds {
            let template = make(n, 1e-6);
            let exact = limit(&template);
            lobes.insert((template.modes.len(), exact.lobe_index));
            let sim =
                simulated_limit(&template, 0.8 * exact.depth_m, 1.25 * exact.depth_m, 0.005, &NeverCancel).unwrap();
            let rel = sim.depth_m / exact.depth_m - 1.0;
            eprintln!(
                "{} modes, {n} rpm, lobe {}: simulated {:.4} µm vs analytic {:.4} µm ({:+.2} %, {} runs)",
                template.modes.len(),
                exact.lobe_index,
                sim.depth_m * 1e6,
                exact.depth_m * 1e6,
                100.0 * rel,
                sim.runs
            );
            assert!(
                rel.abs() < 0.03,
                "{} modes, {n} rpm: simulated {:.4e} m vs analytic {:.4e} m ({:+.2} %, lobe {})",
                template.modes.len(),
                sim.depth_m,
                exact.depth_m,
                100.0 * rel,
                exact.lobe_index
            );
        }
    }
    assert!(lobes.iter().filter(|(m, _)| *m == 1).count() >= 2, "speeds cover two lobes: {lobes:?}");
}

#[test]
fn growth_rate_just_above_the_boundary_matches_the_characteristic_root() {
    for (n, ratio) in [(12_000.0, 1.1), (15_200.0, 1.1), (16_400.0, 1.05), (12_000.0, 0.9)] {
        let template = sdof(n, 1e-6);
        let exact = limit(&template);
        let mut p = template.clone();
        p.depth_of_cut_m = ratio * exact.depth_m;
        p.duration_s = 0.6;
        let root = characteristic_root(&p).unwrap().expect("root followed from the limit");
        let run = simulate(&p, &NoProgress, &NeverCancel).unwrap();
        let g = run.growth.expect("growth fitted");
        let rel = g.rate_per_s / root.re - 1.0;
        assert!(
            rel.abs() < 0.10,
            "{n} rpm, a = {ratio} a_lim: simulated growth {:.3} 1/s vs Re s = {:.3} 1/s ({:+.1} %)",
            g.rate_per_s,
            root.re,
            100.0 * rel
        );
        let f = run.chatter_frequency_hz.unwrap();
        let f_root = root.im / (2.0 * std::f64::consts::PI);
        assert!((f / f_root - 1.0).abs() < 0.01, "{n} rpm: chatter {f} Hz vs root {f_root} Hz");
        // Above the limit the mode may grow until the chip breaks off within the run (the fit then ends there).
        if ratio > 1.0 {
            assert_eq!(run.verdict, Verdict::Chatter);
        } else {
            assert_eq!((run.verdict, run.verdict_basis), (Verdict::Stable, VerdictBasis::GrowthRate));
            assert_eq!(run.out_of_cut_fraction, 0.0);
        }
        eprintln!(
            "{n} rpm, a = {ratio} a_lim: growth {:.3} ± {:.3} 1/s vs Re s {:.3} 1/s; {f:.2} Hz vs {f_root:.2} Hz; {:?}",
            g.rate_per_s, g.std_error_per_s, root.re, run.verdict_basis
        );
    }
}

#[test]
fn deep_chatter_breaks_the_chip_and_stays_bounded() {
    let template = sdof(12_000.0, 1e-6);
    let exact = limit(&template);
    let mut p = template;
    p.depth_of_cut_m = 3.0 * exact.depth_m;
    p.duration_s = 1.0;
    let run = simulate(&p, &NoProgress, &NeverCancel).unwrap();
    assert_eq!(run.verdict, Verdict::Chatter);
    assert_eq!(run.verdict_basis, VerdictBasis::LeftTheCut);
    assert!(run.out_of_cut_fraction > 0.05 && run.out_of_cut_fraction < 0.95, "{}", run.out_of_cut_fraction);
    // Out of the cut the force is zero, so the vibration saturates at a few chip thicknesses, not without bound.
    let peak = run.normal_displacement_m.iter().fold(0.0f64, |m, y| m.max(y.abs()));
    assert!(peak < 20.0 * p.feed_m_per_rev, "peak {peak} m");
    assert!(run.rms_acceleration_m_s2 > 100.0 && run.shop_floor_chatter, "{}", run.rms_acceleration_m_s2);
    let f = run.chatter_frequency_hz.unwrap();
    assert!(f > 725.0 && f < 800.0, "chatter above the mode: {f} Hz");
}

#[test]
fn a_shallow_cut_settles_at_the_steady_deflection() {
    let p = sdof(12_000.0, 5e-6);
    let run = simulate(&p, &NoProgress, &NeverCancel).unwrap();
    assert_eq!(run.verdict, Verdict::Stable);
    assert_eq!(run.out_of_cut_fraction, 0.0);
    assert!(!run.shop_floor_chatter);
    // y_eq = K_f a h0 / k for the SDOF along the normal.
    let expect = K_F * 5e-6 * 0.1e-3 / 1.2e6;
    assert!((run.steady_deflection_m / expect - 1.0).abs() < 1e-12);
    let last = *run.normal_displacement_m.last().unwrap();
    assert!((last / expect - 1.0).abs() < 1e-3, "{last} vs {expect}");
    // The step divides the revolution exactly and resolves the mode.
    assert!((run.step_s * run.steps_per_revolution as f64 - 0.005).abs() < 1e-15);
    assert!(run.step_s <= (1.0 + 1e-12) / 725.0 / f64::from(DEFAULT_STEPS_PER_MODE_PERIOD));
}

#[test]
fn bad_inputs_name_their_field() {
    let base = sdof(12_000.0, 1e-5);
    let cases: Vec<(CuttingProblem, &str)> = vec![
        (CuttingProblem { depth_of_cut_m: 0.0, ..base.clone() }, "cutting.depth_of_cut_m"),
        (CuttingProblem { feed_m_per_rev: f64::NAN, ..base.clone() }, "cutting.feed_m_per_rev"),
        (CuttingProblem { spindle_speed_rpm: -5.0, ..base.clone() }, "spindle_speed_rpm"),
        (CuttingProblem { duration_s: 0.0, ..base.clone() }, "duration_s"),
        (CuttingProblem { steps_per_mode_period: 4, ..base.clone() }, "steps_per_mode_period"),
        (CuttingProblem { duration_s: 1.0e4, ..base.clone() }, "duration_s"),
        (CuttingProblem { specific_cutting_force_n_m2: -1.0, ..base.clone() }, "cutting.specific_cutting_force_n_m2"),
        (CuttingProblem { rms_acceleration_limit_m_s2: 0.0, ..base.clone() }, "rms_acceleration_limit_m_s2"),
    ];
    for (p, field) in cases {
        let e = simulate(&p, &NoProgress, &NeverCancel).unwrap_err().to_string();
        assert!(e.contains(field), "{field}: {e}");
    }
    let mut p = base.clone();
    p.modes[0].damping_ratio = 1.5;
    let e = simulate(&p, &NoProgress, &NeverCancel).unwrap_err().to_string();
    assert!(e.contains("modes[0].damping_ratio"), "{e}");
    let e = simulated_limit(&base, 2e-5, 1e-5, 0.01, &NeverCancel).unwrap_err().to_string();
    assert!(e.contains("depth_of_cut_m"), "{e}");
}

/// A cut far below the limit decays to round-off within the run (40 decay times): the fit must stop where the
/// vibration reaches the floor, not read the flat round-off as zero growth of random sign (it did: 4.4 µm at
/// 6000 rpm, a sixth of the limit, came out "chatter").
#[test]
fn a_vibration_decayed_to_round_off_is_stable() {
    for depth in [4.4e-6, 6.0e-6, 9.7e-6, 13.3e-6] {
        let p = CuttingProblem {
            modes: vec![Mode::sdof(725.15, 1.2e6, 0.0045)],
            spindle_speed_rpm: 6000.0,
            depth_of_cut_m: depth,
            duration_s: 40.0 / (0.0045 * 2.0 * std::f64::consts::PI * 725.15),
            ..sdof(6000.0, depth)
        };
        assert!(limit(&p).depth_m > 20e-6);
        let run = simulate(&p, &NoProgress, &NeverCancel).unwrap();
        let g = run.growth.expect("fitted before the floor");
        assert_eq!(run.verdict, Verdict::Stable, "{depth} m: growth {g:?}");
        assert!(g.rate_per_s < -1.0, "{depth} m: {g:?}");
    }
}
