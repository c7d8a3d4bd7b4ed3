//! Regenerative boring with the impact damper's balls in the bar (issue 15 items 1–2): the modal bar of the impact
//! solver ([`ImpactSystem`]: modes in X and Y, Hertz–Flores contact, Coulomb friction and spin, gravity) driven by the
//! chip's force with the surface of one revolution earlier as its delayed input.
//!
//! # Model
//! The X plane is the chip-thickness side: the tool's displacement along the surface normal n is y = cos α · X_tip
//! (α = 90° − κ_r, as the stability route's bar modes), and the chip's force F = K_f a_p max(h, 0) with
//! h = h₀ + z(t − T) − y loads mode i of the X plane with Φ_i(tip) cos(β − α) F — exactly the linear kernel's
//! force share, so without balls the two kernels integrate the same equations ([`super::simulate`]). The Y plane (the
//! cutting-speed direction) gets the force's tangential component Φ_i(tip) sin β F; it does not change h, and
//! reaches the chip only through the balls. The surface z follows the linear kernel's rule (z = y while cutting,
//! z(t − T) + h₀ while out of the cut; z = 0 before the start).
//!
//! # Integration
//! One Dormand–Prince 5(4) pair with error control (the impact solver's stepper, [`Dopri5`]) on the whole state —
//! modal coordinates and every ball — throughout: the impact solver's exact free flight does not apply, because the
//! chip's force depends on the state and on its own past. The delayed surface at a stage time is the cubic Hermite
//! interpolant of the (z, ż) stored at accepted step ends, which the step-size limit (an eighth of a revolution and
//! of the fastest mode period) keeps at least one step in the past. A contact's approach speed δ̇⁻ (which the
//! Hunt–Crossley-type laws divide by) is fixed at the accepted step in which it opens, from the normal speed
//! interpolated at the crossing (at least the floor); a stage that finds a new contact inside a step uses its own
//! normal speed until then. The force laws are continuous at δ = 0 (∝ δ^{3/2}), so onsets need no event location:
//! the error control shortens the steps around them.
//!
//! # Verdict
//! Read with balls ([`Reading::Nonlinear`]): stable when the vibration has died out by the end of the run (over its
//! last tenth, RMS about the mean below 1 % of the steady deflection, where the engagement transient starts);
//! otherwise chatter — the tool leaving the cut, a growth of ln RMS (about each window's mean: resting balls shift the
//! equilibrium) beyond two standard errors, or a vibration the balls hold at an amplitude (limit cycle). A slope
//! fitted through a chaotic, bursting vibration is reported but does not make it stable: its regression error
//! ignores the bursts' correlation, and a slowly fading limit cycle still marks the surface.

use std::collections::VecDeque;
use std::f64::consts::PI;

use crate::physics::impact::free::{BallState, cavity};
use crate::physics::impact::rk::{Controller, Dopri5, hermite};
use crate::physics::impact::{ImpactError, ImpactSystem, tanh_fast};
use crate::physics::progress::{Cancel, Progress};
use crate::physics::stability::Mode;

use super::assess::{CuttingRun, Facts, Reading, Series, assess};
use super::{CuttingError, CuttingProblem, MIN_STEPS_PER_MODE_PERIOD, SAMPLES_PER_MODE_PERIOD, validate};

/// Most accepted + rejected steps one run may take.
pub const MAX_BALL_CUT_STEPS: u64 = 40_000_000;

/// A cut with the impact damper's balls in the bar.
#[derive(Debug, Clone, PartialEq)]
pub struct BallCut {
    /// The bar's modes (both planes) and the balls; built as for the forced-response jobs.
    pub system: ImpactSystem,
    /// The balls at the start (the bar is at rest and undeflected).
    pub initial_balls: Vec<BallState>,
    /// α, the X plane's direction from the surface normal (deg): 90° − κ_r.
    pub direction_deg: f64,
    /// β, the cutting force's angle from the normal (deg); its tangential share loads the Y plane.
    pub force_angle_deg: f64,
    pub specific_cutting_force_n_m2: f64,
    pub depth_of_cut_m: f64,
    pub feed_m_per_rev: f64,
    pub spindle_speed_rpm: f64,
    pub duration_s: f64,
    /// Relative tolerance of the error control (the impact solver's default is 1e-7).
    pub relative_tolerance: f64,
    pub rms_acceleration_limit_m_s2: f64,
}

/// What the integrator and the balls did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BallCutStats {
    pub steps: u64,
    pub rejected_steps: u64,
    pub min_step_s: f64,
    /// Contacts opened over the run, and in the settled window.
    pub impacts: u64,
    pub impacts_settled: u64,
    /// Mean over balls of the share of the settled window spent touching the wall (steps ending in contact).
    pub contact_fraction_settled: f64,
}

/// A run with balls: the cut as the linear kernel reports it, and the balls' statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct BallCuttingRun {
    pub run: CuttingRun,
    pub stats: BallCutStats,
}

impl BallCut {
    /// The X plane's modes at the tool point in the stability kernel's terms (f, k = ω²/Φ(tip)², ζ, α): the linear
    /// route's modes of this bar, and what [`super::simulate`] integrates without balls.
    pub fn linear_modes(&self) -> Vec<Mode> {
        self.system
            .modes
            .iter()
            .map(|m| Mode {
                natural_frequency_hz: m.omega_rad_s / (2.0 * PI),
                stiffness_n_m: m.omega_rad_s * m.omega_rad_s / (m.phi_tip * m.phi_tip),
                damping_ratio: m.damping_ratio,
                direction_deg: self.direction_deg,
            })
            .collect()
    }

    /// The linear kernel's problem with the same modes and cut (its checks are this kernel's too).
    pub fn linear_problem(&self, steps_per_mode_period: u32) -> CuttingProblem {
        CuttingProblem {
            modes: self.linear_modes(),
            force_angle_deg: self.force_angle_deg,
            specific_cutting_force_n_m2: self.specific_cutting_force_n_m2,
            depth_of_cut_m: self.depth_of_cut_m,
            feed_m_per_rev: self.feed_m_per_rev,
            spindle_speed_rpm: self.spindle_speed_rpm,
            duration_s: self.duration_s,
            steps_per_mode_period,
            rms_acceleration_limit_m_s2: self.rms_acceleration_limit_m_s2,
        }
    }
}

fn damper_error(e: ImpactError) -> CuttingError {
    match e {
        ImpactError::Invalid { field, reason } => CuttingError::Damper { field, reason },
        ImpactError::NonFinite { time_s } => CuttingError::NonFinite { time_s },
        ImpactError::Cancelled => CuttingError::Cancelled,
        other => CuttingError::Damper { field: "damper".into(), reason: other.to_string() },
    }
}

/// The surface left at the tool: (t, z, ż) at accepted step ends, the last revolution and a little more.
struct Surface {
    points: VecDeque<(f64, f64, f64)>,
}

impl Surface {
    /// z and ż at time τ (the nominal surface, 0, before the start).
    fn at(&self, tau: f64) -> (f64, f64) {
        if tau <= 0.0 {
            return (0.0, 0.0);
        }
        let k = self.points.partition_point(|p| p.0 <= tau);
        if k == 0 {
            return (self.points[0].1, self.points[0].2);
        }
        if k >= self.points.len() {
            let p = self.points[self.points.len() - 1];
            return (p.1, p.2);
        }
        let (a, b) = (self.points[k - 1], self.points[k]);
        let h = b.0 - a.0;
        let s = (tau - a.0) / h;
        // value and slope of the cubic Hermite interpolant
        let z = hermite(a.1, a.2, b.1, b.2, h, s);
        let zd =
            6.0 * (s * s - s) * (a.1 - b.1) / h + (3.0 * s * s - 4.0 * s + 1.0) * a.2 + (3.0 * s * s - 2.0 * s) * b.2;
        (z, zd)
    }

    /// Forgets points more than `keep_s` before `t`, keeping one before that span.
    fn prune(&mut self, t: f64, keep_s: f64) {
        while self.points.len() > 2 && self.points[1].0 < t - keep_s {
            self.points.pop_front();
        }
    }
}

/// Fixed coefficients of the right-hand side.
struct Coef {
    nq: usize,
    /// cos α: X's share along n.
    normal_share: f64,
    /// cos(β − α) and sin β: the force's shares on the X and Y planes.
    force_x: f64,
    force_y: f64,
    k_f_a_p: f64,
    feed_m: f64,
    revolution_s: f64,
}

/// Tool displacement along n and its rate from the modal state.
fn tool_normal(sys: &ImpactSystem, c: &Coef, q: &[f64], qd: &[f64]) -> (f64, f64) {
    let (mut y, mut yd) = (0.0, 0.0);
    for (i, m) in sys.modes.iter().enumerate() {
        y += m.phi_tip * q[2 * i];
        yd += m.phi_tip * qd[2 * i];
    }
    (c.normal_share * y, c.normal_share * yd)
}

/// The state's derivative at t; returns the chip thickness. `v_app[j]`: the approach speed of ball j's open
/// contact, `None` when it had none at the step's start.
#[allow(clippy::too_many_arguments)]
fn rhs(
    sys: &ImpactSystem,
    c: &Coef,
    surface: &Surface,
    v_app: &[Option<f64>],
    t: f64,
    s: &[f64],
    ds: &mut [f64],
) -> f64 {
    let nq = c.nq;
    let (q, qd) = (&s[..nq], &s[nq..2 * nq]);
    let (y, _) = tool_normal(sys, c, q, qd);
    let (z, _) = surface.at(t - c.revolution_s);
    let h = c.feed_m + z - y;
    let force = if h > 0.0 { c.k_f_a_p * h } else { 0.0 };
    let f = [c.force_x * force, c.force_y * force];
    for (i, m) in sys.modes.iter().enumerate() {
        let w2 = m.omega_rad_s * m.omega_rad_s;
        let cd = 2.0 * m.damping_ratio * m.omega_rad_s;
        for (d, fd) in f.iter().enumerate() {
            let k = 2 * i + d;
            ds[k] = qd[k];
            ds[nq + k] = m.phi_tip * fd - cd * qd[k] - w2 * q[k];
        }
    }
    let cl = sys.free_travel_m;
    let mu = sys.friction.coefficient;
    let v_reg = sys.friction.regularisation_speed_m_s;
    for (j, ball) in sys.balls.iter().enumerate() {
        let o = 2 * nq + 5 * j;
        let (bx, by, bvx, bvy, w) = (s[o], s[o + 1], s[o + 2], s[o + 3], s[o + 4]);
        let (cv, cvd) = cavity(&ball.phi, q, qd);
        let (rx, ry) = (bx - cv[0], by - cv[1]);
        let rho = (rx * rx + ry * ry).sqrt();
        let (mut fx, mut fy, mut torque) = (0.0, 0.0, 0.0);
        if rho > cl {
            let (nx, ny) = (rx / rho, ry / rho);
            let (tx, ty) = (-ny, nx);
            let (rvx, rvy) = (bvx - cvd[0], bvy - cvd[1]);
            let delta = rho - cl;
            let delta_dot = rvx * nx + rvy * ny;
            let vt = rvx * tx + rvy * ty + w * ball.radius_m;
            let approach = v_app[j].unwrap_or(delta_dot).max(sys.approach_speed_floor_m_s);
            let (fn_, _) = sys.law.force(sys.hertz_constant, delta, delta_dot, approach);
            let ft = if mu > 0.0 { -mu * fn_ * tanh_fast(vt / v_reg) } else { 0.0 };
            fx = -fn_ * nx + ft * tx;
            fy = -fn_ * ny + ft * ty;
            torque = ball.radius_m * ft;
            for (i, p) in ball.phi.iter().enumerate() {
                ds[nq + 2 * i] -= p * fx;
                ds[nq + 2 * i + 1] -= p * fy;
            }
        }
        ds[o] = bvx;
        ds[o + 1] = bvy;
        ds[o + 2] = fx / ball.mass_kg + sys.gravity_m_s2[0];
        ds[o + 3] = fy / ball.mass_kg + sys.gravity_m_s2[1];
        ds[o + 4] = torque / ball.inertia_kg_m2;
    }
    h
}

/// Penetration δ = |r| − c of ball j and its rate, from the state.
fn penetration(sys: &ImpactSystem, nq: usize, j: usize, s: &[f64]) -> (f64, f64) {
    let o = 2 * nq + 5 * j;
    let (cv, cvd) = cavity(&sys.balls[j].phi, &s[..nq], &s[nq..2 * nq]);
    let (rx, ry) = (s[o] - cv[0], s[o + 1] - cv[1]);
    let rho = (rx * rx + ry * ry).sqrt().max(1e-300);
    let (vx, vy) = (s[o + 2] - cvd[0], s[o + 3] - cvd[1]);
    (rho - sys.free_travel_m, (rx * vx + ry * vy) / rho)
}

/// Simulates the cut with the balls. Progress is reported about a hundred times; `cancel` is polled as often.
pub fn simulate_with_balls(
    p: &BallCut,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<BallCuttingRun, CuttingError> {
    // the linear kernel's checks of the cut (with the loosest step rule: this kernel's steps are its own)
    let v = validate(&p.linear_problem(MIN_STEPS_PER_MODE_PERIOD))?;
    let sys = &p.system;
    sys.validate().map_err(damper_error)?;
    if p.initial_balls.len() != sys.balls.len() {
        return Err(CuttingError::Damper {
            field: "damper.balls".into(),
            reason: format!("{} initial ball states for {} balls", p.initial_balls.len(), sys.balls.len()),
        });
    }
    let rtol = p.relative_tolerance;
    if !(rtol.is_finite() && rtol > 1e-13 && rtol < 1e-2) {
        return Err(CuttingError::OutOfRange { field: "relative_tolerance", value: rtol, min: 1e-13, max: 1e-2 });
    }
    let nq = sys.n_q();
    let nb = sys.balls.len();
    let n = 2 * nq + 5 * nb;
    let (ca, sa) = (p.direction_deg.to_radians().cos(), p.direction_deg.to_radians().sin());
    let (cb, sb) = (p.force_angle_deg.to_radians().cos(), p.force_angle_deg.to_radians().sin());
    let coef = Coef {
        nq,
        normal_share: ca,
        force_x: cb * ca + sb * sa,
        force_y: sb,
        k_f_a_p: v.k_f * v.depth_m,
        feed_m: v.feed_m,
        revolution_s: v.revolution_s,
    };
    let w_max = sys.modes.iter().map(|m| m.omega_rad_s).fold(0.0, f64::max);
    let period_min = 2.0 * PI / w_max;
    let h_max = (v.revolution_s / 8.0).min(period_min / 8.0);
    let sample_dt = period_min / f64::from(SAMPLES_PER_MODE_PERIOD);
    let t_end = p.duration_s;
    let settled_from = 0.5 * t_end;

    // tolerances as the impact solver's (the free travel c as the length scale — or the feed, when smaller: the
    // chip is what the displacement must resolve — and the fastest mode as the rate)
    let c = sys.free_travel_m.min(v.feed_m);
    let phi_max = sys.modes.iter().map(|m| m.phi_tip.abs()).fold(0.0, f64::max).max(1e-12);
    let mut atol = vec![0.0; n];
    for k in 0..nq {
        atol[k] = rtol * c / phi_max;
        atol[nq + k] = rtol * c * w_max / phi_max;
    }
    for (j, b) in sys.balls.iter().enumerate() {
        let o = 2 * nq + 5 * j;
        atol[o] = rtol * c;
        atol[o + 1] = rtol * c;
        atol[o + 2] = rtol * c * w_max;
        atol[o + 3] = rtol * c * w_max;
        atol[o + 4] = rtol * c * w_max / b.radius_m;
    }

    let mut s = vec![0.0; n];
    for (j, b) in p.initial_balls.iter().enumerate() {
        let o = 2 * nq + 5 * j;
        s[o..o + 5].copy_from_slice(&[b.x_m, b.y_m, b.vx_m_s, b.vy_m_s, b.spin_rad_s]);
    }
    let mut surface = Surface { points: VecDeque::from([(0.0, 0.0, 0.0)]) };
    let mut v_app: Vec<Option<f64>> = (0..nb)
        .map(|j| {
            let (d, dd) = penetration(sys, nq, j, &s);
            (d > 0.0).then(|| dd.max(sys.approach_speed_floor_m_s))
        })
        .collect();
    let mut f0 = vec![0.0; n];
    let h_start = rhs(sys, &coef, &surface, &v_app, 0.0, &s, &mut f0);
    let (mut s1, mut f1) = (vec![0.0; n], vec![0.0; n]);
    let mut stepper = Dopri5::default();
    let mut ctrl = Controller::default();
    let mut stats = BallCutStats { min_step_s: f64::INFINITY, ..BallCutStats::default() };

    let mut series = Series { sample_dt, ..Series::default() };
    let record = |series: &mut Series, sv: &[f64], fv: &[f64], h: f64| {
        let (mut xt, mut y, mut a) = (0.0, 0.0, 0.0);
        for (i, m) in sys.modes.iter().enumerate() {
            y += m.phi_tip * sv[2 * i];
            xt += m.phi_tip * sv[2 * i + 1];
            a += m.phi_tip * fv[nq + 2 * i];
        }
        series.y.push(ca * y);
        series.x.push(xt);
        series.a.push(ca * a);
        series.h.push(h);
    };
    record(&mut series, &s, &f0, h_start);
    let mut next_sample = 1usize;
    let (mut sv, mut fv) = (vec![0.0; n], vec![0.0; n]);

    let mut t = 0.0;
    let mut h = h_max.min(1e-6);
    let (mut settled_ends, mut out_settled) = (0u64, 0u64);
    let mut contact_time = 0.0;
    let (mut first_exit, mut last_exit): (Option<f64>, Option<f64>) = (None, None);
    let report_dt = t_end / 100.0;
    let mut next_report = 0.0;
    while t < t_end {
        if stats.steps + stats.rejected_steps >= MAX_BALL_CUT_STEPS {
            return Err(CuttingError::TooManyAdaptiveSteps { duration_s: t_end, time_s: t, max: MAX_BALL_CUT_STEPS });
        }
        if t >= next_report {
            if cancel.is_cancelled() {
                return Err(CuttingError::Cancelled);
            }
            progress.report(t / t_end);
            next_report += report_dt;
        }
        let h_try = h.min(h_max).min(t_end - t);
        let err = {
            let mut f = |tt: f64, y: &[f64], dy: &mut [f64]| {
                rhs(sys, &coef, &surface, &v_app, tt, y, dy);
            };
            stepper.step(&mut f, t, &s, &f0, h_try, &mut s1, &mut f1, &atol, rtol, n)
        };
        if !err.is_finite() {
            if h_try < 1e-14 {
                return Err(CuttingError::NonFinite { time_s: t });
            }
            h = 0.1 * h_try;
            stats.rejected_steps += 1;
            continue;
        }
        let (ok, fac) = ctrl.factor(err);
        if !ok {
            stats.rejected_steps += 1;
            h = h_try * fac;
            if h < 1e-14 {
                return Err(CuttingError::NonFinite { time_s: t });
            }
            continue;
        }
        stats.steps += 1;
        stats.min_step_s = stats.min_step_s.min(h_try);
        let t1 = t + h_try;
        // the chip at the step's end, from the FSAL state (its derivative is already in f1)
        let (y1, yd1) = tool_normal(sys, &coef, &s1[..nq], &s1[nq..2 * nq]);
        let (zb, zdb) = surface.at(t1 - coef.revolution_s);
        let h1 = coef.feed_m + zb - y1;
        // samples inside (t, t1]: cubic Hermite of the state, linear in the accelerations
        while (next_sample as f64) * sample_dt <= t1 + 1e-15 * t1 {
            let ts = next_sample as f64 * sample_dt;
            let frac = ((ts - t) / h_try).clamp(0.0, 1.0);
            for k in 0..2 * nq {
                sv[k] = hermite(s[k], f0[k], s1[k], f1[k], h_try, frac);
                fv[k] = f0[k] + frac * (f1[k] - f0[k]);
            }
            let (ys, _) = tool_normal(sys, &coef, &sv[..nq], &sv[nq..2 * nq]);
            let hs = coef.feed_m + surface.at(ts - coef.revolution_s).0 - ys;
            record(&mut series, &sv, &fv, hs);
            next_sample += 1;
        }
        // contacts: approach speeds fixed where they open, forgotten where they close
        let mut changed = false;
        for (j, va) in v_app.iter_mut().enumerate() {
            let (d1, dd1) = penetration(sys, nq, j, &s1);
            if d1 > 0.0 {
                if va.is_none() {
                    let (d0, dd0) = penetration(sys, nq, j, &s);
                    let frac = if d0 < 0.0 { (-d0 / (d1 - d0)).clamp(0.0, 1.0) } else { 0.0 };
                    *va = Some((dd0 + frac * (dd1 - dd0)).max(sys.approach_speed_floor_m_s));
                    changed = true;
                    stats.impacts += 1;
                    if t1 >= settled_from {
                        stats.impacts_settled += 1;
                    }
                }
                if t1 > settled_from {
                    contact_time += h_try.min(t1 - settled_from);
                }
            } else if va.is_some() {
                *va = None;
                changed = true;
            }
        }
        let cutting = h1 > 0.0;
        let (z1, zd1) = if cutting { (y1, yd1) } else { (zb + coef.feed_m, zdb) };
        surface.points.push_back((t1, z1, zd1));
        surface.prune(t1, coef.revolution_s + 4.0 * h_max);
        if !cutting {
            if t1 >= coef.revolution_s && first_exit.is_none() {
                first_exit = Some(t1);
            }
            last_exit = Some(t1);
        }
        if t1 >= settled_from {
            settled_ends += 1;
            if !cutting {
                out_settled += 1;
            }
        }
        if s1.iter().any(|x| !x.is_finite()) {
            return Err(CuttingError::NonFinite { time_s: t1 });
        }
        std::mem::swap(&mut s, &mut s1);
        std::mem::swap(&mut f0, &mut f1);
        // the FSAL derivative used the approach speeds of the step's start; a contact opened in it takes its own
        // from now on
        if changed {
            rhs(sys, &coef, &surface, &v_app, t1, &s, &mut f0);
        }
        t = t1;
        h = h_try * fac;
    }
    progress.report(1.0);

    let steady = v.steady_deflection_m();
    stats.contact_fraction_settled = if nb > 0 { contact_time / ((t_end - settled_from) * nb as f64) } else { 0.0 };
    let facts = Facts {
        step_s: stats.min_step_s,
        steps_per_revolution: 0,
        steady_deflection_m: steady,
        feed_m: v.feed_m,
        settled_from_s: settled_from,
        settled_sample: (settled_from / sample_dt).ceil() as usize,
        out_of_cut_fraction: if settled_ends > 0 { out_settled as f64 / settled_ends as f64 } else { 0.0 },
        left_cut_settled: out_settled > 0,
        first_exit: first_exit.map(|te| (te, (te / sample_dt) as usize)),
        last_exit_sample: last_exit.map(|te| (te / sample_dt) as usize),
        rms_acceleration_limit_m_s2: p.rms_acceleration_limit_m_s2,
    };
    Ok(BallCuttingRun { run: assess(series, facts, Reading::Nonlinear), stats })
}
