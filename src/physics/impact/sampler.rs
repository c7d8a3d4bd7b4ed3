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
    decim: u64,
    pub(super) t: Vec<f64>,
    pub(super) tip: [Vec<f64>; 2],
    pub(super) rel: Vec<Vec<[f64; 2]>>,
}

impl Sampler {
    /// An empty sampler for the run `s` with `nb` balls (output decimated to at most `s.max_output_points`).
    pub(super) fn new(s: &RunSettings, nb: usize) -> Self {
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

    /// RMS of X over each of the `windows` equal parts of the measured window (0 for a window without samples).
    pub(super) fn window_rms(&self) -> Vec<f64> {
        self.win_sumsq.iter().zip(&self.win_n).map(|(s, n)| if *n > 0 { (s / *n as f64).sqrt() } else { 0.0 }).collect()
    }
}
