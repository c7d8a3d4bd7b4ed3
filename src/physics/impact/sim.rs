//! The hybrid event-driven integration of the impact-damper bar (see the module docs of [`super`]).
//!
//! Phases:
//! * **free flight** (no ball touches): [`free::FreeBar`] gives q(t) exactly, balls are parabolic, onsets are
//!   bracketed on the gap function and refined to ~1e-15 s; the energy ledger's external work and modal damping
//!   are integrated with 4-point Gauss–Lobatto on every Δs sub-interval of the exact solution;
//! * **contact** (one or more balls touch): Dormand–Prince 5(4) on [q, q̇, touching balls, ledger integrals];
//!   releases of touching balls and onsets of free balls are located on the step's Hermite interpolant and the step
//!   is then *re-taken* exactly to the event, so the state at every switch is 5th-order accurate.
//!
//! Output sampling is uniform in time (Eq. 51 is an RMS over equidistant samples) from the exact or interpolated
//! state; the measured window starts at `t_measure_from_s`.
//!
//! The run's state and result types live in [`super::state`], the output sampler and the per-ball statistics in
//! `sampler.rs`, the contact-phase right-hand side in `rhs.rs`; this file is the driver alone.

pub use super::free::BallState;
use super::free::{FreeBar, ballistic, cavity, gap, hermite_bound, hermite_max, illinois};
use super::rhs::contact_rhs;
use super::rk::{Controller, Dopri5, hermite};
use super::sampler::{BallAcc, Sampler};
pub use super::state::{BallStats, EnergyLedger, InitialState, RunSettings, SimOutput, SolverStats};
use super::{Excitation, ImpactError, ImpactSystem};
use crate::physics::{Cancel, Progress};

const LOBATTO: [(f64, f64); 4] =
    [(0.0, 1.0 / 12.0), (0.276_393_202_250_021, 5.0 / 12.0), (0.723_606_797_749_979, 5.0 / 12.0), (1.0, 1.0 / 12.0)];

/// Open contact of a ball.
#[derive(Debug, Clone, Copy)]
struct Contact {
    approach_speed: f64,
}

struct Sim<'a> {
    sys: &'a ImpactSystem,
    exc: &'a Excitation,
    set: &'a RunSettings,
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// ball states; a free ball's state is at time `t_ball[j]`, a touching ball's at `t`
    balls: Vec<BallState>,
    t_ball: Vec<f64>,
    contact: Vec<Option<Contact>>,
    acc: [f64; 4],
    bar: FreeBar,
    ds: f64,
    margin: f64,
    stats: SolverStats,
    ball_acc: Vec<BallAcc>,
    sampler: Sampler,
    h_contact: f64,
    stepper: Dopri5,
    atol_q: f64,
    atol_qd: f64,
    atol_pos: f64,
    atol_vel: f64,
}

/// Run the system from `init` with the excitation until `settings.t_end_s`.
pub fn simulate(
    sys: &ImpactSystem,
    exc: &Excitation,
    init: &InitialState,
    settings: &RunSettings,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<SimOutput, ImpactError> {
    sys.validate()?;
    exc.validate()?;
    let nq = sys.n_q();
    if init.q.len() != nq
        || init.qd.len() != nq
        || init.balls.len() != sys.balls.len()
        || !(init.contact_approach_speed_m_s.is_empty() || init.contact_approach_speed_m_s.len() == sys.balls.len())
    {
        return Err(ImpactError::invalid("initial_state", "dimensions do not match the system".into()));
    }
    let s = settings;
    s.validate()?;
    let c = sys.free_travel_m;
    // A ball may start touching the wall (a continued run ends with balls in contact, pressed in by up to a few
    // per cent of the free travel at small gaps and high forces: 1.6 % measured), but not as deep as a second
    // free travel, which no contact force could reach.
    for (j, b) in init.balls.iter().enumerate() {
        let (cv, _) = cavity(&sys.balls[j].phi, &init.q, &init.qd);
        let rho = ((b.x_m - cv[0]).powi(2) + (b.y_m - cv[1]).powi(2)).sqrt();
        if !rho.is_finite() || rho >= 2.0 * c {
            return Err(ImpactError::invalid(
                format!("initial_state.balls[{j}]"),
                format!("starts {rho} m from the cavity centre, more than twice the free travel {c} m"),
            ));
        }
    }
    // fastest period in the model sets the onset-search spacing
    let mut w_max = sys.modes.iter().map(|m| m.omega_rad_s).fold(0.0, f64::max);
    for h in &exc.harmonics {
        w_max = w_max.max(h.omega_rad_s);
    }
    let ds = 2.0 * std::f64::consts::PI / w_max / 16.0;
    let w_f = exc.harmonics.first().map_or(sys.modes[0].omega_rad_s, |h| h.omega_rad_s);
    let phi_max = sys.modes.iter().map(|m| m.phi_tip.abs()).fold(0.0, f64::max);
    let nb = sys.balls.len();
    let mut sim = Sim {
        sys,
        exc,
        set: s,
        t: 0.0,
        q: init.q.clone(),
        qd: init.qd.clone(),
        balls: init.balls.clone(),
        t_ball: vec![0.0; nb],
        contact: vec![None; nb],
        acc: [0.0; 4],
        bar: FreeBar::new(sys, exc),
        ds,
        margin: 2.0 * c * c * 1e-5,
        stats: SolverStats { min_step_s: f64::INFINITY, ..SolverStats::default() },
        ball_acc: vec![BallAcc::default(); nb],
        sampler: Sampler::new(s, nb, exc.harmonics.first().map(|h| h.omega_rad_s)),
        h_contact: 0.0,
        stepper: Dopri5::default(),
        atol_q: s.rtol * c / phi_max.max(1e-12),
        atol_qd: s.rtol * c * w_f / phi_max.max(1e-12),
        atol_pos: s.rtol * c,
        atol_vel: s.rtol * c * w_f,
    };
    // balls starting in contact open their contact now (approach speed: the carried one, else the normal speed,
    // at least the floor)
    for j in 0..nb {
        let (g, _) = sim.gap_at(j, 0.0, &sim.q, &sim.qd);
        if g >= 0.0 {
            let carried = init.contact_approach_speed_m_s.get(j).copied().flatten().filter(|v| v.is_finite());
            sim.open_contact(j, false, carried);
        }
    }
    let e0 = sim.energy();
    let mut last_report = -1.0;
    let mut loops = 0u64;
    while sim.t < s.t_end_s {
        loops += 1;
        if loops.is_multiple_of(64) && cancel.is_cancelled() {
            return Err(ImpactError::Cancelled);
        }
        let frac = sim.t / s.t_end_s;
        if frac - last_report > 0.01 {
            progress.report(frac);
            last_report = frac;
        }
        if sim.contact.iter().all(Option::is_none) {
            sim.free_flight()?;
        } else {
            sim.contact_phase(cancel)?;
        }
        if sim.stats.steps + sim.stats.free_flight_intervals > s.max_steps {
            return Err(ImpactError::TooManySteps { max_steps: s.max_steps });
        }
    }
    sim.finish(e0)
}

impl Sim<'_> {
    fn tip(&self, q: &[f64]) -> [f64; 2] {
        let mut x = [0.0; 2];
        for (i, m) in self.sys.modes.iter().enumerate() {
            x[0] += m.phi_tip * q[2 * i];
            x[1] += m.phi_tip * q[2 * i + 1];
        }
        x
    }

    fn energy(&self) -> (f64, f64, f64) {
        let mut bar = 0.0;
        for (i, m) in self.sys.modes.iter().enumerate() {
            for d in 0..2 {
                let k = 2 * i + d;
                bar += 0.5 * self.qd[k] * self.qd[k] + 0.5 * m.omega_rad_s.powi(2) * self.q[k] * self.q[k];
            }
        }
        let g = self.sys.gravity_m_s2;
        let mut balls = 0.0;
        let mut elastic = 0.0;
        for (j, spec) in self.sys.balls.iter().enumerate() {
            let b = ballistic(&self.balls[j], g, self.t - self.t_ball[j]);
            balls += 0.5 * spec.mass_kg * (b.vx_m_s.powi(2) + b.vy_m_s.powi(2))
                + 0.5 * spec.inertia_kg_m2 * b.spin_rad_s.powi(2)
                - spec.mass_kg * (g[0] * b.x_m + g[1] * b.y_m);
            if self.contact[j].is_some() {
                let (cv, _) = cavity(&spec.phi, &self.q, &self.qd);
                let rho = ((b.x_m - cv[0]).powi(2) + (b.y_m - cv[1]).powi(2)).sqrt();
                elastic += self.sys.law.elastic_energy(self.sys.hertz_constant, rho - self.sys.free_travel_m);
            }
        }
        (bar, balls, elastic)
    }

    /// Integrand of the ledger in free flight: (external power, modal damping power) at q̇ and t.
    fn free_power(&self, t: f64, qd: &[f64]) -> (f64, f64) {
        let f = self.exc.force(t);
        let mut p_ext = 0.0;
        let mut p_damp = 0.0;
        for (i, m) in self.sys.modes.iter().enumerate() {
            for d in 0..2 {
                let v = qd[2 * i + d];
                p_ext += f[d] * m.phi_tip * v;
                p_damp += 2.0 * m.damping_ratio * m.omega_rad_s * v * v;
            }
        }
        (p_ext, p_damp)
    }

    fn gap_at(&self, j: usize, t: f64, q: &[f64], qd: &[f64]) -> (f64, f64) {
        let b = ballistic(&self.balls[j], self.sys.gravity_m_s2, t - self.t_ball[j]);
        let (c, cd) = cavity(&self.sys.balls[j].phi, q, qd);
        gap(&b, c, cd, self.sys.free_travel_m)
    }

    /// Earliest onset of ball j in (a, b] given exact (g, ġ) at both ends; recursive bisection near grazing.
    #[allow(clippy::too_many_arguments)]
    fn search(&mut self, j: usize, a: f64, ga: f64, gda: f64, b: f64, gb: f64, gdb: f64, depth: u32) -> Option<f64> {
        let nq = self.sys.n_q();
        if gb >= 0.0 {
            self.stats.events_located += 1;
            let bar = self.bar.clone();
            let exc = self.exc;
            let f = |t: f64| {
                let (mut q, mut qd) = (vec![0.0; nq], vec![0.0; nq]);
                bar.eval(exc, t, &mut q, &mut qd);
                self.gap_at(j, t, &q, &qd).0
            };
            return Some(illinois(f, a, b, ga, gb, 1e-15 * b.abs().max(1e-3)));
        }
        if hermite_bound(ga, gda, gb, gdb, b - a) <= -self.margin
            || hermite_max(ga, gda, gb, gdb, b - a) <= -self.margin
        {
            return None;
        }
        if depth >= 12 {
            self.stats.grazing_unresolved += 1;
            return None;
        }
        let m = 0.5 * (a + b);
        let (mut q, mut qd) = (vec![0.0; nq], vec![0.0; nq]);
        self.bar.eval(self.exc, m, &mut q, &mut qd);
        let (gm, gdm) = self.gap_at(j, m, &q, &qd);
        if let Some(t) = self.search(j, a, ga, gda, m, gm, gdm, depth + 1) {
            return Some(t);
        }
        self.search(j, m, gm, gdm, b, gb, gdb, depth + 1)
    }

    /// Record the onset of ball j at the current time (state already at `self.t`); `impact` is false for a ball
    /// that merely starts the run in contact (not counted in the statistics). `carried`: the approach speed of a
    /// contact continued from an earlier run (else the current normal speed is the onset's).
    fn open_contact(&mut self, j: usize, impact: bool, carried: Option<f64>) {
        let g = self.sys.gravity_m_s2;
        let b = ballistic(&self.balls[j], g, self.t - self.t_ball[j]);
        self.balls[j] = b;
        self.t_ball[j] = self.t;
        let (c, cd) = cavity(&self.sys.balls[j].phi, &self.q, &self.qd);
        let (rx, ry) = (b.x_m - c[0], b.y_m - c[1]);
        let rho = (rx * rx + ry * ry).sqrt().max(1e-300);
        let speed = ((b.vx_m_s - cd[0]) * rx + (b.vy_m_s - cd[1]) * ry) / rho;
        let floor = self.sys.approach_speed_floor_m_s;
        let acc = &mut self.ball_acc[j];
        acc.onset_t = self.t;
        if impact {
            acc.impacts_total += 1;
            self.stats.contacts += 1;
        }
        if impact && self.t >= self.set.t_measure_from_s {
            acc.impacts_measured += 1;
            acc.speed_sum += speed.max(0.0);
            acc.speed_max = acc.speed_max.max(speed);
            let th = ry.atan2(rx);
            acc.c2 += (2.0 * th).cos();
            acc.s2 += (2.0 * th).sin();
        }
        if impact && speed < floor {
            acc.floored += 1;
        }
        let approach = carried.unwrap_or(speed).max(floor);
        self.contact[j] = Some(Contact { approach_speed: approach });
        // initial contact step: a tenth of a percent of the Hertz contact time estimate 3.2 (m/K)^0.4 v^-0.2
        let m = self.sys.balls[j].mass_kg;
        let tc = 3.2 * (m / self.sys.hertz_constant).powf(0.4) * approach.powf(-0.2);
        self.h_contact = if self.h_contact > 0.0 { self.h_contact.min(tc / 50.0) } else { tc / 50.0 };
    }

    fn close_contact(&mut self, j: usize) {
        self.contact[j] = None;
        self.t_ball[j] = self.t;
        let acc = &mut self.ball_acc[j];
        let from = acc.onset_t.max(self.set.t_measure_from_s);
        if self.t > from {
            acc.contact_time_measured += self.t - from;
        }
    }

    fn free_flight(&mut self) -> Result<(), ImpactError> {
        self.stats.free_flight_intervals += 1;
        let nq = self.sys.n_q();
        let t0 = self.t;
        let t_stop = self.set.t_end_s.min(self.exc.next_breakpoint(t0));
        self.bar.anchor(self.exc, t0, &self.q, &self.qd);
        let nb = self.sys.balls.len();
        let mut ga = vec![0.0; nb];
        let mut gda = vec![0.0; nb];
        for j in 0..nb {
            let (g, gd) = self.gap_at(j, t0, &self.q, &self.qd);
            if g >= 0.0 && gd > 0.0 {
                // touching and approaching already (e.g. right after another ball's release)
                self.open_contact(j, true, None);
                return Ok(());
            }
            ga[j] = g;
            gda[j] = gd;
        }
        let (mut qb, mut qdb) = (vec![0.0; nq], vec![0.0; nq]);
        let (mut qs, mut qds) = (vec![0.0; nq], vec![0.0; nq]);
        let mut ta = t0;
        let (mut pe_a, mut pd_a) = self.free_power(ta, &self.qd.clone());
        let mut gb = vec![0.0; nb];
        let mut gdb = vec![0.0; nb];
        let mut rels: Vec<[f64; 2]> = vec![[0.0; 2]; nb];
        loop {
            let tb = (ta + self.ds).min(t_stop);
            self.bar.eval(self.exc, tb, &mut qb, &mut qdb);
            let mut first: Option<(f64, usize)> = None;
            for j in 0..nb {
                let (g, gd) = self.gap_at(j, tb, &qb, &qdb);
                gb[j] = g;
                gdb[j] = gd;
                let hi = first.map_or(tb, |(t, _)| t);
                let found = if ga[j] >= 0.0 {
                    // marginally inside the wall (≤ rounding, moving inward at ta): onset if still inside and
                    // moving outward at tb
                    (g >= 0.0 && gd > 0.0).then_some(ta)
                } else {
                    self.search(j, ta, ga[j], gda[j], tb, g, gd, 0)
                };
                if let Some(t) = found
                    && t <= hi
                {
                    first = Some((t, j));
                }
            }
            let t_end = first.map_or(tb, |(t, _)| t);
            // ledger over [ta, t_end] (Gauss–Lobatto on the exact solution)
            let h = t_end - ta;
            if h > 0.0 {
                let (pe_b, pd_b) = if first.is_none() {
                    self.free_power(tb, &qdb)
                } else {
                    self.bar.eval(self.exc, t_end, &mut qs, &mut qds);
                    self.free_power(t_end, &qds)
                };
                let mut w = LOBATTO[0].1 * pe_a + LOBATTO[3].1 * pe_b;
                let mut d = LOBATTO[0].1 * pd_a + LOBATTO[3].1 * pd_b;
                for &(s, wt) in &LOBATTO[1..3] {
                    let t = ta + s * h;
                    self.bar.eval(self.exc, t, &mut qs, &mut qds);
                    let (pe, pd) = self.free_power(t, &qds);
                    w += wt * pe;
                    d += wt * pd;
                }
                self.acc[0] += w * h;
                self.acc[1] += d * h;
                pe_a = pe_b;
                pd_a = pd_b;
            }
            // output samples in (ta, t_end]
            while self.sampler.next_time() <= t_end && self.sampler.next_time() <= self.set.t_end_s {
                let ts = self.sampler.next_time();
                self.bar.eval(self.exc, ts, &mut qs, &mut qds);
                let tip = self.tip(&qs);
                if self.sampler.keeps_next() {
                    let g = self.sys.gravity_m_s2;
                    for (j, r) in rels.iter_mut().enumerate() {
                        let b = ballistic(&self.balls[j], g, ts - self.t_ball[j]);
                        let (c, _) = cavity(&self.sys.balls[j].phi, &qs, &qds);
                        *r = [b.x_m - c[0], b.y_m - c[1]];
                    }
                }
                self.sampler.record(ts, tip, |j| rels[j]);
            }
            if let Some((t, j)) = first {
                self.t = t;
                self.bar.eval(self.exc, t, &mut self.q, &mut self.qd);
                self.open_contact(j, true, None);
                return Ok(());
            }
            if tb >= t_stop {
                self.t = tb;
                self.q.copy_from_slice(&qb);
                self.qd.copy_from_slice(&qdb);
                return Ok(());
            }
            ta = tb;
            std::mem::swap(&mut ga, &mut gb);
            std::mem::swap(&mut gda, &mut gdb);
        }
    }

    fn contact_phase(&mut self, cancel: &dyn Cancel) -> Result<(), ImpactError> {
        let nq = self.sys.n_q();
        let active: Vec<usize> = (0..self.sys.balls.len()).filter(|&j| self.contact[j].is_some()).collect();
        let v_app: Vec<f64> = active.iter().map(|&j| self.contact[j].map_or(1.0, |c| c.approach_speed)).collect();
        let na = active.len();
        let n = 2 * nq + 5 * na + 4;
        let n_err = 2 * nq + 5 * na;
        let mut y = vec![0.0; n];
        y[..nq].copy_from_slice(&self.q);
        y[nq..2 * nq].copy_from_slice(&self.qd);
        for (s, &j) in active.iter().enumerate() {
            let b = ballistic(&self.balls[j], self.sys.gravity_m_s2, self.t - self.t_ball[j]);
            y[2 * nq + 5 * s..2 * nq + 5 * s + 5].copy_from_slice(&[b.x_m, b.y_m, b.vx_m_s, b.vy_m_s, b.spin_rad_s]);
        }
        y[n - 4..].copy_from_slice(&self.acc);
        let mut atol = vec![0.0; n];
        for k in 0..nq {
            atol[k] = self.atol_q;
            atol[nq + k] = self.atol_qd;
        }
        for (s, &j) in active.iter().enumerate() {
            let o = 2 * nq + 5 * s;
            atol[o] = self.atol_pos;
            atol[o + 1] = self.atol_pos;
            atol[o + 2] = self.atol_vel;
            atol[o + 3] = self.atol_vel;
            atol[o + 4] = self.atol_vel / self.sys.balls[j].radius_m;
        }
        let sys = self.sys;
        let exc = self.exc;
        let mut rhs = |t: f64, y: &[f64], dy: &mut [f64]| contact_rhs(sys, exc, &active, &v_app, t, y, dy);
        let mut f0 = vec![0.0; n];
        rhs(self.t, &y, &mut f0);
        self.stepper.evaluations += 1;
        let mut y1 = vec![0.0; n];
        let mut f1 = vec![0.0; n];
        let mut ctrl = Controller::default();
        let h_max = self.ds / 4.0;
        let mut h = self.h_contact.clamp(1e-12, h_max);
        let free: Vec<usize> = (0..self.sys.balls.len()).filter(|j| self.contact[*j].is_none()).collect();
        let mut qs = vec![0.0; 2 * nq];
        let mut rels: Vec<[f64; 2]> = vec![[0.0; 2]; self.sys.balls.len()];
        let mut local_steps = 0u64;
        loop {
            local_steps += 1;
            if local_steps.is_multiple_of(4096) && cancel.is_cancelled() {
                return Err(ImpactError::Cancelled);
            }
            let t_limit = self.set.t_end_s.min(self.exc.next_breakpoint(self.t));
            let h_try = h.min(t_limit - self.t);
            if h_try < 1e-16 * self.t.max(1e-6) || h_try < 1e-15 {
                if t_limit <= self.t + 1e-15 {
                    // reached the end or a breakpoint exactly
                    self.t = t_limit;
                    self.store_contact_state(&active, &y);
                    self.stats.rhs_evaluations = self.stepper.evaluations;
                    return Ok(());
                }
                return Err(ImpactError::StepSizeTooSmall { time_s: self.t, step_s: h_try });
            }
            let err =
                self.stepper.step(&mut rhs, self.t, &y, &f0, h_try, &mut y1, &mut f1, &atol, self.set.rtol, n_err);
            if !err.is_finite() || y1.iter().any(|v| !v.is_finite()) {
                if h_try > 1e-14 {
                    h = h_try * 0.1;
                    self.stats.rejected_steps += 1;
                    continue;
                }
                return Err(ImpactError::NonFinite { time_s: self.t });
            }
            let (ok, fac) = ctrl.factor(err);
            if !ok {
                self.stats.rejected_steps += 1;
                h = h_try * fac;
                continue;
            }
            // events in (t, t + h]
            let t0 = self.t;
            let t1 = t0 + h_try;
            let mut event: Option<(f64, usize, bool)> = None; // (time, ball, is_release)
            let interp = |s: f64, k: usize, y: &[f64], f0: &[f64], y1: &[f64], f1: &[f64]| {
                hermite(y[k], f0[k], y1[k], f1[k], h_try, s)
            };
            let gap_state = |s: f64, sidx: Option<usize>, j: usize, y: &[f64], f0: &[f64], y1: &[f64], f1: &[f64]| {
                let (mut c, mut cd) = ([0.0; 2], [0.0; 2]);
                for (i, p) in sys.balls[j].phi.iter().enumerate() {
                    for d in 0..2 {
                        c[d] += p * interp(s, 2 * i + d, y, f0, y1, f1);
                        cd[d] += p * interp(s, nq + 2 * i + d, y, f0, y1, f1);
                    }
                }
                let b = match sidx {
                    Some(si) => {
                        let o = 2 * nq + 5 * si;
                        BallState {
                            x_m: interp(s, o, y, f0, y1, f1),
                            y_m: interp(s, o + 1, y, f0, y1, f1),
                            vx_m_s: interp(s, o + 2, y, f0, y1, f1),
                            vy_m_s: interp(s, o + 3, y, f0, y1, f1),
                            spin_rad_s: 0.0,
                        }
                    }
                    None => ballistic(&self.balls[j], sys.gravity_m_s2, t0 + s * h_try - self.t_ball[j]),
                };
                gap(&b, c, cd, sys.free_travel_m).0
            };
            for (si, &j) in active.iter().enumerate() {
                let g1 = gap_state(1.0, Some(si), j, &y, &f0, &y1, &f1);
                if g1 < 0.0 {
                    let g0 = gap_state(0.0, Some(si), j, &y, &f0, &y1, &f1);
                    // release: the root of −g, which rises from ≤ 0 to > 0 (a contact opened at a tiny negative g,
                    // e.g. right after a located onset, that never penetrated is released at the step's end)
                    let te = if g0 > 0.0 {
                        let s = illinois(|s| -gap_state(s, Some(si), j, &y, &f0, &y1, &f1), 0.0, 1.0, -g0, -g1, 1e-13);
                        t0 + s * h_try
                    } else {
                        t1
                    };
                    if event.is_none_or(|(t, _, _)| te < t) {
                        event = Some((te, j, true));
                    }
                }
            }
            for &j in &free {
                let b1 = ballistic(&self.balls[j], sys.gravity_m_s2, t1 - self.t_ball[j]);
                let (c1, cd1) = cavity(&sys.balls[j].phi, &y1[..nq], &y1[nq..2 * nq]);
                let (g1, gd1) = gap(&b1, c1, cd1, sys.free_travel_m);
                if g1 >= 0.0 {
                    let g0 = gap_state(0.0, None, j, &y, &f0, &y1, &f1);
                    let te = if g0 < 0.0 {
                        let s = illinois(|s| gap_state(s, None, j, &y, &f0, &y1, &f1), 0.0, 1.0, g0, g1, 1e-13);
                        Some(t0 + s * h_try)
                    } else if gd1 > 0.0 {
                        // a free ball left marginally inside the wall (≤ rounding) that now moves outward: open now
                        Some(t1)
                    } else {
                        None
                    };
                    if let Some(te) = te
                        && event.is_none_or(|(t, _, _)| te < t)
                    {
                        event = Some((te, j, false));
                    }
                }
            }
            let (t_new, h_used) = match event {
                Some((te, _, _)) if te - t0 > 1e-15 * t0.max(1e-6) && te < t1 => {
                    // re-take the step exactly to the event
                    let he = te - t0;
                    self.stepper.step(&mut rhs, t0, &y, &f0, he, &mut y1, &mut f1, &atol, self.set.rtol, n_err);
                    (te, he)
                }
                _ => (t1, h_try),
            };
            // samples in (t0, t_new]
            while self.sampler.next_time() <= t_new && self.sampler.next_time() <= self.set.t_end_s {
                let ts = self.sampler.next_time();
                let s = (ts - t0) / h_used;
                for k in 0..2 * nq {
                    qs[k] = hermite(y[k], f0[k], y1[k], f1[k], h_used, s);
                }
                let tip = self.tip(&qs[..nq]);
                if self.sampler.keeps_next() {
                    for (j, r) in rels.iter_mut().enumerate() {
                        let (c, _) = cavity(&sys.balls[j].phi, &qs[..nq], &qs[nq..2 * nq]);
                        *r = match active.iter().position(|&a| a == j) {
                            Some(si) => {
                                let o = 2 * nq + 5 * si;
                                [
                                    hermite(y[o], f0[o], y1[o], f1[o], h_used, s) - c[0],
                                    hermite(y[o + 1], f0[o + 1], y1[o + 1], f1[o + 1], h_used, s) - c[1],
                                ]
                            }
                            None => {
                                let b = ballistic(&self.balls[j], sys.gravity_m_s2, ts - self.t_ball[j]);
                                [b.x_m - c[0], b.y_m - c[1]]
                            }
                        };
                    }
                }
                self.sampler.record(ts, tip, |j| rels[j]);
            }
            self.stats.steps += 1;
            self.stats.min_step_s = self.stats.min_step_s.min(h_used);
            self.t = t_new;
            std::mem::swap(&mut y, &mut y1);
            std::mem::swap(&mut f0, &mut f1);
            h = h_try * fac;
            self.h_contact = h;
            let done = self.t >= self.set.t_end_s;
            if let Some((te, j, release)) = event
                && te <= t_new + 1e-18
                && !done
            {
                self.store_contact_state(&active, &y);
                if release {
                    self.close_contact(j);
                } else {
                    self.open_contact(j, true, None);
                }
                self.stats.rhs_evaluations = self.stepper.evaluations;
                return Ok(());
            }
            if done || self.t >= t_limit {
                self.store_contact_state(&active, &y);
                self.stats.rhs_evaluations = self.stepper.evaluations;
                return Ok(());
            }
        }
    }

    fn store_contact_state(&mut self, active: &[usize], y: &[f64]) {
        let nq = self.sys.n_q();
        self.q.copy_from_slice(&y[..nq]);
        self.qd.copy_from_slice(&y[nq..2 * nq]);
        for (s, &j) in active.iter().enumerate() {
            let o = 2 * nq + 5 * s;
            self.balls[j] =
                BallState { x_m: y[o], y_m: y[o + 1], vx_m_s: y[o + 2], vy_m_s: y[o + 3], spin_rad_s: y[o + 4] };
            self.t_ball[j] = self.t;
        }
        let n = y.len();
        self.acc.copy_from_slice(&y[n - 4..]);
    }

    fn finish(mut self, e0: (f64, f64, f64)) -> Result<SimOutput, ImpactError> {
        // bring free balls to the end time
        let g = self.sys.gravity_m_s2;
        for j in 0..self.balls.len() {
            if self.contact[j].is_none() {
                self.balls[j] = ballistic(&self.balls[j], g, self.t - self.t_ball[j]);
                self.t_ball[j] = self.t;
            }
        }
        for j in 0..self.balls.len() {
            if self.contact[j].is_some() {
                let acc = &mut self.ball_acc[j];
                let from = acc.onset_t.max(self.set.t_measure_from_s);
                if self.t > from {
                    acc.contact_time_measured += self.t - from;
                }
            }
        }
        let e1 = self.energy();
        let [w, dm, dc, df] = self.acc;
        let (db, dball, del) = (e1.0 - e0.0, e1.1 - e0.1, e1.2 - e0.2);
        let residual = w - dm - dc - df - db - dball - del;
        let ledger = EnergyLedger {
            external_work_j: w,
            modal_damping_loss_j: dm,
            contact_dissipation_j: dc,
            friction_loss_j: df,
            delta_bar_energy_j: db,
            delta_ball_energy_j: dball,
            delta_contact_elastic_j: del,
            balance_residual_j: residual,
            balance_relative_error: if w.abs() > 0.0 { residual.abs() / w.abs() } else { residual.abs() },
        };
        let Some(rms) = self.sampler.rms() else {
            return Err(ImpactError::invalid("sample_dt_s", "no samples fell in the measured window".into()));
        };
        let window_rms = self.sampler.window_rms();
        let t_meas = self.set.t_end_s - self.set.t_measure_from_s;
        let balls = self.ball_acc.iter().map(|a| a.stats(t_meas)).collect();
        self.stats.rhs_evaluations = self.stepper.evaluations;
        if !self.stats.min_step_s.is_finite() {
            self.stats.min_step_s = 0.0;
        }
        if !(rms[0].is_finite() && rms[1].is_finite()) {
            return Err(ImpactError::NonFinite { time_s: self.t });
        }
        Ok(SimOutput {
            rms_tip_m: rms,
            window_rms_x_m: window_rms,
            first_harmonic_tip_m: self.sampler.first_harmonic(),
            t_s: std::mem::take(&mut self.sampler.t),
            tip_m: std::mem::take(&mut self.sampler.tip),
            ball_rel_m: std::mem::take(&mut self.sampler.rel),
            ledger,
            balls,
            solver: self.stats,
            final_state: InitialState {
                q: self.q.clone(),
                qd: self.qd.clone(),
                balls: self.balls.clone(),
                contact_approach_speed_m_s: self.contact.iter().map(|c| c.map(|c| c.approach_speed)).collect(),
            },
        })
    }
}
