//! The stability limit with an uncertainty band (issue 15 item 5): modal parameters with standard uncertainties
//! → quantiles of the limiting depth at chosen spindle speeds, by Monte Carlo and by linearisation, and the safe
//! depth at a requested confidence.
//!
//! * **Monte Carlo**: every draw perturbs each mode's f_n, k and ζ independently by a normal deviate times its
//!   standard uncertainty (redrawn while a value leaves its physical range: f, k > 0, 0 < ζ < 1 — a truncated
//!   normal, stated), solves the exact limit at every speed, and the quantiles are the empirical ones (linear
//!   interpolation between order statistics). Draw d uses its own seeded stream, so the result is the same for
//!   any thread count.
//! * **Linearised**: a(θ) ≈ a(θ₀) + ∇a·δθ, so a is normal with σ_a² = Σ (∂a/∂θ_i σ_i)²; the gradient by central
//!   differences (step 1e-3 σ_i). It holds where a is smooth in θ over ±2σ — not at lobe intersections, where the
//!   limiting lobe switches, nor on a lobe's steep flank when f_n is uncertain; the Monte Carlo band is the
//!   reference there.
//!
//! The safe depth at confidence c is the (1 − c) quantile of the limit divided by the safety factor: with
//! probability c (under the stated uncertainties) the true limit lies above the limit it was computed from.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::envelope::limit_at_speed;
use super::error::{StabilityError, require_positive};
use super::grid::ChatterGrid;
use super::model::{Mode, StabilityProblem, validate_problem};
use super::{check_lobe_count, error::require_finite};
use crate::physics::signal::stats::quantile_sorted;

/// Standard uncertainties of one mode's parameters (≥ 0; 0 = known exactly).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModeUncertainty {
    pub natural_frequency_hz: f64,
    pub stiffness_n_m: f64,
    pub damping_ratio: f64,
}

/// What band to compute.
#[derive(Debug, Clone, PartialEq)]
pub struct BandQuery {
    /// Speeds inside the problem's range [rev/min].
    pub spindle_speeds_rpm: Vec<f64>,
    /// Probabilities of the quantiles, each in (0, 1) (e.g. 0.05, 0.5, 0.95).
    pub probabilities: Vec<f64>,
    /// Monte Carlo draws (0: linearised only).
    pub draws: usize,
    pub seed: u64,
}

/// Quantiles of the limiting depth [m], `[probability][speed]`.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitBand {
    pub spindle_speeds_rpm: Vec<f64>,
    pub probabilities: Vec<f64>,
    /// The limit with the nominal parameters.
    pub nominal_m: Vec<f64>,
    /// Standard deviation of the linearised limit.
    pub linearised_std_m: Vec<f64>,
    pub linearised_m: Vec<Vec<f64>>,
    /// Empty without draws.
    pub monte_carlo_m: Vec<Vec<f64>>,
    pub draws: usize,
    /// Redraws needed to keep parameters in range (a large count says the band is far from normal).
    pub redraws: usize,
}

/// Most Monte Carlo draws per request.
pub const MAX_DRAWS: usize = 100_000;

fn check(p: &StabilityProblem, unc: &[ModeUncertainty], q: &BandQuery) -> Result<(), StabilityError> {
    validate_problem(p)?;
    if unc.len() != p.modes.len() {
        return Err(StabilityError::OutOfRange {
            field: "uncertainty".into(),
            value: unc.len() as f64,
            min: p.modes.len() as f64,
            max: p.modes.len() as f64,
        });
    }
    for (j, u) in unc.iter().enumerate() {
        for (name, v) in [
            ("natural_frequency_hz", u.natural_frequency_hz),
            ("stiffness_n_m", u.stiffness_n_m),
            ("damping_ratio", u.damping_ratio),
        ] {
            let field = format!("uncertainty[{j}].{name}");
            require_finite(&field, v)?;
            if v < 0.0 {
                return Err(StabilityError::OutOfRange { field, value: v, min: 0.0, max: f64::INFINITY });
            }
        }
    }
    if q.spindle_speeds_rpm.is_empty() || q.spindle_speeds_rpm.len() > 10_000 {
        return Err(StabilityError::OutOfRange {
            field: "spindle_speeds_rpm".into(),
            value: q.spindle_speeds_rpm.len() as f64,
            min: 1.0,
            max: 10_000.0,
        });
    }
    for (i, n) in q.spindle_speeds_rpm.iter().enumerate() {
        let field = format!("spindle_speeds_rpm[{i}]");
        require_positive(&field, *n)?;
        if !p.spindle_speed_rpm.contains(*n) {
            return Err(StabilityError::SpeedOutsideRange {
                field,
                value: *n,
                from_rpm: p.spindle_speed_rpm.from_rpm,
                to_rpm: p.spindle_speed_rpm.to_rpm,
            });
        }
    }
    for (i, pr) in q.probabilities.iter().enumerate() {
        if !(pr.is_finite() && *pr > 0.0 && *pr < 1.0) {
            return Err(StabilityError::OutOfRange {
                field: format!("probabilities[{i}]"),
                value: *pr,
                min: 0.0,
                max: 1.0,
            });
        }
    }
    if q.draws > MAX_DRAWS {
        return Err(StabilityError::OutOfRange {
            field: "draws".into(),
            value: q.draws as f64,
            min: 0.0,
            max: MAX_DRAWS as f64,
        });
    }
    Ok(())
}

/// The exact limits of `modes` at `speeds` (the problem's other data).
fn limits(p: &StabilityProblem, modes: &[Mode], speeds: &[f64]) -> Result<Vec<f64>, StabilityError> {
    let pp = StabilityProblem { modes: modes.to_vec(), ..p.clone() };
    let sys = validate_problem(&pp)?;
    let grid = ChatterGrid::build(&sys, p.spindle_speed_rpm.to_rpm)?;
    check_lobe_count(&grid, p.spindle_speed_rpm.from_rpm)?;
    speeds
        .iter()
        .map(|&n| {
            limit_at_speed(&sys, &grid, n)
                .map(|e| e.depth_m)
                .ok_or(StabilityError::NoLimitAtSpeed { field: "spindle_speeds_rpm".into(), spindle_speed_rpm: n })
        })
        .collect()
}

/// The parameter vector (f, k, ζ per mode) and its uncertainties.
fn params(modes: &[Mode], unc: &[ModeUncertainty]) -> (Vec<f64>, Vec<f64>) {
    let theta = modes.iter().flat_map(|m| [m.natural_frequency_hz, m.stiffness_n_m, m.damping_ratio]).collect();
    let sigma = unc.iter().flat_map(|u| [u.natural_frequency_hz, u.stiffness_n_m, u.damping_ratio]).collect();
    (theta, sigma)
}

fn with_params(modes: &[Mode], theta: &[f64]) -> Vec<Mode> {
    modes
        .iter()
        .enumerate()
        .map(|(j, m)| Mode {
            natural_frequency_hz: theta[3 * j],
            stiffness_n_m: theta[3 * j + 1],
            damping_ratio: theta[3 * j + 2],
            direction_deg: m.direction_deg,
        })
        .collect()
}

fn in_range(i: usize, v: f64) -> bool {
    if i % 3 == 2 { v > 0.0 && v < 1.0 } else { v > 0.0 }
}

/// A standard normal deviate by Box–Muller (rand_distr is not a dependency; two uniforms per deviate is plenty
/// for a few thousand draws).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Φ⁻¹(p), the standard normal quantile (Acklam's rational approximation, relative error < 1.2e-9; written out
/// because no dependency of ours has it).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] =
        [7.784_695_709_041_462e-3, 3.224_671_290_700_398e-1, 2.445_134_137_142_996, 3.754_408_661_907_416];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// The band of the stability limit at the query's speeds.
pub fn limit_band(p: &StabilityProblem, unc: &[ModeUncertainty], q: &BandQuery) -> Result<LimitBand, StabilityError> {
    check(p, unc, q)?;
    let speeds = &q.spindle_speeds_rpm;
    let nominal = limits(p, &p.modes, speeds)?;
    let (theta, sigma) = params(&p.modes, unc);
    // linearised: central differences, step 1e-3 σ (a σ of 0 contributes nothing)
    let mut var = vec![0.0; speeds.len()];
    for i in 0..theta.len() {
        if sigma[i] == 0.0 {
            continue;
        }
        let h = 1e-3 * sigma[i];
        let (mut up, mut dn) = (theta.clone(), theta.clone());
        up[i] += h;
        dn[i] -= h;
        if !in_range(i, up[i]) || !in_range(i, dn[i]) {
            return Err(StabilityError::OutOfRange {
                field: format!("uncertainty[{}]", i / 3),
                value: sigma[i],
                min: 0.0,
                max: theta[i],
            });
        }
        let (a_up, a_dn) =
            (limits(p, &with_params(&p.modes, &up), speeds)?, limits(p, &with_params(&p.modes, &dn), speeds)?);
        for s in 0..speeds.len() {
            let g = (a_up[s] - a_dn[s]) / (2.0 * h);
            var[s] += (g * sigma[i]).powi(2);
        }
    }
    let std: Vec<f64> = var.iter().map(|v| v.sqrt()).collect();
    let linearised = q
        .probabilities
        .iter()
        .map(|&pr| nominal.iter().zip(&std).map(|(a, s)| a + normal_quantile(pr) * s).collect())
        .collect();
    // Monte Carlo
    let draws: Vec<Result<(Vec<f64>, usize), StabilityError>> = (0..q.draws)
        .into_par_iter()
        .map(|d| {
            let mut rng = ChaCha8Rng::seed_from_u64(q.seed ^ (d as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let mut redraws = 0usize;
            let drawn: Vec<f64> = theta
                .iter()
                .zip(&sigma)
                .enumerate()
                .map(|(i, (t, s))| {
                    loop {
                        let v = t + s * normal(&mut rng);
                        if in_range(i, v) || redraws > 1000 {
                            break v;
                        }
                        redraws += 1;
                    }
                })
                .collect();
            Ok((limits(p, &with_params(&p.modes, &drawn), speeds)?, redraws))
        })
        .collect();
    let mut per_speed = vec![Vec::with_capacity(q.draws); speeds.len()];
    let mut redraws = 0;
    for d in draws {
        let (a, r) = d?;
        redraws += r;
        for (s, v) in a.into_iter().enumerate() {
            per_speed[s].push(v);
        }
    }
    let monte_carlo = if q.draws == 0 {
        Vec::new()
    } else {
        per_speed.iter_mut().for_each(|v| v.sort_by(f64::total_cmp));
        q.probabilities.iter().map(|&pr| per_speed.iter().map(|v| quantile_sorted(v, pr)).collect()).collect()
    };
    Ok(LimitBand {
        spindle_speeds_rpm: speeds.clone(),
        probabilities: q.probabilities.clone(),
        nominal_m: nominal,
        linearised_std_m: std,
        linearised_m: linearised,
        monte_carlo_m: monte_carlo,
        draws: q.draws,
        redraws,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::stability::{SpeedRange, stability_diagram};

    #[test]
    fn normal_quantiles_are_the_tabulated_ones() {
        for (p, z) in
            [(0.5, 0.0), (0.95, 1.644_853_626_951_472), (0.05, -1.644_853_626_951_472), (0.999, 3.090_232_306_167_813)]
        {
            assert!((normal_quantile(p) - z).abs() < 2e-9, "{p}: {}", normal_quantile(p));
        }
    }

    /// Issue 15, Done-when 3: the thesis bar's first mode (725 Hz, tip stiffness 1.2e6 N/m, ζ 0.02) with 0.2 %, 3 %
    /// and 5 % standard uncertainties on f, k, ζ: at the bottoms of three lobes (where the limit is smooth in the
    /// parameters) the 5 % and 95 % limits of 2000 Monte Carlo draws and of the linearisation agree within 5 %, and
    /// the safe depth at 95 % confidence lies below the nominal one.
    #[test]
    fn monte_carlo_and_linearised_bands_agree_where_the_limit_is_smooth() {
        let p = StabilityProblem::sdof(725.0, 1.2e6, 0.02, 2e9, SpeedRange { from_rpm: 4000.0, to_rpm: 20000.0 }, 400);
        let d = stability_diagram(&p).unwrap();
        // the bottom of every lobe whose lowest envelope point lies inside the range (not at its ends)
        let last = d.envelope.len() - 1;
        let mut speeds = Vec::new();
        let mut lobes: Vec<u32> = d.envelope.iter().map(|e| e.lobe_index).collect();
        lobes.dedup();
        for k in lobes {
            let (i, best) = d
                .envelope
                .iter()
                .enumerate()
                .filter(|(_, e)| e.lobe_index == k)
                .min_by(|a, b| a.1.depth_m.total_cmp(&b.1.depth_m))
                .unwrap();
            if i > 0 && i < last {
                speeds.push(best.spindle_speed_rpm);
            }
        }
        assert!(speeds.len() >= 3, "three lobe bottoms in 4000-20000 rpm: {speeds:?}");
        let unc = [ModeUncertainty {
            natural_frequency_hz: 0.002 * 725.0,
            stiffness_n_m: 0.03 * 1.2e6,
            damping_ratio: 0.05 * 0.02,
        }];
        let q = BandQuery { spindle_speeds_rpm: speeds.clone(), probabilities: vec![0.05, 0.95], draws: 2000, seed: 7 };
        let band = limit_band(&p, &unc, &q).unwrap();
        assert_eq!(band.redraws, 0);
        for (s, speed) in speeds.iter().enumerate() {
            for i in 0..2 {
                let (mc, lin) = (band.monte_carlo_m[i][s], band.linearised_m[i][s]);
                assert!(
                    (mc / lin - 1.0).abs() < 0.05,
                    "speed {} p {}: MC {mc:e} vs linearised {lin:e}",
                    speed,
                    q.probabilities[i]
                );
            }
            println!(
                "band at {:.0} rpm: nominal {:.3} µm; 5 %: MC {:.3} / linearised {:.3} µm; 95 %: MC {:.3} / {:.3} µm",
                speed,
                band.nominal_m[s] * 1e6,
                band.monte_carlo_m[0][s] * 1e6,
                band.linearised_m[0][s] * 1e6,
                band.monte_carlo_m[1][s] * 1e6,
                band.linearised_m[1][s] * 1e6
            );
            let safe95 = band.monte_carlo_m[0][s] / 1.5;
            assert!(safe95 < band.nominal_m[s] / 1.5, "the safe depth at 95 % lies below the nominal one");
            // the band is a real one: k and ζ enter a_lim ∝ kζ(1+ζ) about linearly, σ ≈ 5.8 % of the limit
            let rel = band.linearised_std_m[s] / band.nominal_m[s];
            assert!(rel > 0.04 && rel < 0.08, "relative σ {rel}");
        }
    }

    #[test]
    fn the_band_is_reproducible_and_checked() {
        let p = StabilityProblem::sdof(725.0, 1.2e6, 0.02, 2e9, SpeedRange { from_rpm: 4000.0, to_rpm: 20000.0 }, 400);
        let unc = [ModeUncertainty { natural_frequency_hz: 1.0, stiffness_n_m: 1e4, damping_ratio: 1e-3 }];
        let q = BandQuery { spindle_speeds_rpm: vec![9000.0], probabilities: vec![0.05], draws: 50, seed: 3 };
        assert_eq!(limit_band(&p, &unc, &q).unwrap(), limit_band(&p, &unc, &q).unwrap());
        let bad = BandQuery { spindle_speeds_rpm: vec![30000.0], ..q.clone() };
        assert!(limit_band(&p, &unc, &bad).is_err());
        let neg = [ModeUncertainty { damping_ratio: -1.0, ..unc[0] }];
        let e = limit_band(&p, &neg, &q).unwrap_err().to_string();
        assert!(e.contains("uncertainty[0].damping_ratio"), "{e}");
    }
}
