//! The `modal` job: frequencies, mass-normalised shapes, stiffness and (optionally) a receptance FRF of a bar.

use nalgebra::Complex;

use super::JobError;
use crate::physics::beam::{BeamError, BoringBar, ModalSolution, SolverDiagnostics};

/// Largest number of modes a modal job may ask for.
pub const MAX_JOB_MODES: usize = 10;

/// A receptance request: output and input points measured from the tip, damping per mode, frequencies.
#[derive(Debug, Clone)]
pub struct FrfRequest {
    pub output_from_tip_m: f64,
    pub input_from_tip_m: f64,
    pub damping_ratios: Vec<f64>,
    pub frequencies_hz: Vec<f64>,
}

/// A validated modal job: built only by [`ModalJob::new`], which checks everything once.
#[derive(Debug, Clone)]
pub struct ModalJob {
    bar: BoringBar,
    modes: usize,
    /// Number of equally spaced points of each shape in the output (z = 0 … tip).
    shape_points: usize,
    /// Extra points (from the tip) where every Φ is reported exactly.
    evaluate_from_tip_m: Vec<f64>,
    frf: Option<FrfRequest>,
}

impl ModalJob {
    /// Check the counts and that every requested point lies on the bar; errors name the job document's fields.
    pub fn new(
        bar: BoringBar,
        modes: usize,
        shape_points: usize,
        evaluate_from_tip_m: Vec<f64>,
        frf: Option<FrfRequest>,
    ) -> Result<Self, JobError> {
        let bad = |field: String, reason: String| Err(JobError::Invalid { field, reason });
        if modes == 0 || modes > MAX_JOB_MODES {
            return bad("modes".into(), format!("must be between 1 and {MAX_JOB_MODES}, got {modes}"));
        }
        if !(2..=2001).contains(&shape_points) {
            return bad("shape_points".into(), format!("must be in 2…2001, got {shape_points}"));
        }
        let tip = bar.tip_z_m();
        let on_bar = |x: f64| x.is_finite() && x >= 0.0 && x <= tip;
        for (i, x) in evaluate_from_tip_m.iter().enumerate() {
            if !on_bar(*x) {
                return bad(
                    format!("evaluate_from_tip_m[{i}]"),
                    format!("{x} m is not on the bar (0 … {tip} m from the tip)"),
                );
            }
        }
        if let Some(f) = &frf {
            for (p, v) in [("frf.output_from_tip_m", f.output_from_tip_m), ("frf.input_from_tip_m", f.input_from_tip_m)]
            {
                if !on_bar(v) {
                    return bad(p.into(), format!("{v} m is not on the bar (0 … {tip} m from the tip)"));
                }
            }
            if f.damping_ratios.is_empty() {
                return bad("frf.damping_ratios".into(), "give at least one damping ratio".into());
            }
            for (i, z) in f.damping_ratios.iter().enumerate() {
                if !z.is_finite() || *z <= 0.0 || *z >= 1.0 {
                    return bad(format!("frf.damping_ratios[{i}]"), format!("must be in (0, 1), got {z}"));
                }
            }
            if let Some((i, v)) = f.frequencies_hz.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
                return bad(format!("frf.frequency_hz[{i}]"), format!("must be finite and >= 0, got {v}"));
            }
        }
        Ok(ModalJob { bar, modes, shape_points, evaluate_from_tip_m, frf })
    }

    pub fn bar(&self) -> &BoringBar {
        &self.bar
    }

    pub fn modes(&self) -> usize {
        self.modes
    }

    pub fn shape_points(&self) -> usize {
        self.shape_points
    }

    pub fn evaluate_from_tip_m(&self) -> &[f64] {
        &self.evaluate_from_tip_m
    }

    pub fn frf(&self) -> Option<&FrfRequest> {
        self.frf.as_ref()
    }
}

/// One mode in the output.
#[derive(Debug, Clone)]
pub struct ModeOutput {
    pub number: usize,
    pub frequency_hz: f64,
    pub omega_rad_s: f64,
    pub tip_phi: f64,
    pub tip_modal_stiffness_n_m: f64,
    pub tip_modal_mass_kg: f64,
    pub shape_z_m: Vec<f64>,
    pub shape_phi: Vec<f64>,
    /// Φ at `evaluate_from_tip_m`, same order.
    pub phi_at_points: Vec<f64>,
}

/// The modal job's result.
#[derive(Debug, Clone)]
pub struct ModalOutput {
    pub total_length_m: f64,
    pub clamp_length_m: f64,
    pub mass_kg: f64,
    pub static_tip_stiffness_n_m: f64,
    pub modes: Vec<ModeOutput>,
    pub evaluate_from_tip_m: Vec<f64>,
    pub frf: Option<(FrfRequest, Vec<Complex<f64>>)>,
    pub diagnostics: SolverDiagnostics,
}

/// Run a modal job.
pub fn run(job: &ModalJob) -> Result<ModalOutput, BeamError> {
    let model = job.bar.beam_model()?;
    let sol = ModalSolution::solve(&model, job.modes)?;
    let tip = job.bar.tip_z_m();
    let mut modes = Vec::with_capacity(job.modes);
    for (k, m) in sol.modes().iter().enumerate() {
        let (z, phi) = sol.shape_grid(k, job.shape_points)?;
        let at = job.evaluate_from_tip_m.iter().map(|d| sol.phi(k, tip - d)).collect::<Result<Vec<_>, _>>()?;
        modes.push(ModeOutput {
            number: m.number,
            frequency_hz: m.frequency_hz,
            omega_rad_s: m.omega_rad_s,
            tip_phi: m.tip_phi,
            tip_modal_stiffness_n_m: m.tip_modal_stiffness_n_m(),
            tip_modal_mass_kg: m.tip_modal_mass_kg(),
            shape_z_m: z,
            shape_phi: phi,
            phi_at_points: at,
        });
    }
    let frf = match &job.frf {
        None => None,
        Some(req) => {
            for (field, d) in
                [("frf.output_from_tip_m", req.output_from_tip_m), ("frf.input_from_tip_m", req.input_from_tip_m)]
            {
                if !d.is_finite() || d < 0.0 || d > tip {
                    return Err(BeamError::invalid(
                        field,
                        format!("{d} m is not on the bar (0 … {tip} m from the tip)"),
                    ));
                }
            }
            let h = req
                .frequencies_hz
                .iter()
                .map(|f| {
                    sol.receptance(
                        tip - req.output_from_tip_m,
                        tip - req.input_from_tip_m,
                        2.0 * std::f64::consts::PI * f,
                        &req.damping_ratios,
                    )
                })
                .collect::<Result<Vec<_>, _>>()?;
            Some((req.clone(), h))
        }
    };
    Ok(ModalOutput {
        total_length_m: tip,
        clamp_length_m: job.bar.clamp_length_m(),
        mass_kg: model.mass_kg(),
        static_tip_stiffness_n_m: sol.static_tip_stiffness_n_m()?,
        modes,
        evaluate_from_tip_m: job.evaluate_from_tip_m.clone(),
        frf,
        diagnostics: *sol.diagnostics(),
    })
}
