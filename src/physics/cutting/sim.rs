//! The time integration of one cut and the quantities read from it (see the module docs of `cutting`).

use crate::physics::progress::{Cancel, Progress};

use super::assess::{CuttingRun, Facts, Reading, Series, assess};
use super::{CuttingError, CuttingProblem, SimMode, Validated, validate};

/// State derivative; `z_delayed` is the surface one revolution earlier at the stage time. Returns the chip thickness
/// and the displacement y along n.
fn rhs(modes: &[SimMode], v: &Validated, q: &[f64], qd: &[f64], z_delayed: f64, acc: &mut [f64]) -> (f64, f64) {
    let y: f64 = modes.iter().zip(q).map(|(m, q)| m.normal_share * q).sum();
    let h = v.feed_m + z_delayed - y;
    let force = if h > 0.0 { v.k_f * v.depth_m * h } else { 0.0 };
    for (j, m) in modes.iter().enumerate() {
        acc[j] = m.force_share * force / m.mass_kg - m.two_zeta_omega * qd[j] - m.omega_sq * q[j];
    }
    (h, y)
}

/// Simulates one cut. Progress is reported about a hundred times; `cancel` is polled as often.
pub fn simulate(p: &CuttingProblem, progress: &dyn Progress, cancel: &dyn Cancel) -> Result<CuttingRun, CuttingError> {
    let v = validate(p)?;
    let modes = &v.modes;
    let nm = modes.len();
    let dt = v.step_s;
    let per_rev = v.steps_per_revolution;
    // Surface ring: value and slope at the last per_rev + 1 grid points (index n mod (per_rev + 1)).
    let ring = per_rev + 1;
    let mut z_val = vec![0.0; ring];
    let mut z_slope = vec![0.0; ring];
    let delayed = |z: &[f64], n: isize| -> f64 { if n < 0 { 0.0 } else { z[n as usize % ring] } };

    let mut q = vec![0.0; nm];
    let mut qd = vec![0.0; nm];
    let (mut k1q, mut k1v) = (vec![0.0; nm], vec![0.0; nm]);
    let (mut k2q, mut k2v) = (vec![0.0; nm], vec![0.0; nm]);
    let (mut k3q, mut k3v) = (vec![0.0; nm], vec![0.0; nm]);
    let (mut k4q, mut k4v) = (vec![0.0; nm], vec![0.0; nm]);
    let (mut tq, mut tv) = (vec![0.0; nm], vec![0.0; nm]);

    let n_samples = v.total_steps / v.sample_every + 1;
    let mut y_s = Vec::with_capacity(n_samples);
    let mut x_s = Vec::with_capacity(n_samples);
    let mut a_s = Vec::with_capacity(n_samples);
    let mut h_s = Vec::with_capacity(n_samples);
    let settled_step = v.total_steps / 2;
    let mut out_settled = 0usize;
    let mut first_exit: Option<usize> = None;
    let report_every = (v.total_steps / 100).max(1);

    for n in 0..=v.total_steps {
        let back = n as isize - per_rev as isize;
        let z0 = delayed(&z_val, back);
        let s0 = delayed(&z_slope, back);
        // Stage 1 (also the step's diagnostics).
        let (h, y) = rhs(modes, &v, &q, &qd, z0, &mut k1v);
        let yd: f64 = modes.iter().zip(&qd).map(|(m, v)| m.normal_share * v).sum();
        if !(y.is_finite() && yd.is_finite() && h.is_finite()) {
            return Err(CuttingError::NonFinite { time_s: n as f64 * dt });
        }
        let cutting = h > 0.0;
        let slot = n % ring;
        if cutting {
            z_val[slot] = y;
            z_slope[slot] = yd;
        } else {
            z_val[slot] = z0 + v.feed_m;
            z_slope[slot] = s0;
            if n >= per_rev && first_exit.is_none() {
                first_exit = Some(n);
            }
            if n >= settled_step {
                out_settled += 1;
            }
        }
        if n % v.sample_every == 0 {
            y_s.push(y);
            x_s.push(modes.iter().zip(&q).map(|(m, q)| m.tangent_share * q).sum());
            a_s.push(modes.iter().zip(&k1v).map(|(m, a)| m.normal_share * a).sum());
            h_s.push(h);
        }
        if n == v.total_steps {
            break;
        }
        if n % report_every == 0 {
            if cancel.is_cancelled() {
                return Err(CuttingError::Cancelled);
            }
            progress.report(n as f64 / v.total_steps as f64);
        }
        // The delayed surface at t + h/2 (cubic Hermite midpoint) and t + h.
        let z1 = delayed(&z_val, back + 1);
        let s1 = delayed(&z_slope, back + 1);
        let z_mid = 0.5 * (z0 + z1) + dt * (s0 - s1) / 8.0;
        k1q.copy_from_slice(&qd);
        for j in 0..nm {
            tq[j] = q[j] + 0.5 * dt * k1q[j];
            tv[j] = qd[j] + 0.5 * dt * k1v[j];
        }
        k2q.copy_from_slice(&tv);
        rhs(modes, &v, &tq, &tv, z_mid, &mut k2v);
        for j in 0..nm {
            tq[j] = q[j] + 0.5 * dt * k2q[j];
            tv[j] = qd[j] + 0.5 * dt * k2v[j];
        }
        k3q.copy_from_slice(&tv);
        rhs(modes, &v, &tq, &tv, z_mid, &mut k3v);
        for j in 0..nm {
            tq[j] = q[j] + dt * k3q[j];
            tv[j] = qd[j] + dt * k3v[j];
        }
        k4q.copy_from_slice(&tv);
        rhs(modes, &v, &tq, &tv, z1, &mut k4v);
        for j in 0..nm {
            q[j] += dt / 6.0 * (k1q[j] + 2.0 * k2q[j] + 2.0 * k3q[j] + k4q[j]);
            qd[j] += dt / 6.0 * (k1v[j] + 2.0 * k2v[j] + 2.0 * k3v[j] + k4v[j]);
        }
    }
    progress.report(1.0);

    let steady = v.steady_deflection_m();
    let settled_steps = v.total_steps + 1 - settled_step;
    let facts = Facts {
        step_s: dt,
        steps_per_revolution: per_rev,
        steady_deflection_m: steady,
        feed_m: v.feed_m,
        settled_from_s: settled_step as f64 * dt,
        settled_sample: settled_step / v.sample_every,
        out_of_cut_fraction: out_settled as f64 / settled_steps as f64,
        left_cut_settled: out_settled > 0,
        first_exit: first_exit.map(|n| (n as f64 * dt, n / v.sample_every)),
        last_exit_sample: None,
        rms_acceleration_limit_m_s2: p.rms_acceleration_limit_m_s2,
    };
    let series = Series { sample_dt: dt * v.sample_every as f64, y: y_s, x: x_s, a: a_s, h: h_s };
    Ok(assess(series, facts, Reading::Linear))
}
