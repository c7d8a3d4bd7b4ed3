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

pub use super::free::BallState;
use super::free::{FreeBar, ballistic, cavity, gap, hermite_bound, hermite_max, illinois};
use super::rk::{Controller, Dopri5, hermite};
use super::{Excitation, ImpactError, ImpactSystem};
use crate::physics::{Cancel, Progress};

/// Full initial state: modal coordinates q, q̇ (index 2·mode + plane, plane 0 = X) and the balls.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialState {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub balls: Vec<BallState>,
    /// The contact law's memory: the approach speed δ̇⁻ [m/s] of each ball's open contact (`None`: not touching).
    /// Empty, or one entry per ball. A final state carries it, so a run continued from it is the same hybrid
    /// system as one uninterrupted run; a ball that starts touching without it takes its normal speed (at least
    /// the floor) as δ̇⁻ — for a ball resting on the wall that is the floor, i.e. a very stiff dashpot.
    pub contact_approach_speed_m_s: Vec<Option<f64>>,
}

impl InitialState {
    /// A state with no open contacts recorded.
    pub fn new(q: Vec<f64>, qd: Vec<f64>, balls: Vec<BallState>) -> Self {
        InitialState { q, qd, balls, contact_approach_speed_m_s: Vec::new() }
    }
}

/// How long and how finely to run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSettings {
    /// End time [s].
    pub t_end_s: f64,
    /// Start of the measured (post-transient) window [s].
    pub t_measure_from_s: f64,
    /// Output / RMS sampling step [s].
    pub sample_dt_s: f64,
    /// Largest number of points in the returned (decimated) time series.
    pub max_output_points: usize,
    /// Relative tolerance of the contact-phase integrator.
    pub rtol: f64,
    /// Step limit (all phases).
    pub max_steps: u64,
    /// Number of equal windows of the measured span whose RMS values are reported (settling check).
    pub windows: usize,
}

/// Integrator statistics, reported with every result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolverStats {
    pub steps: u64,
    pub rejected_steps: u64,
    pub rhs_evaluations: u64,
    pub contacts: u64,
    pub min_step_s: f64,
    pub free_flight_intervals: u64,
    /// Onsets located (bracket refinements).
    pub events_located: u64,
    /// Near-grazing approaches that stayed unresolved at the finest subdivision (< 1.7e-9·c from the wall).
    pub grazing_unresolved: u64,
}

/// Energy ledger over the whole run [J]; it must close: W = D_modal + D_contact + D_friction + ΔE.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyLedger {
    pub external_work_j: f64,
    pub modal_damping_loss_j: f64,
    pub contact_dissipation_j: f64,
    pub friction_loss_j: f64,
    /// Change of bar kinetic + strain energy.
    pub delta_bar_energy_j: f64,
    /// Change of ball kinetic (translation + spin) + gravitational potential energy.
    pub delta_ball_energy_j: f64,
    /// Change of elastic energy stored in open contacts.
    pub delta_contact_elastic_j: f64,
    pub balance_residual_j: f64,
    /// |residual| / |external work|.
    pub balance_relative_error: f64,
}

/// Per-ball statistics (impact counts in the measured window).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BallStats {
    pub impacts_measured: u64,
    pub impacts_total: u64,
    /// Fraction of the measured window spent in contact.
    pub contact_fraction: f64,
    pub mean_impact_speed_m_s: f64,
    pub max_impact_speed_m_s: f64,
    /// Onsets whose approach speed was below the floor (raised to it).
    pub floored_onsets: u64,
    /// Mean resultant length of the doubled impact angles in [0, 1]: 1 = all impacts along one axis (collinear).
    pub impact_axis_concentration: f64,
    /// Direction of that axis [rad] from +X.
    pub impact_axis_rad: f64,
}

/// Result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOutput {
    /// RMS of the tip displacement over the measured window [m] (Eq. 51), X and Y.
    pub rms_tip_m: [f64; 2],
    /// RMS of X over each of `windows` equal parts of the measured window [m].
    pub window_rms_x_m: Vec<f64>,
    /// Decimated time series: t, tip x, tip y.
    pub t_s: Vec<f64>,
    pub tip_m: [Vec<f64>; 2],
    /// Decimated ball centre positions relative to the moving cavity centre [m], per ball.
    pub ball_rel_m: Vec<Vec<[f64; 2]>>,
    pub ledger: EnergyLedger,
    pub balls: Vec<BallStats>,
    pub solver: SolverStats,
    pub final_state: InitialState,
}

const LOBATTO: [(f64, f64); 4] =
    [(0.0, 1.0 / 12.0), (0.276_393_202_250_021, 5.0 / 12.0), (0.723_606_797_749_979, 5.0 / 12.0), (1.0, 1.0 / 12.0)];

/// Open contact of a ball.
#[derive(Debug, Clone, Copy)]
struct Contact {
    approach_speed: f64,
}

#[derive(Debug, Default, Clone, Copy)]
struct BallAcc {
    impacts_measured: u64,
    impacts_total: u64,
    contact_time_measured: f64,
    speed_sum: f64,
    speed_max: f64,
    floored: u64,
    c2: f64,
    s2: f64,
    onset_t: f64,
}

struct Sampler {
    dt: f64,
    next_k: u64,
    t_measure: f64,
    t_end: f64,
    sumsq: [f64; 2],
    n: u64,
    win_sumsq: Vec<f64>,
    win_n: Vec<u64>,
    decim: u64,
    t: Vec<f64>,
    tip: [Vec<f64>; 2],
    rel: Vec<Vec<[f64; 2]>>,
}

impl Sampler {
    fn next_time(&self) -> f64 {
        self.next_k as f64 * self.dt
    }
    /// Whether the next sample goes into the decimated output (then the ball positions are needed).
    fn keeps_next(&self) -> bool {
        self.next_k.is_multiple_of(self.decim)
    }
    fn record(&mut self, t: f64, tip: [f64; 2], rel: impl Fn(usize) -> [f64; 2]) {
        if t >= self.t_measure {
            self.sumsq[0] += tip[0] * tip[0];
            self.sumsq[1] += tip[1] * tip[1];
            self.n += 1;
            let nw = self.win_sumsq.len();
            let w = (((t - self.t_measure) / (self.t_end - self.t_measure)) * nw as f64) as usize;
            let w = w.min(nw - 1);
            self.win_sumsq[w] += tip[0] * tip[0];
            self.win_n[w] += 1;
        }
        if self.next_k.is_multiple_of(self.decim) {
            self.t.push(t);
            self.tip[0].push(tip[0]);
            self.tip[1].push(tip[1]);
            for (j, r) in self.rel.iter_mut().enumerate() {
                r.push(rel(j));
            }
        }
        self.next_k += 1;
    }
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
    if !(s.t_end_s.is_finite() && s.t_end_s > 0.0) {
        return Err(ImpactError::invalid("duration", format!("must be > 0, got {} s", s.t_end_s)));
    }
    if !(s.t_measure_from_s >= 0.0 && s.t_measure_from_s < s.t_end_s) {
        return Err(ImpactError::invalid("transient", "the measured window must be inside the run".into()));
    }
    if !(s.sample_dt_s > 0.0 && s.sample_dt_s < s.t_end_s - s.t_measure_from_s) {
        return Err(ImpactError::invalid("sample_dt_s", "must be > 0 and shorter than the measured window".into()));
    }
    if !(s.rtol > 1e-13 && s.rtol < 1e-2) {
        return Err(ImpactError::invalid("relative_tolerance", format!("must be in (1e-13, 1e-2), got {}", s.rtol)));
    }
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
    let n_samples = (s.t_end_s / s.sample_dt_s) as u64 + 1;
    let decim = n_samples.div_ceil(s.max_output_points.max(1) as u64).max(1);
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
        sampler: Sampler {
            dt: s.sample_dt_s,
            next_k: 0,
            t_measure: s.t_measure_from_s,
            t_end: s.t_end_s,
            sumsq: [0.0; 2],
            n: 0,
            win_sumsq: vec![0.0; s.windows.max(1)],
            win_n: vec![0; s.windows.max(1)],
            decim,
            t: Vec::new(),
            tip: [Vec::new(), Vec::new()],
            rel: vec![Vec::new(); nb],
        },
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
        let sm = &self.sampler;
        if sm.n == 0 {
            return Err(ImpactError::invalid("sample_dt_s", "no samples fell in the measured window".into()));
        }
        let rms = [(sm.sumsq[0] / sm.n as f64).sqrt(), (sm.sumsq[1] / sm.n as f64).sqrt()];
        let window_rms: Vec<f64> = sm
            .win_sumsq
            .iter()
            .zip(&sm.win_n)
            .map(|(s, n)| if *n > 0 { (s / *n as f64).sqrt() } else { 0.0 })
            .collect();
        let t_meas = self.set.t_end_s - self.set.t_measure_from_s;
        let balls = self
            .ball_acc
            .iter()
            .map(|a| {
                let n = a.impacts_measured.max(1) as f64;
                let (c2, s2) = (a.c2 / n, a.s2 / n);
                BallStats {
                    impacts_measured: a.impacts_measured,
                    impacts_total: a.impacts_total,
                    contact_fraction: a.contact_time_measured / t_meas,
                    mean_impact_speed_m_s: a.speed_sum / n,
                    max_impact_speed_m_s: a.speed_max,
                    floored_onsets: a.floored,
                    impact_axis_concentration: if a.impacts_measured > 0 { (c2 * c2 + s2 * s2).sqrt() } else { 0.0 },
                    impact_axis_rad: 0.5 * s2.atan2(c2),
                }
            })
            .collect();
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

/// tanh to within 4e-16 absolute (all the friction force needs), at a third of libm's cost: libm's `tanh` goes
/// through `expm1` for full relative accuracy near zero and took a third of the whole solver's time (perf, small-gap
/// map cell). Beyond |x| = 19.1, tanh(x) rounds to ±1.
#[inline]
pub(crate) fn tanh_fast(x: f64) -> f64 {
    if x.abs() >= 19.1 {
        return x.signum();
    }
    let e = (2.0 * x).exp();
    (e - 1.0) / (e + 1.0)
}

/// Right-hand side of the contact phase: y = [q, q̇, (x, y, ẋ, ẏ, ω) per touching ball, W, D_modal, D_contact, D_fric].
fn contact_rhs(
    sys: &ImpactSystem,
    exc: &Excitation,
    active: &[usize],
    v_app: &[f64],
    t: f64,
    y: &[f64],
    dy: &mut [f64],
) {
    let nq = sys.n_q();
    let (q, qd) = (&y[..nq], &y[nq..2 * nq]);
    let f_tip = exc.force(t);
    // bar equations first (external force, damping, stiffness); ball reactions are subtracted below
    let mut p_ext = 0.0;
    let mut p_damp = 0.0;
    for (i, m) in sys.modes.iter().enumerate() {
        let w2 = m.omega_rad_s * m.omega_rad_s;
        let cd = 2.0 * m.damping_ratio * m.omega_rad_s;
        for (d, f) in f_tip.iter().enumerate() {
            let k = 2 * i + d;
            dy[k] = qd[k];
            dy[nq + k] = m.phi_tip * f - cd * qd[k] - w2 * q[k];
            p_ext += f * m.phi_tip * qd[k];
            p_damp += cd * qd[k] * qd[k];
        }
    }
    let (mut p_contact, mut p_fric) = (0.0, 0.0);
    let c = sys.free_travel_m;
    let mu = sys.friction.coefficient;
    let v_reg = sys.friction.regularisation_speed_m_s;
    for (s, &j) in active.iter().enumerate() {
        let ball = &sys.balls[j];
        let o = 2 * nq + 5 * s;
        let (bx, by, bvx, bvy, w) = (y[o], y[o + 1], y[o + 2], y[o + 3], y[o + 4]);
        let (cv, cvd) = cavity(&ball.phi, q, qd);
        let (rx, ry) = (bx - cv[0], by - cv[1]);
        let rho = (rx * rx + ry * ry).sqrt();
        let (mut fx, mut fy, mut torque) = (0.0, 0.0, 0.0);
        if rho > c {
            let (nx, ny) = (rx / rho, ry / rho);
            let (tx, ty) = (-ny, nx);
            let (rvx, rvy) = (bvx - cvd[0], bvy - cvd[1]);
            let delta = rho - c;
            let delta_dot = rvx * nx + rvy * ny;
            let vt = rvx * tx + rvy * ty + w * ball.radius_m;
            let (fn_, fel) = sys.law.force(sys.hertz_constant, delta, delta_dot, v_app[s]);
            let ft = if mu > 0.0 { -mu * fn_ * tanh_fast(vt / v_reg) } else { 0.0 };
            fx = -fn_ * nx + ft * tx;
            fy = -fn_ * ny + ft * ty;
            torque = ball.radius_m * ft;
            p_contact += (fn_ - fel) * delta_dot;
            p_fric -= ft * vt;
            // reaction on the bar through Φ_i(z_j)
            for (i, p) in ball.phi.iter().enumerate() {
                dy[nq + 2 * i] -= p * fx;
                dy[nq + 2 * i + 1] -= p * fy;
            }
        }
        dy[o] = bvx;
        dy[o + 1] = bvy;
        dy[o + 2] = fx / ball.mass_kg + sys.gravity_m_s2[0];
        dy[o + 3] = fy / ball.mass_kg + sys.gravity_m_s2[1];
        dy[o + 4] = torque / ball.inertia_kg_m2;
    }
    let n = y.len();
    dy[n - 4] = p_ext;
    dy[n - 3] = p_damp;
    dy[n - 2] = p_contact;
    dy[n - 1] = p_fric;
}
