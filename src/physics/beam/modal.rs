//! Natural frequencies, mass-normalised mode shapes, static stiffness and receptance FRFs from the exact
//! dynamic-stiffness model.
//!
//! Two exact paths:
//! * Euler–Bernoulli models in the fast path's verified class ([`super::fast::in_verified_class`]: free ends held by
//!   foundations of 1e8 … 2e11 N/m² and springs, no stretch under 2 mm, no mode within 1e-6 of a clamp's
//!   ω² = k/ρA — the thesis's bar and what reconciliation fits):
//!   [`super::fast`] — one closed-form member per uniform stretch ([`super::member`]), the Wittrick–Williams count
//!   with an analytic J0, per mode a few counts to isolate the root and Brent's method on det K inside the isolating
//!   bracket, exact shapes from the small nodal system. Identical to the general path to 1e-9 in frequency
//!   (`tests/integration/modal_fast.rs`, 1 000 seeded random bars) and far cheaper.
//! * Everything else (Timoshenko, rigid clamps, softer or stiffer foundations, millimetre stretches, any numerical failure
//!   of the fast path): the general path below on [`super::dsm`]'s short matrix-exponential pieces, unchanged, the
//!   reference ([`ModalSolution::solve_general`]).
//!
//! Root search (both paths, [`super::roots`]): bisection on the Wittrick–Williams count (as LAPACK's `dstebz` does on
//! a Sturm count) until a bracket holds the k-th mode alone, then Brent's method on det K inside it. Each count is
//! exact, so the k-th mode is the unique ω where the count steps from k−1 to k: no mode can be missed or found twice,
//! however close two modes are or wherever they sit relative to ω² = k/(ρA); two modes closer than the tolerance
//! are resolved by the count alone.
//!
//! Mode shapes: inverse iteration on K(ω_k) gives the nodal vector; inside each piece (member) the exact field follows
//! from its end values, so Φ(z) is exact at any z (the impact-damper solver needs it at ball centres).
//! Normalisation (thesis Eq. 29, generalised): ∫ρA Φ² dz + ∫ρI Θ² dz + Σ m Φ(z_m)² + Σ J Θ(z_m)² = 1, with Θ the
//! section rotation (the ρI and J terms vanish for the thesis's Euler–Bernoulli bar). Sign convention: Φ(tip) > 0.

use nalgebra::{Complex, Vector4};

use super::BeamError;
use super::dsm::{Mesh, PieceFieldMap, piece_field};
use super::fast::{self, FastMesh, FastMode};
use super::model::{Attachment, BeamModel, BeamTheory};
use super::roots;

/// Largest number of modes one solve returns (the 1–10, with room for reconcile's internal use).
pub const MAX_MODES: usize = 20;

/// One natural mode.
#[derive(Debug, Clone)]
pub struct Mode {
    /// 1-based mode number in ascending frequency.
    pub number: usize,
    /// Circular natural frequency ω [rad/s].
    pub omega_rad_s: f64,
    /// Natural frequency f = ω/2π [Hz].
    pub frequency_hz: f64,
    /// Mass-normalised deflection at the tip Φ(L) [1/√kg].
    pub tip_phi: f64,
    /// Nodal [w, θ] of the mass-normalised mode, all DOFs (fixed DOFs zero).
    nodal: Vec<f64>,
}

impl Mode {
    /// Modal stiffness seen at the tip, k = ω²/Φ(L)² [N/m] (the SDOF that reproduces this mode's tip receptance).
    pub fn tip_modal_stiffness_n_m(&self) -> f64 {
        self.omega_rad_s.powi(2) / self.tip_phi.powi(2)
    }
    /// Modal mass seen at the tip, m = 1/Φ(L)² [kg].
    pub fn tip_modal_mass_kg(&self) -> f64 {
        1.0 / self.tip_phi.powi(2)
    }
}

/// Diagnostics of the root search, reported with every result.
#[derive(Debug, Clone, Copy)]
pub struct SolverDiagnostics {
    /// Number of exact pieces in the mesh (closed-form members on the Euler–Bernoulli fast path).
    pub pieces: usize,
    /// Number of Wittrick–Williams counts evaluated.
    pub count_evaluations: usize,
    /// Relative bracket width at convergence.
    pub relative_tolerance: f64,
    /// Largest relative residual ‖K(ω)φ‖/(‖K‖‖φ‖) of the mode vectors.
    pub max_shape_residual: f64,
    /// Largest deviation of the modal mass from 1 after normalisation (quadrature check).
    pub max_normalisation_error: f64,
}

/// The modal solution of one beam.
#[derive(Debug, Clone)]
pub struct ModalSolution {
    model: BeamModel,
    shapes: Shapes,
    modes: Vec<Mode>,
    diagnostics: SolverDiagnostics,
}

/// What Φ(z) is evaluated from: the general path's pieces and nodal vectors, or the fast path's members with each
/// mode's exact member fields.
#[derive(Debug, Clone)]
enum Shapes {
    General(Mesh),
    Fast(FastMesh, Vec<FastMode>),
}

/// Gauss–Legendre 8-point nodes/weights on [0, 1].
const GL8: [(f64, f64); 8] = {
    const X: [f64; 4] =
        [0.183_434_642_495_649_8, 0.525_532_409_916_329, 0.796_666_477_413_626_7, 0.960_289_856_497_536_3];
    const W: [f64; 4] =
        [0.362_683_783_378_362, 0.313_706_645_877_887_3, 0.222_381_034_453_374_5, 0.101_228_536_290_376_3];
    [
        ((1.0 - X[3]) / 2.0, W[3] / 2.0),
        ((1.0 - X[2]) / 2.0, W[2] / 2.0),
        ((1.0 - X[1]) / 2.0, W[1] / 2.0),
        ((1.0 - X[0]) / 2.0, W[0] / 2.0),
        ((1.0 + X[0]) / 2.0, W[0] / 2.0),
        ((1.0 + X[1]) / 2.0, W[1] / 2.0),
        ((1.0 + X[2]) / 2.0, W[2] / 2.0),
        ((1.0 + X[3]) / 2.0, W[3] / 2.0),
    ]
};

impl ModalSolution {
    /// Solve for the lowest `n_modes` modes (1 ≤ n ≤ [`MAX_MODES`]): the fast path for Euler–Bernoulli models in
    /// its verified class, the general path otherwise.
    pub fn solve(model: &BeamModel, n_modes: usize) -> Result<Self, BeamError> {
        check_mode_count(n_modes)?;
        if Self::uses_fast_path(model) {
            match Self::solve_fast(model, n_modes, fast::MAX_MEMBER_WAVE) {
                // a numerical failure of the fast path is retried on the general one, which is never worse
                Err(BeamError::Numerical { .. }) => {}
                // a mode on a clamp's ω² = k/ρA leaves the verified class (see `fast::near_a_branch`)
                Ok(s) if s.modes.iter().any(|m| fast::near_a_branch(model, m.omega_rad_s)) => {}
                other => return other,
            }
        }
        Self::solve_general(model, n_modes)
    }

    /// Whether [`Self::solve`] takes the fast path for `model` (for the cross-check tests).
    #[doc(hidden)]
    pub fn uses_fast_path(model: &BeamModel) -> bool {
        fast::in_verified_class(model)
    }

    /// Whether a solution came from the fast path (for the cross-check tests).
    #[doc(hidden)]
    pub fn is_fast(&self) -> bool {
        matches!(self.shapes, Shapes::Fast(..))
    }

    /// The fast Euler–Bernoulli path, forced, with members bounded by λl ≤ `max_member_wave` (production: 4.0).
    /// Exposed for the cross-check tests, which also run it with one member per span to exercise the analytic J0.
    #[doc(hidden)]
    pub fn solve_fast(model: &BeamModel, n_modes: usize, max_member_wave: f64) -> Result<Self, BeamError> {
        check_mode_count(n_modes)?;
        if model.theory() != BeamTheory::EulerBernoulli {
            return Err(BeamError::invalid("theory", "the fast path is for Euler–Bernoulli beams".into()));
        }
        let f = fast::solve(model, n_modes, max_member_wave)?;
        let modes = f
            .modes
            .iter()
            .enumerate()
            .map(|(j, m)| Mode {
                number: j + 1,
                omega_rad_s: m.omega_rad_s,
                frequency_hz: m.omega_rad_s / (2.0 * std::f64::consts::PI),
                tip_phi: m.nodal[m.nodal.len() - 2],
                nodal: Vec::new(),
            })
            .collect();
        let diagnostics = SolverDiagnostics {
            pieces: f.mesh.members.len(),
            count_evaluations: f.count_evaluations,
            relative_tolerance: f.relative_tolerance,
            max_shape_residual: f.max_shape_residual,
            max_normalisation_error: f.max_normalisation_error,
        };
        Ok(ModalSolution { model: model.clone(), shapes: Shapes::Fast(f.mesh, f.modes), modes, diagnostics })
    }

    /// The general path (matrix-exponential pieces, count isolation + Brent) for any theory: the reference the fast
    /// path is tested against.
    #[doc(hidden)]
    pub fn solve_general(model: &BeamModel, n_modes: usize) -> Result<Self, BeamError> {
        check_mode_count(n_modes)?;
        let mut evaluations = 0usize;
        // The structure must be held: K(0) positive definite. (A free–free bar without foundation has rigid-body
        // modes at 0 Hz, which this model does not represent.)
        {
            let mesh0 = Mesh::new(model, 1.0);
            let f = mesh0.assemble(0.0)?.ldlt_in_place();
            if f.negative > 0 || f.min_relative_pivot < 1e-11 {
                return Err(BeamError::NotSupported);
            }
        }
        // Upper bracket: grow until the count covers n_modes.
        let ei = model.material().youngs_modulus_pa * model.spans()[0].section.second_moment_m4;
        let rho_a = model.material().density_kg_m3 * model.spans()[0].section.area_m2;
        let k_max = model.spans().iter().map(|s| s.foundation_n_m2).fold(0.0, f64::max);
        let len = model.length_m();
        let beta = (n_modes as f64 + 0.5) * std::f64::consts::PI / len;
        let mut omega_hi = 2.0 * (beta * beta * (ei / rho_a).sqrt() + (k_max / rho_a).sqrt());
        let mut mesh = Mesh::new(model, omega_hi);
        let mut grow = 0;
        loop {
            evaluations += 1;
            if mesh.count_below(omega_hi)? >= n_modes {
                break;
            }
            grow += 1;
            if grow > 60 {
                return Err(BeamError::Numerical {
                    what: "no upper bracket for the requested modes",
                    omega_rad_s: omega_hi,
                });
            }
            omega_hi *= 2.0;
            mesh = Mesh::new(model, omega_hi);
        }
        // Tighten the top before the search: the mesh's pieces are sized for its top frequency, and the first guess
        // adds twice the clamp's branch frequency √(k/ρA) (64 kHz for the thesis bar, whose two lowest modes are
        // below 5 kHz), so a bracket a few bisections lower gives a mesh with a third of the pieces (Timoshenko: the
        // shear-wave limit scales with ω too). The count is exact on any valid mesh, so nothing can be lost.
        let mut below = 0.0_f64;
        for _ in 0..8 {
            let mid = if below == 0.0 { 0.25 * omega_hi } else { (below * omega_hi).sqrt() };
            if below > 0.0 && omega_hi < 2.0 * below {
                break;
            }
            evaluations += 1;
            if mesh.count_below(mid)? >= n_modes {
                omega_hi = mid;
            } else {
                below = mid;
            }
        }
        if omega_hi < mesh.omega_max {
            mesh = Mesh::new(model, omega_hi);
        }
        // Per mode: count bisection until the bracket isolates it, then Brent on det K (super::roots).
        let zero = mesh.count(0.0)?;
        let top = mesh.count(omega_hi)?;
        evaluations += 2;
        let omegas = roots::lowest_modes(n_modes, zero, omega_hi, top, &mut evaluations, |omega| mesh.count(omega))?;
        let mut modes = Vec::with_capacity(n_modes);
        let mut max_residual: f64 = 0.0;
        let mut max_norm_err: f64 = 0.0;
        for (j, &omega) in omegas.iter().enumerate() {
            let (nodal, residual) = null_vector(&mesh, omega)?;
            max_residual = max_residual.max(residual);
            let mut mode = Mode {
                number: j + 1,
                omega_rad_s: omega,
                frequency_hz: omega / (2.0 * std::f64::consts::PI),
                tip_phi: 0.0,
                nodal,
            };
            let m = generalised_mass(model, &mesh, &mode)?;
            let tip = mode.nodal[mode.nodal.len() - 2];
            let sign = if tip < 0.0 { -1.0 } else { 1.0 };
            let scale = sign / m.sqrt();
            for v in mode.nodal.iter_mut() {
                *v *= scale;
            }
            let m_check = generalised_mass(model, &mesh, &mode)?;
            max_norm_err = max_norm_err.max((m_check - 1.0).abs());
            mode.tip_phi = mode.nodal[mode.nodal.len() - 2];
            modes.push(mode);
        }
        let diagnostics = SolverDiagnostics {
            pieces: mesh.pieces.len(),
            count_evaluations: evaluations,
            relative_tolerance: roots::REL_TOL,
            max_shape_residual: max_residual,
            max_normalisation_error: max_norm_err,
        };
        Ok(ModalSolution { model: model.clone(), shapes: Shapes::General(mesh), modes, diagnostics })
    }

    pub fn model(&self) -> &BeamModel {
        &self.model
    }
    pub fn modes(&self) -> &[Mode] {
        &self.modes
    }
    pub fn diagnostics(&self) -> &SolverDiagnostics {
        &self.diagnostics
    }

    /// Field [Φ, Θ, M, V] of mode `index` (0-based) at z.
    pub fn field(&self, index: usize, z_m: f64) -> Result<Vector4<f64>, BeamError> {
        let mode = self.modes.get(index).ok_or_else(|| BeamError::invalid("mode", format!("no mode {index}")))?;
        let len = self.model.length_m();
        if !z_m.is_finite() || z_m < -1e-12 * len || z_m > len * (1.0 + 1e-12) {
            return Err(BeamError::invalid("z_m", format!("{z_m} m lies outside the bar [0, {len}] m")));
        }
        let z = z_m.clamp(0.0, len);
        match &self.shapes {
            Shapes::General(mesh) => field_of(mesh, mode, z),
            Shapes::Fast(mesh, modes) => Ok(fast::field(mesh, &modes[index], z)),
        }
    }

    /// Mass-normalised deflection Φ_k(z) [1/√kg] of mode `index` (0-based).
    pub fn phi(&self, index: usize, z_m: f64) -> Result<f64, BeamError> {
        Ok(self.field(index, z_m)?[0])
    }

    /// Φ_k sampled on `n` equally spaced points from z = 0 to the tip.
    pub fn shape_grid(&self, index: usize, n: usize) -> Result<(Vec<f64>, Vec<f64>), BeamError> {
        let n = n.max(2);
        let len = self.model.length_m();
        let z: Vec<f64> = (0..n).map(|i| len * i as f64 / (n - 1) as f64).collect();
        let phi = z.iter().map(|&z| self.phi(index, z)).collect::<Result<Vec<_>, _>>()?;
        Ok((z, phi))
    }

    /// Receptance H(z_out, z_in, ω) [m/N] by modal superposition over the solved modes, with viscous modal damping
    /// ratios ζ_k (one per mode; the last value repeats if fewer are given).
    pub fn receptance(
        &self,
        z_out_m: f64,
        z_in_m: f64,
        omega_rad_s: f64,
        damping_ratios: &[f64],
    ) -> Result<Complex<f64>, BeamError> {
        if damping_ratios.is_empty() {
            return Err(BeamError::invalid("modal_damping", "at least one damping ratio is needed".into()));
        }
        let mut h = Complex::new(0.0, 0.0);
        for (k, mode) in self.modes.iter().enumerate() {
            let zeta = damping_ratios[k.min(damping_ratios.len() - 1)];
            let w = mode.omega_rad_s;
            let num = self.phi(k, z_out_m)? * self.phi(k, z_in_m)?;
            h += num / Complex::new(w * w - omega_rad_s * omega_rad_s, 2.0 * zeta * w * omega_rad_s);
        }
        Ok(h)
    }

    /// Exact static tip stiffness [N/m]: unit tip load on the exact model at ω = 0 (includes all modes).
    pub fn static_tip_stiffness_n_m(&self) -> Result<f64, BeamError> {
        static_tip_stiffness(&self.model)
    }
}

fn check_mode_count(n_modes: usize) -> Result<(), BeamError> {
    if n_modes == 0 || n_modes > MAX_MODES {
        return Err(BeamError::invalid("modes", format!("must be between 1 and {MAX_MODES}, got {n_modes}")));
    }
    Ok(())
}

/// Exact static tip stiffness [N/m] of a held beam.
pub fn static_tip_stiffness(model: &BeamModel) -> Result<f64, BeamError> {
    let mesh = Mesh::new(model, 1.0);
    let f = mesh.assemble(0.0)?.ldlt_in_place();
    if f.negative > 0 || f.min_relative_pivot < 1e-11 {
        return Err(BeamError::NotSupported);
    }
    let tip_dof = 2 * (mesh.nodes_z_m.len() - 1);
    let Some(a) = mesh.active[tip_dof] else {
        return Err(BeamError::invalid("tip_end", "the tip is held; its static stiffness is infinite".into()));
    };
    let mut b = vec![0.0; mesh.n_active];
    b[a] = 1.0;
    let x = f.solve(&b);
    Ok(1.0 / x[a])
}

fn field_of(mesh: &Mesh, mode: &Mode, z_m: f64) -> Result<Vector4<f64>, BeamError> {
    // piece containing z (last piece for the tip)
    let idx = match mesh.pieces.iter().position(|p| z_m < p.z0_m + p.length_m) {
        Some(i) => i,
        None => mesh.pieces.len() - 1,
    };
    let p = mesh.pieces[idx];
    let g = 2 * p.node;
    let d = Vector4::new(mode.nodal[g], mode.nodal[g + 1], mode.nodal[g + 2], mode.nodal[g + 3]);
    piece_field(&mesh.props[p.span], mode.omega_rad_s, p.length_m, &d, (z_m - p.z0_m).clamp(0.0, p.length_m))
}

/// ∫ρAΦ² + ∫ρIΘ² + Σ mΦ² + Σ JΘ² by 8-point Gauss–Legendre on every exact piece.
fn generalised_mass(model: &BeamModel, mesh: &Mesh, mode: &Mode) -> Result<f64, BeamError> {
    let mut total = 0.0;
    // one field map per (span, piece length) at this ω: the pieces of a span share them
    let mut maps: Vec<(usize, f64, PieceFieldMap)> = Vec::new();
    for p in &mesh.pieces {
        let props = &mesh.props[p.span];
        let g = 2 * p.node;
        let d = Vector4::new(mode.nodal[g], mode.nodal[g + 1], mode.nodal[g + 2], mode.nodal[g + 3]);
        let at = match maps.iter().position(|(s, l, _)| *s == p.span && *l == p.length_m) {
            Some(i) => i,
            None => {
                let xs: Vec<f64> = GL8.iter().map(|(x, _)| x * p.length_m).collect();
                maps.push((p.span, p.length_m, PieceFieldMap::new(props, mode.omega_rad_s, p.length_m, &xs)?));
                maps.len() - 1
            }
        };
        let map = &maps[at].2;
        for (i, (_, w)) in GL8.iter().enumerate() {
            let y = map.field(&d, i);
            total += w * p.length_m * (props.rho_a * y[0] * y[0] + props.rho_i * y[1] * y[1]);
        }
    }
    for &(node, att) in &mesh.node_attachments {
        if let Attachment::PointMass { mass_kg, rotary_inertia_kg_m2, .. } = att {
            let (w, t) = (mode.nodal[2 * node], mode.nodal[2 * node + 1]);
            total += mass_kg * w * w + rotary_inertia_kg_m2 * t * t;
        }
    }
    let _ = model;
    if !(total.is_finite() && total > 0.0) {
        return Err(BeamError::Numerical { what: "modal mass is not positive", omega_rad_s: mode.omega_rad_s });
    }
    Ok(total)
}

/// Null vector of K(ω) by inverse iteration (banded LDLᵀ, dense LU fallback), with its relative residual.
fn null_vector(mesh: &Mesh, omega: f64) -> Result<(Vec<f64>, f64), BeamError> {
    let k_exact = mesh.assemble(omega)?;
    let n = k_exact.n();
    let k_norm = (0..n).map(|i| (0..n).map(|j| k_exact.get(i, j).abs()).sum::<f64>()).fold(0.0, f64::max);
    // Shift slightly so the factorisation is regular but the mode still dominates by ~1e8.
    let shifted = mesh.assemble(omega * (1.0 + 1e-10))?;
    let f = shifted.clone().ldlt_in_place();
    let mut x: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * ((i * 7919) % 13) as f64).collect();
    for _ in 0..3 {
        x = f.solve(&x);
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !norm.is_finite() || norm == 0.0 {
            break;
        }
        x.iter_mut().for_each(|v| *v /= norm);
    }
    let residual = |x: &[f64]| -> f64 {
        let mut r2 = 0.0;
        for i in 0..n {
            let lo = i.saturating_sub(3);
            let hi = (i + 4).min(n);
            let ri: f64 = (lo..hi).map(|j| k_exact.get(i, j) * x[j]).sum();
            r2 += ri * ri;
        }
        let xn = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        r2.sqrt() / (k_norm * xn)
    };
    let mut res = residual(&x);
    if !res.is_finite() || res > 1e-9 {
        // dense LU with partial pivoting: slower, but immune to pivot growth
        let dense = nalgebra::DMatrix::from_fn(n, n, |i, j| shifted.get(i, j));
        let lu = dense.lu();
        let mut v = nalgebra::DVector::from_fn(n, |i, _| 1.0 + 0.1 * ((i * 7919) % 13) as f64);
        for _ in 0..3 {
            v = lu.solve(&v).ok_or(BeamError::Numerical { what: "mode vector solve failed", omega_rad_s: omega })?;
            let nv = v.norm();
            v /= nv;
        }
        x = v.iter().copied().collect();
        res = residual(&x);
    }
    if !res.is_finite() || res > 1e-6 {
        return Err(BeamError::Numerical { what: "mode vector residual too large", omega_rad_s: omega });
    }
    Ok((mesh.expand(&x), res))
}
