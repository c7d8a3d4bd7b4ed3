//! Known-answer tests of the impact solver: a ball bouncing on a fixed cavity wall for every contact law, and the
//! linear limit (no balls touching) against the exact steady state.

use super::*;
use crate::physics::contact::{ContactLaw, hertz_type_rebound_ratio};
use crate::physics::{NeverCancel, NoProgress};

fn wall_system(law: ContactLaw) -> ImpactSystem {
    ImpactSystem {
        // one stiff, undamped mode; the ball sits at a node (Φ = 0) so the wall does not move
        modes: vec![ModalDof { omega_rad_s: 1000.0, damping_ratio: 0.0, phi_tip: 1.0 }],
        balls: vec![Ball {
            mass_kg: 0.0021071,
            radius_m: 0.004,
            inertia_kg_m2: 0.4 * 0.0021071 * 0.004 * 0.004,
            phi: vec![0.0],
        }],
        free_travel_m: 1.65e-4,
        hertz_constant: 2.0e10,
        law,
        friction: Friction { coefficient: 0.0, regularisation_speed_m_s: 1e-3 },
        gravity_m_s2: [0.0, 0.0],
        approach_speed_floor_m_s: 1e-6,
    }
}

/// Rebound speed ratio measured by the full solver for one normal impact at `v0`.
pub(crate) fn measured_rebound(law: ContactLaw, v0: f64) -> f64 {
    let sys = wall_system(law);
    let c = sys.free_travel_m;
    let t_hit = c / v0;
    let init = InitialState::new(
        vec![0.0; 2],
        vec![0.0; 2],
        vec![BallState { x_m: 0.0, y_m: 0.0, vx_m_s: v0, vy_m_s: 0.0, spin_rad_s: 0.0 }],
    );
    let set = RunSettings {
        t_end_s: t_hit * 1.5,
        t_measure_from_s: 0.0,
        sample_dt_s: t_hit / 100.0,
        max_output_points: 10,
        rtol: 1e-9,
        max_steps: 10_000_000,
        windows: 1,
    };
    let out = simulate(&sys, &Excitation::default(), &init, &set, &NoProgress, &NeverCancel).unwrap();
    assert_eq!(out.balls[0].impacts_total, 1, "exactly one impact");
    assert!(out.ledger.balance_relative_error < 1e-9 || out.ledger.external_work_j == 0.0);
    -out.final_state.balls[0].vx_m_s / v0
}

#[test]
fn hertz_type_laws_follow_their_restitution_relation() {
    for e in [0.3, 0.4, 0.6, 0.8, 0.95] {
        for law in [
            ContactLaw::HuntCrossley { restitution: e },
            ContactLaw::LankaraniNikravesh { restitution: e },
            ContactLaw::Flores { restitution: e },
            ContactLaw::HuGuo { restitution: e },
        ] {
            let measured = measured_rebound(law, 0.05);
            let expected = hertz_type_rebound_ratio(law.hysteresis_factor().unwrap());
            assert!((measured / expected - 1.0).abs() < 1e-5, "{law:?}: measured {measured}, relation {expected}");
        }
    }
    // elastic Hertz returns the speed
    assert!((measured_rebound(ContactLaw::Hertz, 0.05) - 1.0).abs() < 1e-6);
}

#[test]
fn flores_rebound_matches_the_independent_implementation() {
    for (e, independent) in [(0.4, 0.363), (0.6, 0.577), (0.8, 0.789), (0.95, 0.947)] {
        let m = measured_rebound(ContactLaw::Flores { restitution: e }, 0.05);
        assert!((m / independent - 1.0).abs() < 0.01, "e = {e}: {m} vs {independent}");
    }
}

/// Linear spring–dashpot, force clipped at zero: the ball leaves when k δ + c δ̇ = 0, before δ returns to 0.
fn kelvin_voigt_clipped_ratio(k: f64, c: f64, m: f64) -> f64 {
    let wn = (k / m).sqrt();
    let z = c / (2.0 * (k * m).sqrt());
    let wd = wn * (1.0 - z * z).sqrt();
    // δ(t) = (v/wd) e^{−z wn t} sin(wd t), δ̇ = v e^{−z wn t}(cos wd t − z wn/wd sin wd t); find k δ + c δ̇ = 0 after t>0
    let f = |t: f64| {
        let e = (-z * wn * t).exp();
        let d = e * (wd * t).sin() / wd;
        let dd = e * ((wd * t).cos() - z * wn / wd * (wd * t).sin());
        (k * d + c * dd, dd)
    };
    let (mut a, mut b) = (0.5 * std::f64::consts::PI / wd, std::f64::consts::PI / wd);
    for _ in 0..200 {
        let mid = 0.5 * (a + b);
        if f(mid).0 > 0.0 { a = mid } else { b = mid }
    }
    -f(0.5 * (a + b)).1
}

#[test]
fn kelvin_voigt_matches_the_clipped_oscillator() {
    let m = 0.0021071;
    for e in [0.3, 0.6, 0.9] {
        let law = ContactLaw::kelvin_voigt_from_restitution(2.0e8, e, m);
        let ContactLaw::KelvinVoigt { stiffness_n_m, damping_n_s_m } = law else { unreachable!() };
        let expected = kelvin_voigt_clipped_ratio(stiffness_n_m, damping_n_s_m, m);
        let measured = measured_rebound(law, 0.05);
        assert!((measured / expected - 1.0).abs() < 1e-5, "e = {e}: {measured} vs {expected}");
        // clipping makes the rebound slightly faster than the unclipped e
        assert!(measured > e);
    }
}

#[test]
fn friction_spins_up_an_oblique_ball_and_dissipates() {
    let mut sys = wall_system(ContactLaw::Flores { restitution: 0.6 });
    sys.friction.coefficient = 0.1;
    // off-centre start, so the ball meets the wall obliquely (a radial path would have no tangential slip)
    let init = InitialState::new(
        vec![0.0; 2],
        vec![0.0; 2],
        vec![BallState { x_m: 0.0, y_m: -1.0e-4, vx_m_s: 0.05, vy_m_s: 0.0, spin_rad_s: 0.0 }],
    );
    let t_hit = (1.65e-4f64.powi(2) - 1.0e-4f64.powi(2)).sqrt() / 0.05;
    let set = RunSettings {
        t_end_s: t_hit * 1.4,
        t_measure_from_s: 0.0,
        sample_dt_s: t_hit / 100.0,
        max_output_points: 10,
        rtol: 1e-9,
        max_steps: 10_000_000,
        windows: 1,
    };
    let out = simulate(&sys, &Excitation::default(), &init, &set, &NoProgress, &NeverCancel).unwrap();
    assert_eq!(out.balls[0].impacts_total, 1);
    assert!(out.final_state.balls[0].spin_rad_s.abs() > 0.1, "friction must spin the ball");
    assert!(out.ledger.friction_loss_j > 0.0 && out.ledger.contact_dissipation_j > 0.0);
    // energy lost = contact + friction dissipation (no external work here)
    let l = out.ledger;
    let closure = (l.delta_ball_energy_j + l.contact_dissipation_j + l.friction_loss_j).abs();
    assert!(closure < 1e-9 * l.contact_dissipation_j.abs().max(1e-30) * 1e3, "ledger {l:?}");
}

#[test]
fn without_contacts_the_bar_is_the_exact_linear_steady_state() {
    // ball far from the wall never touches: RMS of the tip = |H| F /√2 after the transient
    let omega = 4556.3;
    let zeta = 0.0045;
    let phi_tip = 4.935;
    let sys = ImpactSystem {
        modes: vec![ModalDof { omega_rad_s: omega, damping_ratio: zeta, phi_tip }],
        balls: vec![],
        free_travel_m: 1.65e-4,
        hertz_constant: 2.0e10,
        law: ContactLaw::Flores { restitution: 0.6 },
        friction: Friction { coefficient: 0.1, regularisation_speed_m_s: 1e-3 },
        gravity_m_s2: [0.0, -9.81],
        approach_speed_floor_m_s: 1e-4,
    };
    let wf = 0.98 * omega;
    let exc = Excitation {
        harmonics: vec![HarmonicForce {
            force_x_n: 1.78,
            force_y_n: 2.136,
            omega_rad_s: wf,
            phase_x_rad: 0.0,
            phase_y_rad: 0.0,
        }],
        series: None,
    };
    let period = 2.0 * std::f64::consts::PI / wf;
    let init = InitialState::new(vec![0.0; 2], vec![0.0; 2], vec![]);
    let set = RunSettings {
        t_end_s: 800.0 * period,
        t_measure_from_s: 200.0 * period,
        sample_dt_s: period / 64.0,
        max_output_points: 1000,
        rtol: 1e-7,
        max_steps: 10_000_000,
        windows: 4,
    };
    let out = simulate(&sys, &exc, &init, &set, &NoProgress, &NeverCancel).unwrap();
    let h = phi_tip * phi_tip / ((omega * omega - wf * wf).powi(2) + (2.0 * zeta * omega * wf).powi(2)).sqrt();
    let exact = h * 1.78 / 2f64.sqrt();
    assert!((out.rms_tip_m[0] / exact - 1.0).abs() < 2e-3, "{} vs {exact}", out.rms_tip_m[0]);
    assert!(out.ledger.balance_relative_error < 1e-6, "{:?}", out.ledger);
    assert_eq!(out.solver.steps, 0, "no integration steps without contacts");
}

/// The README's rebound table: measured rebound ratio for each law and requested e (printed with --nocapture).
#[test]
fn rebound_table() {
    let m = 0.0021071;
    println!("| requested e | Hunt–Crossley | Lankarani–Nikravesh | Flores | Hu–Guo | Kelvin–Voigt (k = 2e8 N/m) |");
    println!("|---|---|---|---|---|---|");
    for e in [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95] {
        let row: Vec<String> = [
            ContactLaw::HuntCrossley { restitution: e },
            ContactLaw::LankaraniNikravesh { restitution: e },
            ContactLaw::Flores { restitution: e },
            ContactLaw::HuGuo { restitution: e },
            ContactLaw::kelvin_voigt_from_restitution(2.0e8, e, m),
        ]
        .iter()
        .map(|l| format!("{:.4}", measured_rebound(*l, 0.05)))
        .collect();
        println!("| {e} | {} |", row.join(" | "));
        let flores = measured_rebound(ContactLaw::Flores { restitution: e }, 0.05);
        assert!(flores < e && flores > 0.85 * e, "Flores stays close below the requested e");
    }
}

/// A run stopped in the middle of a contact and continued from its final state is the same hybrid system as one
/// uninterrupted run: the final state carries the contact law's memory (the approach speed δ̇⁻), so the rebound is
/// the same. Without it the continued contact takes the current (smaller) normal speed as δ̇⁻, a stiffer dashpot.
#[test]
fn a_run_continued_mid_contact_keeps_the_contact_memory() {
    let law = ContactLaw::Flores { restitution: 0.6 };
    let v0 = 0.05;
    let uninterrupted = measured_rebound(law, v0);
    let sys = wall_system(law);
    let t_hit = sys.free_travel_m / v0;
    let settings = |t_end_s: f64| RunSettings {
        t_end_s,
        t_measure_from_s: 0.0,
        sample_dt_s: t_end_s / 100.0,
        max_output_points: 10,
        rtol: 1e-9,
        max_steps: 10_000_000,
        windows: 1,
    };
    let start = InitialState::new(
        vec![0.0; 2],
        vec![0.0; 2],
        vec![BallState { x_m: 0.0, y_m: 0.0, vx_m_s: v0, vy_m_s: 0.0, spin_rad_s: 0.0 }],
    );
    // the Hertz contact lasts ~37 µs at 0.05 m/s: stop 10 µs into it
    let first =
        simulate(&sys, &Excitation::default(), &start, &settings(t_hit + 1e-5), &NoProgress, &NeverCancel).unwrap();
    let mid = first.final_state;
    let v_app = mid.contact_approach_speed_m_s[0].expect("stopped inside the contact");
    assert!((v_app / v0 - 1.0).abs() < 1e-6, "δ̇⁻ = {v_app}");
    assert!(mid.balls[0].vx_m_s > 0.0 && mid.balls[0].vx_m_s < v0, "still compressing: {}", mid.balls[0].vx_m_s);
    let rest = settings(0.5 * t_hit);
    let cont = simulate(&sys, &Excitation::default(), &mid, &rest, &NoProgress, &NeverCancel).unwrap();
    let continued = -cont.final_state.balls[0].vx_m_s / v0;
    assert!((continued / uninterrupted - 1.0).abs() < 1e-6, "{continued} vs {uninterrupted}");
    // the counter-check: without the memory the rebound differs
    let forgetful = InitialState { contact_approach_speed_m_s: Vec::new(), ..mid };
    let out = simulate(&sys, &Excitation::default(), &forgetful, &rest, &NoProgress, &NeverCancel).unwrap();
    let forgot = -out.final_state.balls[0].vx_m_s / v0;
    assert!((forgot / uninterrupted - 1.0).abs() > 0.01, "{forgot} vs {uninterrupted}");
}

#[test]
fn fast_tanh_matches_libm_within_its_stated_error() {
    let mut worst: f64 = 0.0;
    for k in -40_000..=40_000 {
        let x = k as f64 * 5e-4 + 1e-7;
        worst = worst.max((super::rhs::tanh_fast(x) - x.tanh()).abs());
    }
    assert!(worst < 4e-16, "worst absolute error {worst:e}");
    assert_eq!(super::rhs::tanh_fast(25.0), 1.0);
    assert_eq!(super::rhs::tanh_fast(-25.0), -1.0);
    assert_eq!(super::rhs::tanh_fast(0.0), 0.0);
}
