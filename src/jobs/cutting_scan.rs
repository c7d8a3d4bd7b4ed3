//! The `cutting_scan` job: simulated stability over a depth × spindle-speed grid (issue 15 item 2). Every cell is
//! one `cutting` simulation and one part of the job (computed once, kept across restarts, like map cells); the merge
//! reads the simulated boundary at each speed off the cells and lays the linear lobes' envelope beside it.

use super::JobError;
use super::cutting::{CutSpec, CuttingJob, run as run_cut};
use super::stability::ModeSource;
use crate::physics::cutting::{Verdict, VerdictBasis};
use crate::physics::progress::NoProgress;
use crate::physics::stability::{EnvelopePoint, Mode, SpeedRange, StabilityProblem, limit_depth_at, stability_diagram};
use crate::physics::{Cancel, Progress};

/// Most values per axis.
pub const MAX_AXIS_VALUES: usize = 100;

#[derive(Debug, Clone)]
pub struct CuttingScanJob {
    source: ModeSource,
    force_angle_deg: f64,
    /// The cut; its depth and speed are replaced per cell.
    cut: CutSpec,
    speeds_rpm: Vec<f64>,
    depths_m: Vec<f64>,
}

/// One simulated cell.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanCell {
    pub index: usize,
    pub spindle_speed_rpm: f64,
    pub depth_of_cut_m: f64,
    pub verdict: Verdict,
    pub verdict_basis: VerdictBasis,
    pub growth_rate_per_s: Option<f64>,
    pub chatter_frequency_hz: Option<f64>,
    pub rms_acceleration_m_s2: f64,
    pub shop_floor_chatter: bool,
    pub out_of_cut_fraction: f64,
    /// The linear limit at this speed (m), `None` where no lobe reaches it.
    pub linear_limit_m: Option<f64>,
    /// The tool-point modes the cell simulated (the same in every cell).
    pub modes: Vec<Mode>,
}

/// The simulated limit at one speed, read off the scanned depths.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanBoundary {
    pub spindle_speed_rpm: f64,
    /// Deepest stable depth below the shallowest chattering one, and that one (m); `None` at the grid's ends.
    pub stable_depth_m: Option<f64>,
    pub chatter_depth_m: Option<f64>,
    /// Their geometric mean, when both exist (m).
    pub depth_m: Option<f64>,
    pub linear_limit_m: Option<f64>,
}

#[derive(Debug, Clone)]
pub struct CuttingScanOutput {
    pub speeds_rpm: Vec<f64>,
    pub depths_m: Vec<f64>,
    pub cells: Vec<ScanCell>,
    pub boundary: Vec<ScanBoundary>,
    /// The linear envelope over the scanned speeds (empty for a single speed).
    pub linear_envelope: Vec<EnvelopePoint>,
    pub modes: Vec<Mode>,
    pub feed_m_per_rev: f64,
    pub specific_cutting_force_n_m2: f64,
}

fn check_axis(field: &str, values: &[f64]) -> Result<(), JobError> {
    let bad = |reason: String| Err(JobError::Invalid { field: field.into(), reason });
    if values.is_empty() || values.len() > MAX_AXIS_VALUES {
        return bad(format!("give 1…{MAX_AXIS_VALUES} values, got {}", values.len()));
    }
    if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
        return bad(format!("every value must be a finite number > 0, got {v}"));
    }
    if values.windows(2).any(|w| w[1] <= w[0]) {
        return bad("values must be strictly increasing".into());
    }
    Ok(())
}

impl CuttingScanJob {
    /// Checks the axes and every cell's cut (the kernel's checks on the first and last speed and depth, which bound
    /// the step count); a damper's sweep is refused (it would run per cell): give its ζ_eq through explicit modes.
    pub fn new(
        source: ModeSource,
        force_angle_deg: f64,
        cut: CutSpec,
        speeds_rpm: Vec<f64>,
        depths_m: Vec<f64>,
    ) -> Result<Self, JobError> {
        check_axis("spindle_speed_rpm", &speeds_rpm)?;
        check_axis("depth_of_cut_m", &depths_m)?;
        if let ModeSource::Bar { damper_sweep: Some(_), mode1_damping_override: None, .. } = &source {
            return Err(JobError::Invalid {
                field: "damper".into(),
                reason: "a scan would run the damper's sweep in every cell: run a stability job once and give its \
                         modes (with ζ_eq) explicitly"
                    .into(),
            });
        }
        let job = CuttingScanJob { source, force_angle_deg, cut, speeds_rpm, depths_m };
        for &n in [job.speeds_rpm[0], job.speeds_rpm[job.speeds_rpm.len() - 1]].iter() {
            for &a in [job.depths_m[0], job.depths_m[job.depths_m.len() - 1]].iter() {
                job.cell_job(n, a)?;
            }
        }
        Ok(job)
    }

    fn cell_job(&self, spindle_speed_rpm: f64, depth_of_cut_m: f64) -> Result<CuttingJob, JobError> {
        let cut = CutSpec { spindle_speed_rpm, depth_of_cut_m, ..self.cut.clone() };
        CuttingJob::new(self.source.clone(), self.force_angle_deg, cut).map_err(|e| match e {
            JobError::Invalid { field, reason } if field == "cutting.spindle_speed_rpm" => {
                JobError::Invalid { field: "spindle_speed_rpm".into(), reason }
            }
            JobError::Invalid { field, reason } if field == "cutting.depth_of_cut_m" => {
                JobError::Invalid { field: "depth_of_cut_m".into(), reason }
            }
            other => other,
        })
    }

    pub fn cut(&self) -> &CutSpec {
        &self.cut
    }

    pub fn source(&self) -> &ModeSource {
        &self.source
    }

    pub fn speeds_rpm(&self) -> &[f64] {
        &self.speeds_rpm
    }

    pub fn depths_m(&self) -> &[f64] {
        &self.depths_m
    }

    /// A cell's job, as the cost estimate needs it.
    pub fn first_cell(&self) -> Result<CuttingJob, JobError> {
        self.cell_job(self.speeds_rpm[0], self.depths_m[0])
    }
}

/// Cells of the scan: speeds × depths, index = speed index × depths + depth index.
pub fn cells(job: &CuttingScanJob) -> usize {
    job.speeds_rpm.len() * job.depths_m.len()
}

/// Simulates cell `index`.
pub fn run_cell(
    job: &CuttingScanJob,
    index: usize,
    progress: &dyn Progress,
    cancel: &dyn Cancel,
) -> Result<ScanCell, JobError> {
    let nd = job.depths_m.len();
    if index >= cells(job) {
        return Err(JobError::Internal(format!("scan cell {index} of {}", cells(job))));
    }
    let (n, a) = (job.speeds_rpm[index / nd], job.depths_m[index % nd]);
    let out = run_cut(&job.cell_job(n, a)?, progress, cancel)?;
    let r = &out.run;
    Ok(ScanCell {
        index,
        spindle_speed_rpm: n,
        depth_of_cut_m: a,
        verdict: r.verdict,
        verdict_basis: r.verdict_basis,
        growth_rate_per_s: r.growth.map(|g| g.rate_per_s),
        chatter_frequency_hz: r.chatter_frequency_hz,
        rms_acceleration_m_s2: r.rms_acceleration_m_s2,
        shop_floor_chatter: r.shop_floor_chatter,
        out_of_cut_fraction: r.out_of_cut_fraction,
        linear_limit_m: out.linear.map(|l| l.limit.depth_m),
        modes: out.modes,
    })
}

/// The boundary at each speed and the linear envelope, from all cells in index order.
pub fn merge(job: &CuttingScanJob, cells_in: Vec<ScanCell>) -> Result<CuttingScanOutput, JobError> {
    let n = cells(job);
    if cells_in.len() != n || cells_in.iter().enumerate().any(|(i, c)| c.index != i) {
        return Err(JobError::Internal(format!("scan merge needs cells 0…{} in order", n - 1)));
    }
    let nd = job.depths_m.len();
    let boundary = job
        .speeds_rpm
        .iter()
        .enumerate()
        .map(|(i, &speed)| {
            let column = &cells_in[i * nd..(i + 1) * nd];
            let first_chatter = column.iter().position(|c| c.verdict == Verdict::Chatter);
            let chatter_depth_m = first_chatter.map(|k| column[k].depth_of_cut_m);
            let stable_depth_m = match first_chatter {
                Some(0) => None,
                Some(k) => Some(column[k - 1].depth_of_cut_m),
                None => Some(column[nd - 1].depth_of_cut_m),
            };
            ScanBoundary {
                spindle_speed_rpm: speed,
                stable_depth_m,
                chatter_depth_m,
                depth_m: stable_depth_m.zip(chatter_depth_m).map(|(s, c)| (s * c).sqrt()),
                linear_limit_m: column[0].linear_limit_m,
            }
        })
        .collect();
    let modes = cells_in[0].modes.clone();
    let (lo, hi) = (job.speeds_rpm[0], job.speeds_rpm[job.speeds_rpm.len() - 1]);
    let linear_envelope = if hi > lo {
        let p = StabilityProblem {
            modes: modes.clone(),
            force_angle_deg: job.force_angle_deg,
            specific_cutting_force_n_m2: job.cut.specific_cutting_force_n_m2,
            spindle_speed_rpm: SpeedRange { from_rpm: lo, to_rpm: hi },
            max_points_per_lobe: 50,
            lobe_depth_ceiling_m: None,
        };
        match stability_diagram(&p) {
            Ok(d) => d.envelope,
            Err(_) => job.speeds_rpm.iter().filter_map(|&s| limit_depth_at(&p, s).ok()).collect(),
        }
    } else {
        Vec::new()
    };
    Ok(CuttingScanOutput {
        speeds_rpm: job.speeds_rpm.clone(),
        depths_m: job.depths_m.clone(),
        cells: cells_in,
        boundary,
        linear_envelope,
        modes,
        feed_m_per_rev: job.cut.feed_m_per_rev,
        specific_cutting_force_n_m2: job.cut.specific_cutting_force_n_m2,
    })
}

/// The whole scan in this process (cells in parallel, merged in index order).
pub fn run(job: &CuttingScanJob, progress: &dyn Progress, cancel: &dyn Cancel) -> Result<CuttingScanOutput, JobError> {
    merge(job, super::run_cells(cells(job), progress, |i| run_cell(job, i, &NoProgress, cancel))?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::NeverCancel;
    use crate::physics::cutting::DEFAULT_STEPS_PER_MODE_PERIOD as DEFAULT_STEPS;

    fn scan(speeds: Vec<f64>, depths: Vec<f64>) -> CuttingScanJob {
        CuttingScanJob::new(
            ModeSource::Explicit(vec![Mode::sdof(725.0, 1.2e6, 0.02)]),
            0.0,
            CutSpec {
                specific_cutting_force_n_m2: 2.0e9,
                depth_of_cut_m: 1e-5,
                feed_m_per_rev: 1e-4,
                spindle_speed_rpm: 1e4,
                duration_s: Some(0.4),
                steps_per_mode_period: DEFAULT_STEPS,
                rms_acceleration_limit_m_s2: 100.0,
                damper_model: crate::jobs::cutting::DamperModel::Balls,
                relative_tolerance: 1e-7,
            },
            speeds,
            depths,
        )
        .unwrap()
    }

    /// The simulated boundary brackets the analytic limit at every speed: the linear limit lies between the
    /// deepest stable and the shallowest chattering depth of the grid (or within 1 % of one of them).
    #[test]
    fn scan_boundary_brackets_the_lobes() {
        let speeds: Vec<f64> = (0..8).map(|i| 11_000.0 + 1000.0 * f64::from(i)).collect();
        let depths: Vec<f64> = (0..16).map(|i| 18e-6 * 1.1f64.powi(i)).collect();
        let job = scan(speeds, depths);
        let out = run(&job, &NoProgress, &NeverCancel).unwrap();
        assert_eq!(out.cells.len(), 128);
        assert!(!out.linear_envelope.is_empty());
        let mut bracketed = 0;
        for b in &out.boundary {
            let lim = b.linear_limit_m.unwrap();
            let n = b.spindle_speed_rpm;
            match (b.stable_depth_m, b.chatter_depth_m) {
                (Some(s), Some(c)) => {
                    bracketed += 1;
                    assert!(s < lim * 1.01 && c > lim * 0.99, "{n} rpm: stable {s}, chatter {c}, linear {lim}");
                }
                // every depth stable: the limit lies above the grid
                (Some(s), None) => assert!(lim > s * 0.99, "{n} rpm: all stable to {s}, linear {lim}"),
                (None, c) => panic!("{n} rpm: the shallowest depth chatters ({c:?}), linear {lim}"),
            }
        }
        assert!(bracketed >= 6, "{bracketed} speeds bracketed");
        // the merge of the parts, computed one by one, is the whole run
        let parts: Vec<ScanCell> =
            (0..cells(&job)).map(|i| run_cell(&job, i, &NoProgress, &NeverCancel).unwrap()).collect();
        let merged = merge(&job, parts).unwrap();
        assert_eq!(merged.cells, out.cells);
        assert_eq!(merged.boundary, out.boundary);
    }

    #[test]
    fn bad_axes_are_named() {
        let e = CuttingScanJob::new(
            ModeSource::Explicit(vec![Mode::sdof(725.0, 1.2e6, 0.02)]),
            0.0,
            scan(vec![1e4], vec![1e-5]).cut.clone(),
            vec![2e4, 1e4],
            vec![1e-5],
        )
        .unwrap_err();
        assert!(e.to_string().contains("spindle_speed_rpm") && e.to_string().contains("increasing"), "{e}");
        let e = CuttingScanJob::new(
            ModeSource::Explicit(vec![Mode::sdof(725.0, 1.2e6, 0.02)]),
            0.0,
            scan(vec![1e4], vec![1e-5]).cut.clone(),
            vec![1e4],
            vec![-1e-5],
        )
        .unwrap_err();
        assert!(e.to_string().contains("depth_of_cut_m"), "{e}");
    }
}
