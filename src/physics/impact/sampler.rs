//! Output sampling and statistics of an impact-damper run: the uniform-in-time sampler (RMS over the measured
//! window and its sub-windows, decimated time series) and the per-ball impact accumulators with the statistics
//! reported from them. Separate from the driver [`super::sim`], which only decides *when* to sample and count.

use super::state::{BallStats, RunSettings};

#[derive(Debug, Default, Clone, Copy)]
pub(super) struct BallAcc {
    pub(super) impacts_measured: u64,
    pub(super) impacts_total: u64,
    pub(super) contact_time_measured: f64,
    pub(super) speed_sum: f64,
    pub(super) speed_max: f64,
    pub(super) floored: u64,
    pub(super) c2: f64,
    pub(super) s2: f64,
    pub(super) onset_t: f64,
}

impl BallAcc {
    /// The ball's statistics over a measured window of `t_meas` seconds.
    pub(super) fn stats(&self, t_meas: f64) -> BallStats {
        let n = self.impacts_measured.max(1) as f64;
        let (c2, s2) = (self.c2 / n, self.s2 / n);
        BallStats {
            impacts_measured: self.impacts_measured,
            impacts_total: self.impacts_total,
            contact_fraction: self.contact_time_measured / t_meas,
            mean_impact_speed_m_s: self.speed_sum / n,
            max_impact_speed_m_s: self.speed_max,
            floored_onsets: self.floored,
            impact_axis_concentration: if self.impacts_measured > 0 { (c2 * c2 + s2 * s2).sqrt() } else { 0.0 },
            impact_axis_rad: 0.5 * s2.atan2(c2),
        }
    }
}

pub(super) struct Sampler {
    dt: f64,
    next_k: u64,
    t_measure: f64,
    t_end: f64,
    sumsq: [f64; 2],
    n: u64,
    win_sumsq: Vec<f64>,
    win_n: Vec<u64>,
    /// Least-squares fit of tip ≈ c0 + a cos ωt + b sin ωt over the measured window at the first harmonic's ω
    /// (`None` without a harmonic force): the normal equations' sums.
    harmonic: Option<HarmonicFit>,
    decim: u64,
    pub(super) t: Vec<f64>,
    pub(super) tip: [Vec<f64>; 2],
    pub(super) rel: Vec<Vec<[f64; 2]>>,
}

impl Sampler {
    /// An empty sampler for the run `s` with `nb` balls (output decimated to at most `s.max_output_points`).
    /// `omega_rad_s`: the forcing frequency whose first-harmonic tip response is fitted (`None`: no fit).
    pub(super) fn new(s: &RunSettings, nb: usize, omega_rad_s: Option<f64>) -> Self {
        let n_samples = (s.t_end_s / s.sample_dt_s) as u64 + 1;
        let decim = n_samples.div_ceil(s.max_output_points.max(1) as u64).max(1);
        Sampler {
            dt: s.sample_dt_s,
            next_k: 0,
            t_measure: s.t_measure_from_s,
            t_end: s.t_end_s,
            sumsq: [0.0; 2],
            n: 0,
            win_sumsq: vec![0.0; s.windows.max(1)],
            win_n: vec![0; s.windows.max(1)],
            harmonic: omega_rad_s.filter(|w| *w > 0.0 && w.is_finite()).map(HarmonicFit::new),
            decim,
            t: Vec::new(),
            tip: [Vec::new(), Vec::new()],
            rel: vec![Vec::new(); nb],
        }
    }
    pub(super) fn next_time(&self) -> f64 {
        self.next_k as f64 * self.dt
    }
    /// Whether the next sample goes into the decimated output (then the ball positions are needed).
    pub(super) fn keeps_next(&self) -> bool {
        self.next_k.is_multiple_of(self.decim)
    }
    pub(super) fn record(&mut self, t: f64, tip: [f64; 2], rel: impl Fn(usize) -> [f64; 2]) {
        if t >= self.t_measure {
            self.sumsq[0] += tip[0] * tip[0];
            self.sumsq[1] += tip[1] * tip[1];
            self.n += 1;
            let nw = self.win_sumsq.len();
            let w = (((t - self.t_measure) / (self.t_end - self.t_measure)) * nw as f64) as usize;
            let w = w.min(nw - 1);
            self.win_sumsq[w] += tip[0] * tip[0];
            self.win_n[w] += 1;
            if let Some(h) = &mut self.harmonic {
                h.add(t, tip);
            }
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

    /// RMS of the tip displacement over the measured window, X and Y (Eq. 51); `None` when no sample fell in it.
    pub(super) fn rms(&self) -> Option<[f64; 2]> {
        if self.n == 0 {
            return None;
        }
        Some([(self.sumsq[0] / self.n as f64).sqrt(), (self.sumsq[1] / self.n as f64).sqrt()])
    }

    /// First-harmonic tip response over the measured window, per axis `[cos, sin]` amplitudes [m] of
    /// tip ≈ c0 + a cos ωt + b sin ωt; `None` without a harmonic force or when the window cannot resolve ω.
    pub(super) fn first_harmonic(&self) -> Option<[[f64; 2]; 2]> {
        self.harmonic.as_ref().and_then(HarmonicFit::solve)
    }

    /// RMS of X over each of the `windows` equal parts of the measured window (0 for a window without samples).
    pub(super) fn window_rms(&self) -> Vec<f64> {
        self.win_sumsq.iter().zip(&self.win_n).map(|(s, n)| if *n > 0 { (s / *n as f64).sqrt() } else { 0.0 }).collect()
    }
}

/// Sums of the normal equations of the three-term fit x ≈ c0 + a cos ωt + b sin ωt, both axes.
///
/// Written by hand: three accumulated sums and a 3×3 solve per run, nothing a linear-algebra crate would add to.
struct HarmonicFit {
    omega: f64,
    /// Gram matrix of (1, cos, sin): [n, Σc, Σs, Σc², Σcs, Σs²].
    g: [f64; 6],
    /// Right-hand sides per axis: [Σx, Σx c, Σx s].
    r: [[f64; 3]; 2],
}

impl HarmonicFit {
    fn new(omega: f64) -> Self {
        HarmonicFit { omega, g: [0.0; 6], r: [[0.0; 3]; 2] }
    }
    fn add(&mut self, t: f64, tip: [f64; 2]) {
        let (s, c) = (self.omega * t).sin_cos();
        let g = &mut self.g;
        g[0] += 1.0;
        g[1] += c;
        g[2] += s;
        g[3] += c * c;
        g[4] += c * s;
        g[5] += s * s;
        for (r, x) in self.r.iter_mut().zip(tip) {
            r[0] += x;
            r[1] += x * c;
            r[2] += x * s;
        }
    }
    fn solve(&self) -> Option<[[f64; 2]; 2]> {
        let [n, sc, ss, scc, scs, sss] = self.g;
        // a window far shorter than a period leaves cos or sin nearly constant, collinear with the offset
        if n < 3.0 || (scc / n - (sc / n).powi(2)).min(sss / n - (ss / n).powi(2)) < 1e-3 {
            return None;
        }
        let inv = nalgebra::Matrix3::new(n, sc, ss, sc, scc, scs, ss, scs, sss).try_inverse()?;
        let mut out = [[0.0; 2]; 2];
        for (o, r) in out.iter_mut().zip(&self.r) {
            let x = inv * nalgebra::Vector3::new(r[0], r[1], r[2]);
            if !(x[1].is_finite() && x[2].is_finite()) {
                return None;
            }
            *o = [x[1], x[2]];
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_harmonic_fit_recovers_offset_cos_and_sin_amplitudes_over_a_non_integer_window() {
        let w = 2.0 * std::f64::consts::PI * 713.0;
        let mut h = HarmonicFit::new(w);
        let dt = 1.0 / 40_000.0;
        // 7.3 periods, a start off the period grid, a second harmonic the fit must not take for the first
        for k in 0..((7.3 / 713.0) / dt) as usize {
            let t = 0.0123 + k as f64 * dt;
            let x = 2e-6 + 3e-5 * (w * t).cos() - 1e-5 * (w * t).sin() + 4e-6 * (2.0 * w * t).sin();
            h.add(t, [x, -0.5 * x]);
        }
        let [ax, ay] = h.solve().expect("resolvable");
        // a finite window leaks the second harmonic into the fit; 7 periods keep that below 1 %
        assert!((ax[0] / 3e-5 - 1.0).abs() < 1e-2, "{ax:?}");
        assert!((ax[1] / -1e-5 - 1.0).abs() < 3e-2, "{ax:?}");
        assert!((ay[0] / -1.5e-5 - 1.0).abs() < 1e-2, "{ay:?}");
        // exactly without the second harmonic
        let mut h = HarmonicFit::new(w);
        for k in 0..300 {
            let t = 0.0123 + k as f64 * dt;
            h.add(t, [3e-5 * (w * t).cos() - 1e-5 * (w * t).sin(), 0.0]);
        }
        let [ax, _] = h.solve().expect("resolvable");
        assert!((ax[0] - 3e-5).abs() < 1e-15 && (ax[1] + 1e-5).abs() < 1e-15, "{ax:?}");
    }

    #[test]
    fn a_window_far_shorter_than_a_period_gives_no_fit() {
        let w = 2.0 * std::f64::consts::PI * 10.0;
        let mut h = HarmonicFit::new(w);
        for k in 0..50 {
            h.add(k as f64 * 1e-6, [1e-6, 0.0]);
        }
        assert!(h.solve().is_none());
    }
}
