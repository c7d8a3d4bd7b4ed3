//! The kernel with balls: without balls (or with balls that never reach the wall) it is the linear kernel; with
//! balls that do, their impacts are counted and the verdict is read as stated.

use super::*;
use crate::physics::contact::ContactLaw;
use crate::physics::impact::{Ball, BallState, Friction, ImpactSystem, ModalDof};
use crate::physics::progress::{NeverCancel, NoProgress};
use crate::physics::stability::limit_depth_at;

const K_F: f64 = 2.0e9;
const F_N_HZ: f64 = 725.0;
const K_N_M: f64 = 1.2e6;
const ZETA: f64 = 0.02;

/// The 725 Hz SDOF of the linear kernel's tests as a modal bar (Φ_tip = ω/√k), with `balls` thesis-like balls
/// (Ø8 mm, 2.1 g) at Φ = 0.8 Φ_tip.
fn system(balls: usize, free_travel_m: f64, gravity_m_s2: [f64; 2]) -> ImpactSystem {
    let omega = 2.0 * std::f64::consts::PI * F_N_HZ;
    let phi_tip = omega / K_N_M.sqrt();
    let (m, r) = (2.1e-3, 4e-3);
    ImpactSystem {
        modes: vec![ModalDof { omega_rad_s: omega, damping_ratio: ZETA, phi_tip }],
        balls: (0..balls)
            .map(|_| Ball { mass_kg: m, radius_m: r, inertia_kg_m2: 0.4 * m * r * r, phi: vec![0.8 * phi_tip] })
            .collect(),
        free_travel_m,
        hertz_constant: 3.0e10,
        law: ContactLaw::Flores { restitution: 0.6 },
        friction: Friction { coefficient: 0.1, regularisation_speed_m_s: 1e-3 },
        gravity_m_s2,
        approach_speed_floor_m_s: 1e-4,
    }
}

fn cut(system: ImpactSystem, spindle_speed_rpm: f64, depth_of_cut_m: f64) -> BallCut {
    let initial_balls = system
        .balls
        .iter()
        .enumerate()
        .map(|(j, _)| BallState { x_m: 0.0, y_m: -0.5 * system.free_travel_m * (j % 2) as f64, ..BallState::default() })
        .collect();
    BallCut {
        system,
        initial_balls,
        direction_deg: 0.0,
        force_angle_deg: 0.0,
        specific_cutting_force_n_m2: K_F,
        depth_of_cut_m,
        feed_m_per_rev: 0.1e-3,
        spindle_speed_rpm,
        duration_s: 0.6,
        relative_tolerance: 1e-7,
        rms_acceleration_limit_m_s2: 100.0,
    }
}

fn limit_m(p: &BallCut) -> f64 {
    limit_depth_at(&stability_problem(&p.linear_problem(DEFAULT_STEPS_PER_MODE_PERIOD)), p.spindle_speed_rpm)
        .unwrap()
        .depth_m
}

#[test]
fn without_balls_it_integrates_the_linear_kernels_equations() {
    for (n, ratio) in [(13_600.0, 1.08), (13_600.0, 0.9), (16_400.0, 1.1)] {
        let mut p = cut(system(0, 1e-4, [0.0, -9.81]), n, 1e-6);
        p.depth_of_cut_m = ratio * limit_m(&p);
        let with = simulate_with_balls(&p, &NoProgress, &NeverCancel).unwrap();
        let lin = simulate(&p.linear_problem(DEFAULT_STEPS_PER_MODE_PERIOD), &NoProgress, &NeverCancel).unwrap();
        eprintln!(
            "{n} {ratio}: {:?} {:?} {:?} exit {:?} / {:?} {:?} {:?}",
            with.run.growth,
            with.run.chatter_frequency_hz,
            with.run.verdict_basis,
            with.run.first_exit_s,
            lin.growth,
            lin.chatter_frequency_hz,
            lin.verdict_basis
        );
        let (g, gl) = (with.run.growth.unwrap(), lin.growth.unwrap());
        eprintln!(
            "{n} rpm, {ratio} a_lim: growth {:.4} ± {:.4} (balls kernel) vs {:.4} 1/s (linear); {:?}/{:?}; {} steps",
            g.rate_per_s, g.std_error_per_s, gl.rate_per_s, with.run.verdict_basis, lin.verdict_basis, with.stats.steps
        );
        assert_eq!(with.run.verdict, lin.verdict, "{n} rpm, {ratio}");
        assert!((g.rate_per_s / gl.rate_per_s - 1.0).abs() < 0.02, "{} vs {}", g.rate_per_s, gl.rate_per_s);
        let (f, fl) = (with.run.chatter_frequency_hz.unwrap(), lin.chatter_frequency_hz.unwrap());
        assert!((f / fl - 1.0).abs() < 1e-3, "{f} vs {fl} Hz");
        assert_eq!(with.stats.impacts, 0);
    }
}

#[test]
fn balls_that_never_reach_the_wall_change_nothing() {
    let n = 13_600.0;
    let free = cut(system(3, 0.05, [0.0, 0.0]), n, 1e-6);
    let depth = 0.9 * limit_m(&free);
    let free = BallCut { depth_of_cut_m: depth, ..free };
    let none = BallCut { depth_of_cut_m: depth, ..cut(system(0, 0.05, [0.0, 0.0]), n, 1e-6) };
    let (a, b) = (
        simulate_with_balls(&free, &NoProgress, &NeverCancel).unwrap(),
        simulate_with_balls(&none, &NoProgress, &NeverCancel).unwrap(),
    );
    assert_eq!(a.stats.impacts, 0);
    let (ga, gb) = (a.run.growth.unwrap().rate_per_s, b.run.growth.unwrap().rate_per_s);
    assert!((ga / gb - 1.0).abs() < 1e-3, "{ga} vs {gb}");
    let scale = a.run.steady_deflection_m;
    let worst = a
        .run
        .normal_displacement_m
        .iter()
        .zip(&b.run.normal_displacement_m)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    // the same equations; the balls' components only change the step sequence (rtol 1e-7 over ~430 periods)
    assert!(worst < 1e-4 * scale, "largest difference {worst} m against y_eq {scale} m");
}

#[test]
fn balls_in_the_cut_impact_and_damp_it() {
    // the bare bar chatters at 1.5 × its limit and breaks the chip; six balls at the thesis's free travel hold it
    // at a bounded vibration (measured: a limit cycle of 23 µm RMS against 61 µm, the balls rolling on the wall)
    {
        let depth_ratio = 1.5;
        let bare = cut(system(0, 0.165e-3, [0.0, -9.81]), 13_600.0, 1e-6);
        let depth = depth_ratio * limit_m(&bare);
        let bare = BallCut { depth_of_cut_m: depth, ..bare };
        let damped = BallCut { depth_of_cut_m: depth, ..cut(system(6, 0.165e-3, [0.0, -9.81]), 13_600.0, 1e-6) };
        let (b, d) = (
            simulate_with_balls(&bare, &NoProgress, &NeverCancel).unwrap(),
            simulate_with_balls(&damped, &NoProgress, &NeverCancel).unwrap(),
        );
        eprintln!(
            "y_eq {:.3e} m, bare: {:?} {:?} rms {:.3e} m, growth {:?}; balls: {:?} {:?} rms {:.3e} m, f {:?}, growth {:?}, exit {:?}, {} impacts ({} settled), contact {:.3}, {} steps ({} rejected), min step {:.2e} s, out of cut {:.3}",
            b.run.steady_deflection_m,
            b.run.verdict,
            b.run.verdict_basis,
            b.run.rms_vibration_m,
            b.run.growth.map(|g| g.rate_per_s),
            d.run.verdict,
            d.run.verdict_basis,
            d.run.rms_vibration_m,
            d.run.chatter_frequency_hz,
            d.run.growth.map(|g| (g.rate_per_s, g.std_error_per_s)),
            d.run.first_exit_s,
            d.stats.impacts,
            d.stats.impacts_settled,
            d.stats.contact_fraction_settled,
            d.stats.steps,
            d.stats.rejected_steps,
            d.stats.min_step_s,
            d.run.out_of_cut_fraction
        );
        assert_eq!(b.run.verdict, Verdict::Chatter);
        assert!(d.stats.impacts > 0);
        // the balls bound the vibration below the bare bar's (here a limit cycle: chatter held, not removed)
        assert!(d.run.rms_vibration_m < 0.5 * b.run.rms_vibration_m);
        assert_eq!((d.run.verdict, d.run.verdict_basis), (Verdict::Chatter, VerdictBasis::LimitCycle));
    }
}

#[test]
fn a_cut_below_the_limit_with_balls_dies_out_and_is_stable() {
    let p = cut(system(6, 0.165e-3, [0.0, -9.81]), 13_600.0, 1e-6);
    let p = BallCut { depth_of_cut_m: 0.5 * limit_m(&p), ..p };
    let run = simulate_with_balls(&p, &NoProgress, &NeverCancel).unwrap().run;
    assert_eq!((run.verdict, run.verdict_basis), (Verdict::Stable, VerdictBasis::Decayed), "{:?}", run.growth);
    assert!(run.rms_acceleration_m_s2 < 1.0, "{}", run.rms_acceleration_m_s2);
}
