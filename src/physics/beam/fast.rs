//! The fast exact modal path for Euler–Bernoulli beams: closed-form members, Wittrick–Williams count with an
//! analytic J0, count-bracketed Brent iteration, exact shapes.
//!
//! Why: reconciliation calls the modal solve thousands of times. The general path ([`super::dsm`]) pays for a matrix
//! exponential per piece and for ~47 bisection counts per mode. Here:
//!
//! * **Members.** Each uniform stretch between span boundaries and attachments is one member (a few when long in
//!   wave terms) whose exact 4×4 dynamic stiffness is a closed form ([`super::member`]) on both sides of
//!   ω² = k/ρA. Conditioning bound: on the oscillating branch a member is split so that λl ≤ [`MAX_MEMBER_WAVE`] = 4
//!   at the highest frequency searched. The scaled closed forms would not overflow at any length; the bound is for
//!   the member *poles*: below the first clamped–clamped root λl = 4.730 a member has no resonance inside the
//!   searched band, so its entries stay within ~10× their static values (1 − cos cosh ≥ 18.8 at λl = 4), the
//!   assembled K has no near-singular member block, and the interior field is always recovered from a regular 4×4
//!   system. On the decaying branch nothing grows (the far-end coupling is e^{−βl}), so stiff clamps (k to 1e15)
//!   need no split at all.
//! * **Count.** J(ω) = J0 + s{K(ω)}, J0 the members' clamped–clamped frequencies below ω counted in closed form
//!   (zero whenever the bound holds; the count stays exact for any member length, which the tests exercise with
//!   one member per span), s{K} the negative pivots of the banded LDLᵀ. Exact counts, not sign scans: a mode can be
//!   neither missed nor duplicated.
//! * **Roots.** Per mode, bisection on the count only until the bracket holds exactly that mode and no member pole
//!   (typically one or two counts for all modes together), then Brent's method in ω² on det K (as ln|det| plus the
//!   pivot sign): det K is analytic in such a bracket with one simple zero, and its sign is the count's parity, so
//!   every iterate keeps the bracket honest. Converges to the general path's relative tolerance in ~8 evaluations.
//! * **Shapes.** Inverse iteration on the small K(ω_k) gives the nodal vector; inside each member the exact field
//!   follows from its end values; the modal mass is the exact energy identity Σ dᵀ(−∂K/∂ω²)d plus the point
//!   masses (no quadrature).

use nalgebra::Vector4;

use super::BeamError;
use super::dsm::{Banded, PieceProps};
use super::member::{MemberField, Regime, mass_matrix};
use super::model::{Attachment, BeamModel, BeamTheory, EndSupport};
use super::roots::{self, Count};

/// Largest λl of a member on the oscillating branch at the mesh frequency (see the module docs).
pub(crate) const MAX_MEMBER_WAVE: f64 = 4.0;

/// Winkler moduli [N/m²] of the class the fast path serves in production (see [`in_verified_class`]); a span
/// without foundation (k = 0) is always in it.
pub(crate) const VERIFIED_FOUNDATION: std::ops::RangeInclusive<f64> = 1.0e8..=1.0e15;
/// Above this modulus [N/m²] the *general* path loses accuracy (1e-9 … 5.9e-6 in frequency against a 40-digit
/// transfer-matrix reference, where the fast path stays within ~1e-14): `tests/integration/modal_fast.rs` compares the two there
/// at the general path's own accuracy instead of 1e-9.
pub const GENERAL_PATH_STIFF_LIMIT: f64 = 2.0e11;
/// Shortest stretch [m] between span boundaries, attachments and ends in that class.
pub(crate) const VERIFIED_MIN_STRETCH_M: f64 = 2.0e-3;

/// Whether `model` lies in the class where the fast path is verified to reproduce the general path (1e-9 in
/// frequency, 1e-7 in shape; `tests/integration/modal_fast.rs`): both ends free (the bar held by its foundations and springs,
/// as every Winkler-clamped boring bar is), every foundation in [`VERIFIED_FOUNDATION`] or zero, every stretch ≥
/// [`VERIFIED_MIN_STRETCH_M`]. Production sends everything else to the general path.
///
/// Why the class is not wider: outside it the two exact paths differ by 1e-9 … 1e-7 because of f64 conditioning,
/// not because either formula is wrong. A soft clamp (k ~ 1e6) makes the first mode a near-rigid rocking whose
/// stiffness is ~1e-10 of the member stiffnesses; stiff foundations put stiffnesses ~k·l and EI/l³ of short stiff pieces next
/// to a mode's dynamic stiffness; a stretch of a millimetre does the same through EI/l³; a rigid clamp (clamped or
/// pinned back end) left the general path ~1e-9 off on the low modes. A 40-digit transfer-matrix reference showed
/// the fast path as the more accurate one in nearly all of those cases. Stiff foundations (up to the 1e15 N/m² the
/// input accepts) are served by the fast path on that evidence — a reconciliation scans clamp moduli far above
/// 2e11, where the general path would cost 100× and be the less accurate one; the other classes stay on the
/// general path.
pub(crate) fn in_verified_class(model: &BeamModel) -> bool {
    model.theory() == BeamTheory::EulerBernoulli && stretches_in_class(model)
}

/// Relative distance from a foundation span's branch frequency √(k/ρA) below which a solved mode leaves the verified
/// class: there the clamp member is almost static and the two paths' shapes were seen to differ by ~1e-7.
pub(crate) const BRANCH_EXCLUSION: f64 = 1e-6;

/// Whether a solved frequency sits within [`BRANCH_EXCLUSION`] of a foundation span's ω² = k/ρA.
pub(crate) fn near_a_branch(model: &BeamModel, omega: f64) -> bool {
    model.spans().iter().filter(|s| s.foundation_n_m2 > 0.0).any(|s| {
        let p = PieceProps::of(model, s);
        ((p.k / p.rho_a).sqrt() / omega - 1.0).abs() < BRANCH_EXCLUSION
    })
}

fn stretches_in_class(model: &BeamModel) -> bool {
    if model.back_end() != EndSupport::Free || model.tip_end() != EndSupport::Free {
        return false;
    }
    if model.spans().iter().any(|s| s.foundation_n_m2 != 0.0 && !VERIFIED_FOUNDATION.contains(&s.foundation_n_m2)) {
        return false;
    }
    let len = model.length_m();
    let mut cuts = vec![0.0, len];
    let mut z = 0.0;
    for s in model.spans() {
        z += s.length_m;
        cuts.push(z.min(len));
    }
    cuts.extend(model.attachments().iter().map(|a| a.z_m().clamp(0.0, len)));
    cuts.sort_by(f64::total_cmp);
    // coincident cuts (an attachment on a span boundary) are one node, not a short stretch
    cuts.windows(2).map(|w| w[1] - w[0]).filter(|&d| d > 1e-12 * len).all(|d| d >= VERIFIED_MIN_STRETCH_M)
}

/// One member of the mesh.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Member {
    pub span: usize,
    pub z0_m: f64,
    pub length_m: f64,
    /// index of the left node; the right node is `node + 1`
    pub node: usize,
}

/// Nodes and members for frequencies up to `omega_max`.
#[derive(Debug, Clone)]
pub(crate) struct FastMesh {
    pub members: Vec<Member>,
    props: Vec<PieceProps>,
    node_attachments: Vec<(usize, Attachment)>,
    active: Vec<Option<usize>>,
    n_active: usize,
}

impl FastMesh {
    /// Members split at span boundaries and attachments, and on the oscillating branch so that λl ≤ `max_wave`
    /// for every ω ≤ `omega_max`.
    pub fn new(model: &BeamModel, omega_max: f64, max_wave: f64) -> Self {
        let length = model.length_m();
        let tol = 1e-12 * length;
        let cuts: Vec<f64> = model.attachments().iter().map(|a| a.z_m().clamp(0.0, length)).collect();
        let props: Vec<PieceProps> = model.spans().iter().map(|s| PieceProps::of(model, s)).collect();
        let mut nodes = vec![0.0];
        let mut members = Vec::new();
        let mut z0 = 0.0;
        for (si, span) in model.spans().iter().enumerate() {
            let z1 = z0 + span.length_m;
            let mut bps: Vec<f64> = cuts.iter().copied().filter(|&c| c > z0 + tol && c < z1 - tol).collect();
            bps.sort_by(f64::total_cmp);
            bps.dedup_by(|a, b| (*a - *b).abs() <= tol);
            let p = &props[si];
            let lambda = ((p.rho_a * omega_max * omega_max - p.k).max(0.0) / p.ei).sqrt().sqrt();
            let mut a = z0;
            for b in bps.into_iter().chain(std::iter::once(z1)) {
                let n = ((b - a) * lambda / max_wave).ceil().max(1.0) as usize;
                let l = (b - a) / n as f64;
                for i in 0..n {
                    members.push(Member { span: si, z0_m: a + i as f64 * l, length_m: l, node: nodes.len() - 1 });
                    nodes.push(if i + 1 == n { b } else { a + (i + 1) as f64 * l });
                }
                a = b;
            }
            z0 = z1;
        }
        let node_attachments = model
            .attachments()
            .iter()
            .map(|att| {
                let z = att.z_m();
                let node = nodes
                    .iter()
                    .enumerate()
                    .min_by(|x, y| (x.1 - z).abs().total_cmp(&(y.1 - z).abs()))
                    .map_or(0, |(i, _)| i);
                (node, *att)
            })
            .collect();
        let n_nodes = nodes.len();
        let mut fixed = vec![false; 2 * n_nodes];
        for (node, support) in [(0, model.back_end()), (n_nodes - 1, model.tip_end())] {
            match support {
                EndSupport::Free => {}
                EndSupport::Pinned => fixed[2 * node] = true,
                EndSupport::Clamped => {
                    fixed[2 * node] = true;
                    fixed[2 * node + 1] = true;
                }
            }
        }
        let mut active = vec![None; 2 * n_nodes];
        let mut n_active = 0;
        for (g, f) in fixed.iter().enumerate() {
            if !f {
                active[g] = Some(n_active);
                n_active += 1;
            }
        }
        FastMesh { members, props, node_attachments, active, n_active }
    }

    /// z = (ρAω² − k) l⁴ / EI of a member.
    fn member_z(&self, m: &Member, omega: f64) -> f64 {
        let p = &self.props[m.span];
        (p.rho_a * omega * omega - p.k) * m.length_m.powi(4) / p.ei
    }

    /// K(ω) over the active DOFs and the members' J0.
    fn assemble(&self, omega: f64) -> Result<(Banded, usize), BeamError> {
        let mut k = Banded::zeros(self.n_active);
        let mut j0 = 0;
        // members of one stretch share span and length: reuse the last matrix
        let mut last: Option<(usize, f64, nalgebra::Matrix4<f64>, usize)> = None;
        for m in &self.members {
            let (ke, mj0) = match last {
                Some((s, l, ke, mj0)) if s == m.span && l == m.length_m => (ke, mj0),
                _ => {
                    let (c, mj0) = Regime::of(self.member_z(m, omega)).stiffness();
                    let ke = c.physical(self.props[m.span].ei, m.length_m);
                    if !ke.iter().all(|v| v.is_finite()) {
                        return Err(BeamError::Numerical {
                            what: "member stiffness is not finite",
                            omega_rad_s: omega,
                        });
                    }
                    last = Some((m.span, m.length_m, ke, mj0));
                    (ke, mj0)
                }
            };
            j0 += mj0;
            let g0 = 2 * m.node;
            for i in 0..4 {
                let Some(ai) = self.active[g0 + i] else { continue };
                for j in 0..=i {
                    if let Some(aj) = self.active[g0 + j] {
                        k.add(ai, aj, ke[(i, j)]);
                    }
                }
            }
        }
        let w2 = omega * omega;
        for &(node, att) in &self.node_attachments {
            let (dw, dt) = match att {
                Attachment::PointMass { mass_kg, rotary_inertia_kg_m2, .. } => {
                    (-w2 * mass_kg, -w2 * rotary_inertia_kg_m2)
                }
                Attachment::TranslationalSpring { stiffness_n_m, .. } => (stiffness_n_m, 0.0),
                Attachment::RotationalSpring { stiffness_n_m_rad, .. } => (0.0, stiffness_n_m_rad),
            };
            if let Some(a) = self.active[2 * node] {
                k.add(a, a, dw);
            }
            if let Some(a) = self.active[2 * node + 1] {
                k.add(a, a, dt);
            }
        }
        Ok((k, j0))
    }

    /// The Wittrick–Williams count at ω with the factorisation's determinant.
    pub fn count(&self, omega: f64) -> Result<Count, BeamError> {
        let (k, j0) = self.assemble(omega)?;
        let f = k.ldlt_in_place();
        Ok(Count {
            count: j0 + f.negative,
            j0,
            negative: f.negative,
            log_abs_det: f.log_abs_det(),
            min_relative_pivot: f.min_relative_pivot,
        })
    }

    pub fn expand(&self, x: &[f64]) -> Vec<f64> {
        self.active.iter().map(|a| a.map_or(0.0, |i| x[i])).collect()
    }

    /// The member containing z (points on a boundary belong to the later member, the tip to the last).
    fn member_at(&self, z_m: f64) -> usize {
        self.members.partition_point(|m| z_m >= m.z0_m + m.length_m).min(self.members.len() - 1)
    }
}

/// One solved mode of the fast path (mass-normalised, Φ(tip) ≥ 0).
#[derive(Debug, Clone)]
pub(crate) struct FastMode {
    pub omega_rad_s: f64,
    /// [w, θ] at every node, fixed DOFs zero
    pub nodal: Vec<f64>,
    /// exact field of every member
    pub fields: Vec<MemberField>,
}

/// The fast path's result.
#[derive(Debug, Clone)]
pub(crate) struct FastSolution {
    pub mesh: FastMesh,
    pub modes: Vec<FastMode>,
    pub count_evaluations: usize,
    pub relative_tolerance: f64,
    pub max_shape_residual: f64,
    pub max_normalisation_error: f64,
}

/// Lowest `n_modes` modes of an Euler–Bernoulli model; `max_wave` is the member bound ([`MAX_MEMBER_WAVE`] in
/// production; the tests raise it to exercise J0).
pub(crate) fn solve(model: &BeamModel, n_modes: usize, max_wave: f64) -> Result<FastSolution, BeamError> {
    let mut evaluations = 0usize;
    // Upper bracket: a bending-wave estimate of mode n_modes over the whole length, doubled until the count covers
    // it. The mesh follows the bracket, so a tight start keeps members few.
    let len = model.length_m();
    let wave_speed = model
        .spans()
        .iter()
        .map(|s| {
            let p = PieceProps::of(model, s);
            (p.ei / p.rho_a).sqrt()
        })
        .fold(0.0, f64::max);
    let beta = (n_modes as f64 + 0.5) * std::f64::consts::PI / len;
    let mut omega_hi = 2.0 * beta * beta * wave_speed;
    let mut grow = 0;
    let (mesh, top) = loop {
        let mesh = FastMesh::new(model, omega_hi, max_wave);
        let c = mesh.count(omega_hi)?;
        evaluations += 1;
        if c.count >= n_modes {
            break (mesh, c);
        }
        grow += 1;
        if grow > 80 {
            return Err(BeamError::Numerical {
                what: "no upper bracket for the requested modes",
                omega_rad_s: omega_hi,
            });
        }
        omega_hi *= 2.0;
    };
    if mesh.n_active == 0 {
        return Err(BeamError::Numerical { what: "no free nodal DOF on the fast mesh", omega_rad_s: omega_hi });
    }
    // The structure must be held: K(0) positive definite (a free–free bar without foundation has rigid-body modes
    // at 0 Hz, which this model does not represent). The same evaluation is every first bracket's lower end.
    let zero = mesh.count(0.0)?;
    evaluations += 1;
    if zero.negative > 0 || zero.min_relative_pivot < 1e-11 {
        return Err(BeamError::NotSupported);
    }
    let omegas = roots::lowest_modes(n_modes, zero, omega_hi, top, &mut evaluations, |omega| mesh.count(omega))?;
    let mut modes = Vec::with_capacity(n_modes);
    let mut max_residual: f64 = 0.0;
    let mut max_norm_err: f64 = 0.0;
    for omega in omegas {
        let (mut nodal, residual) = null_vector(&mesh, omega)?;
        max_residual = max_residual.max(residual);
        let mass = MassOperator::new(&mesh, omega);
        let m = mass.modal_mass(&mesh, &nodal, omega)?;
        let sign = if nodal[nodal.len() - 2] < 0.0 { -1.0 } else { 1.0 };
        let scale = sign / m.sqrt();
        nodal.iter_mut().for_each(|v| *v *= scale);
        max_norm_err = max_norm_err.max((mass.modal_mass(&mesh, &nodal, omega)? - 1.0).abs());
        let fields = mesh
            .members
            .iter()
            .map(|mem| {
                let g = 2 * mem.node;
                let l = mem.length_m;
                let u = [nodal[g] / l, nodal[g + 1], nodal[g + 2] / l, nodal[g + 3]];
                MemberField::new(mesh.member_z(mem, omega), u)
                    .ok_or(BeamError::Numerical { what: "member field system is singular", omega_rad_s: omega })
            })
            .collect::<Result<Vec<_>, _>>()?;
        modes.push(FastMode { omega_rad_s: omega, nodal, fields });
    }
    Ok(FastSolution {
        mesh,
        modes,
        count_evaluations: evaluations,
        relative_tolerance: roots::REL_TOL,
        max_shape_residual: max_residual,
        max_normalisation_error: max_norm_err,
    })
}

/// Null vector of K(ω) by inverse iteration (banded LDLᵀ, dense LU fallback), with its relative residual.
fn null_vector(mesh: &FastMesh, omega: f64) -> Result<(Vec<f64>, f64), BeamError> {
    let (k_exact, _) = mesh.assemble(omega)?;
    let n = k_exact.n();
    let k_norm = (0..n).map(|i| (0..n).map(|j| k_exact.get(i, j).abs()).sum::<f64>()).fold(0.0, f64::max);
    // shifted slightly so the factorisation is regular while the mode still dominates by ~1e8
    let (shifted, _) = mesh.assemble(omega * (1.0 + 1e-10))?;
    let start = |i: usize| 1.0 + 0.1 * ((i * 7919) % 13) as f64;
    let f = shifted.clone().ldlt_in_place();
    let mut x: Vec<f64> = (0..n).map(start).collect();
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
            let ri: f64 = (i.saturating_sub(3)..(i + 4).min(n)).map(|j| k_exact.get(i, j) * x[j]).sum();
            r2 += ri * ri;
        }
        r2.sqrt() / (k_norm * x.iter().map(|v| v * v).sum::<f64>().sqrt())
    };
    let mut res = residual(&x);
    if !res.is_finite() || res > 1e-9 {
        // dense LU with partial pivoting: immune to pivot growth
        let lu = nalgebra::DMatrix::from_fn(n, n, |i, j| shifted.get(i, j)).lu();
        let mut v = nalgebra::DVector::from_fn(n, |i, _| start(i));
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

/// The exact mass operator of the mesh at ω: per member −∂K/∂ω², plus the point masses.
struct MassOperator {
    members: Vec<nalgebra::Matrix4<f64>>,
}

impl MassOperator {
    fn new(mesh: &FastMesh, omega: f64) -> Self {
        let members = mesh
            .members
            .iter()
            .map(|m| mass_matrix(mesh.member_z(m, omega), mesh.props[m.span].rho_a, m.length_m))
            .collect();
        MassOperator { members }
    }

    /// Σ_members dᵀ(−∂K/∂ω²)d + Σ m w² + Σ J θ²: the exact ∫ρAΦ² dz + Σ mΦ² + Σ JΘ² of a nodal vector.
    fn modal_mass(&self, mesh: &FastMesh, nodal: &[f64], omega: f64) -> Result<f64, BeamError> {
        let mut total = 0.0;
        for (m, mm) in mesh.members.iter().zip(&self.members) {
            let g = 2 * m.node;
            let d = Vector4::new(nodal[g], nodal[g + 1], nodal[g + 2], nodal[g + 3]);
            total += d.dot(&(mm * d));
        }
        for &(node, att) in &mesh.node_attachments {
            if let Attachment::PointMass { mass_kg, rotary_inertia_kg_m2, .. } = att {
                let (w, t) = (nodal[2 * node], nodal[2 * node + 1]);
                total += mass_kg * w * w + rotary_inertia_kg_m2 * t * t;
            }
        }
        if !(total.is_finite() && total > 0.0) {
            return Err(BeamError::Numerical { what: "modal mass is not positive", omega_rad_s: omega });
        }
        Ok(total)
    }
}

/// Field [Φ, Θ, M, V] of a fast mode at z (already clamped to the bar).
pub(crate) fn field(mesh: &FastMesh, mode: &FastMode, z_m: f64) -> Vector4<f64> {
    let i = mesh.member_at(z_m);
    let m = &mesh.members[i];
    let l = m.length_m;
    let ei = mesh.props[m.span].ei;
    let v = mode.fields[i].at(((z_m - m.z0_m) / l).clamp(0.0, 1.0));
    Vector4::new(v[0] * l, v[1], v[2] * ei / l, v[3] * ei / (l * l))
}
