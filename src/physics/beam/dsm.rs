//! Exact dynamic stiffness of a beam, well-conditioned in f64, with the Wittrick–Williams eigenvalue count.
//!
//! Why this formulation: the thesis writes one 8×8 determinant in exponential/trigonometric functions over the whole
//! clamp and overhang, whose entries span e^{±βL}; its value swings between 1e-80 and 1e+80 and defeated double
//! precision. The exact solution does not need that determinant. Here every uniform span is cut into short *pieces*
//! (wavenumber × length ≤ [`MAX_PIECE_WAVE`] at the highest frequency searched), the exact 4×4 dynamic stiffness
//! of each piece is computed from its transfer matrix exp(A l) in a scaled state (all entries O(1)), and the pieces
//! are assembled at nodes like finite elements. Nothing is discretised: each piece matrix is the exact solution of the
//! beam equation on that piece, valid on both sides of ω² = k/(ρA) (the series of exp(A l) is continuous there, so the
//! "branch" of the thesis's Eq. (24) needs no special case).
//!
//! Eigenvalue count (Wittrick & Williams 1971): the number of natural frequencies below ω equals
//! J0 + s{K(ω)}, where s{K} is the number of negative pivots of the assembled matrix and J0 the number of
//! clamped–clamped piece frequencies below ω. With pieces this short J0 = 0: an Euler–Bernoulli piece has no
//! clamped–clamped frequency below λl = 4.730 (and none at all while ρAω² ≤ k); Timoshenko pieces additionally keep
//! ωl/c ≤ 1 for the shear and rotary wave speeds. So the count is exact and bisection on it can neither miss nor
//! duplicate a mode, even for modes sitting exactly on the branch frequency.
//!
//! State and sign convention (per piece, x from its left end): y = [w, θ, M, V] with θ the section rotation
//! (= w′ for Euler–Bernoulli), M = EI θ′ and V the shear force with V = M′ in statics. Equations:
//! w′ = θ − V/(κGA), θ′ = M/EI, M′ = V − ρIω²θ, V′ = (ρAω² − k) w. Nodal forces applied to a piece are
//! f = [V(0), −M(0), −V(l), M(l)] for displacements d = [w(0), θ(0), w(l), θ(l)]; at ω = 0 this reproduces the
//! textbook beam stiffness EI/l³·[12, 6l, …] (unit-tested).

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use super::BeamError;
use super::model::{Attachment, BeamModel, BeamTheory, EndSupport, Span};

/// Largest wavenumber × piece length allowed (Euler–Bernoulli). 1.5 is far below the first clamped–clamped root
/// 4.730 (so J0 = 0) and keeps the transfer-matrix entries below e^1.5.
pub const MAX_PIECE_WAVE: f64 = 1.5;
/// Largest ω l / c for the Timoshenko shear and rotary wave speeds.
const MAX_PIECE_TIMOSHENKO: f64 = 1.0;

/// Per-unit-length properties of one uniform span, in the form the piece equations use.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PieceProps {
    /// Bending stiffness EI [N m²].
    pub ei: f64,
    /// Mass per length ρA [kg/m].
    pub rho_a: f64,
    /// Rotary inertia per length ρI [kg m] (0 for Euler–Bernoulli).
    pub rho_i: f64,
    /// Shear flexibility 1/(κGA) [1/N] (0 for Euler–Bernoulli).
    pub shear_flex: f64,
    /// Winkler modulus k [N/m²].
    pub k: f64,
}

impl PieceProps {
    pub fn of(model: &BeamModel, span: &Span) -> Self {
        let m = model.material();
        let s = &span.section;
        let timo = model.theory() == BeamTheory::Timoshenko;
        PieceProps {
            ei: m.youngs_modulus_pa * s.second_moment_m4,
            rho_a: m.density_kg_m3 * s.area_m2,
            rho_i: if timo { m.density_kg_m3 * s.second_moment_m4 } else { 0.0 },
            shear_flex: if timo { 1.0 / (s.shear_coefficient * m.shear_modulus_pa() * s.area_m2) } else { 0.0 },
            k: span.foundation_n_m2,
        }
    }

    /// Largest wave-based length scale 1/l (1/m) a piece must respect for all frequencies in [0, ω_max].
    fn max_wave_per_m(&self, omega_max: f64) -> f64 {
        let mu_max = (self.k.max(self.rho_a * omega_max * omega_max - self.k)).max(0.0) / self.ei;
        let mut w = mu_max.powf(0.25) / MAX_PIECE_WAVE;
        if self.shear_flex > 0.0 {
            // shear wave speed c_s² = κGA/ρA; rotary wave speed c_r² = EI/ρI
            let cs = (1.0 / (self.shear_flex * self.rho_a)).sqrt();
            let cr = (self.ei / self.rho_i).sqrt();
            w = w.max(omega_max / cs / MAX_PIECE_TIMOSHENKO).max(omega_max / cr / MAX_PIECE_TIMOSHENKO);
        }
        w
    }

    /// Scaled system matrix A_s for dy_s/dξ = A_s y_s, ξ = x/l, y_s = [w/l, θ, M l/EI, V l²/EI].
    pub fn scaled_system(&self, omega: f64, l: f64) -> Matrix4<f64> {
        let (phi, r, m) = self.scaled_parameters(omega, l);
        Matrix4::new(
            0.0, 1.0, 0.0, -phi, //
            0.0, 0.0, 1.0, 0.0, //
            0.0, -r, 0.0, 1.0, //
            m, 0.0, 0.0, 0.0,
        )
    }

    /// The entries (φ, r, m) of [`Self::scaled_system`]: shear, rotary inertia and net inertia–foundation terms.
    fn scaled_parameters(&self, omega: f64, l: f64) -> (f64, f64, f64) {
        let phi = self.shear_flex * self.ei / (l * l);
        let r = self.rho_i * omega * omega * l * l / self.ei;
        let m = (self.rho_a * omega * omega - self.k) * l.powi(4) / self.ei;
        (phi, r, m)
    }

    /// exp(A_s · s) for the scaled system at (ω, l): the piece's transfer matrix from ξ = 0 to ξ = s.
    pub(crate) fn transfer(&self, omega: f64, l: f64, s: f64) -> Matrix4<f64> {
        let (phi, r, m) = self.scaled_parameters(omega, l);
        // characteristic polynomial of A_s: λ⁴ + (mφ + r) λ² + m(φr − 1); of A_s·s: λ⁴ + p s² λ² + q s⁴
        let (p, q) = (m * phi + r, m * (phi * r - 1.0));
        let s2 = s * s;
        expm_even(&(self.scaled_system(omega, l) * s), p * s2, q * s2 * s2)
    }
}

/// exp(B) of a 4×4 matrix whose characteristic polynomial is even, λ⁴ + p λ² + q — every piece's system matrix
/// (the beam equations are reversible in x). Cayley–Hamilton (B⁴ = −p B² − q I) reduces each power Bⁿ to the
/// basis {I, B, B², B³}, so the exponential series is summed in four scalars and converges at the rate of B's
/// spectral radius (the piece's wavenumber × length ≤ [`MAX_PIECE_WAVE`]), not of its norm (≥ 1 from the unit
/// entries): no scaling and squaring, two 4×4 products instead of the ~20 of [`expm4`], which it replaces in the
/// general path (the innermost loop of every count; `expm_even_matches_the_taylor_series` checks it against expm4).
pub(crate) fn expm_even(b: &Matrix4<f64>, p: f64, q: f64) -> Matrix4<f64> {
    // e: the coefficients of Bⁿ/n! in the basis; c: their running sum
    let mut e = [1.0, 0.0, 0.0, 0.0];
    let mut c = e;
    for n in 1..=80 {
        let inv = 1.0 / n as f64;
        // B · (e0 I + e1 B + e2 B² + e3 B³) = e0 B + e1 B² + e2 B³ + e3 (−p B² − q I)
        e = [-q * e[3] * inv, e[0] * inv, (e[1] - p * e[3]) * inv, e[2] * inv];
        for (ck, ek) in c.iter_mut().zip(e) {
            *ck += ek;
        }
        // every later term follows from this one (first-order recurrence), growing at most by e^ρ ≤ e^1.5 in sum
        let e_max = e.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        let c_max = c.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        if e_max <= 1e-19 * c_max {
            break;
        }
    }
    let b2 = b * b;
    let b3 = b2 * b;
    let mut out = b3 * c[3] + b2 * c[2] + b * c[1];
    for i in 0..4 {
        out[(i, i)] += c[0];
    }
    out
}

/// exp(A) of a 4×4 matrix by scaling and squaring with a Taylor series: the reference [`expm_even`] is tested
/// against (it was the general path's exponential until then; tested against nalgebra's Padé `exp`).
#[cfg(test)]
pub(crate) fn expm4(a: &Matrix4<f64>) -> Matrix4<f64> {
    let norm = a.iter().map(|x| x.abs()).fold(0.0, f64::max) * 4.0;
    let mut s = 0;
    let mut scale = 1.0;
    while norm * scale > 0.5 {
        scale *= 0.5;
        s += 1;
    }
    let x: Matrix4<f64> = a * scale;
    let mut term: Matrix4<f64> = Matrix4::identity();
    let mut sum: Matrix4<f64> = Matrix4::identity();
    for k in 1..=18 {
        term = term * x / k as f64;
        sum += term;
        let term_max = term.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
        let sum_max = sum.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
        if term_max < 1e-18 * sum_max {
            break;
        }
    }
    for _ in 0..s {
        sum = sum * sum;
    }
    sum
}

/// The scaled 2×2 blocks of the piece transfer matrix and the maps the stiffness and field recovery need.
struct PieceMaps {
    /// s0 = a0 u0 + al ul
    s0_u0: Matrix2<f64>,
    s0_ul: Matrix2<f64>,
    /// sl = b0 u0 + bl ul
    sl_u0: Matrix2<f64>,
    sl_ul: Matrix2<f64>,
}

fn piece_maps(props: &PieceProps, omega: f64, l: f64) -> Result<PieceMaps, BeamError> {
    let t = props.transfer(omega, l, 1.0);
    let t11 = t.fixed_view::<2, 2>(0, 0).into_owned();
    let t12 = t.fixed_view::<2, 2>(0, 2).into_owned();
    let t21 = t.fixed_view::<2, 2>(2, 0).into_owned();
    let t22 = t.fixed_view::<2, 2>(2, 2).into_owned();
    let t12_inv = t12.try_inverse().ok_or(BeamError::Numerical {
        what: "piece transfer matrix block is singular (piece too long for its wavenumber)",
        omega_rad_s: omega,
    })?;
    let s0_u0 = -(t12_inv * t11);
    let s0_ul = t12_inv;
    let sl_u0 = t21 + t22 * s0_u0;
    let sl_ul = t22 * t12_inv;
    Ok(PieceMaps { s0_u0, s0_ul, sl_u0, sl_ul })
}

/// Exact dynamic stiffness matrix of one piece in physical units, DOFs [w0, θ0, wl, θl].
pub(crate) fn piece_stiffness(props: &PieceProps, omega: f64, l: f64) -> Result<Matrix4<f64>, BeamError> {
    let p = piece_maps(props, omega, l)?;
    // X maps the scaled [u0; ul] to scaled [s0; sl].
    let mut x = Matrix4::zeros();
    x.fixed_view_mut::<2, 2>(0, 0).copy_from(&p.s0_u0);
    x.fixed_view_mut::<2, 2>(0, 2).copy_from(&p.s0_ul);
    x.fixed_view_mut::<2, 2>(2, 0).copy_from(&p.sl_u0);
    x.fixed_view_mut::<2, 2>(2, 2).copy_from(&p.sl_ul);
    // rows of f = [V0, -M0, -Vl, Ml] from scaled s = [M l/EI, V l²/EI]
    let rows = [(1usize, 1.0), (0, -1.0), (3, -1.0), (2, 1.0)];
    let row_scale = [props.ei / (l * l), props.ei / l, props.ei / (l * l), props.ei / l];
    let col_scale = [1.0 / l, 1.0, 1.0 / l, 1.0];
    let mut k = Matrix4::zeros();
    for (i, &(src, sign)) in rows.iter().enumerate() {
        for j in 0..4 {
            k[(i, j)] = sign * x[(src, j)] * row_scale[i] * col_scale[j];
        }
    }
    // exact in theory; symmetrise the rounding
    Ok((k + k.transpose()) * 0.5)
}

/// Field [w, θ, M, V] at local coordinate x inside a piece whose end displacements are d = [w0, θ0, wl, θl].
pub(crate) fn piece_field(
    props: &PieceProps,
    omega: f64,
    l: f64,
    d: &Vector4<f64>,
    x: f64,
) -> Result<Vector4<f64>, BeamError> {
    Ok(PieceFieldMap::new(props, omega, l, &[x])?.field(d, 0))
}

/// The map from a piece's end displacements d = [w0, θ0, wl, θl] to its field [w, θ, M, V] at fixed local points,
/// for one ω: the piece's end maps and exp(A x) at each point, computed once.
///
/// Why: the modal-mass quadrature evaluates 8 points in every piece, and the pieces of a span share length, so one
/// map per (span, length) serves them all — 2 matrix exponentials per point and piece made the quadrature ~95 % of
/// a general-path solve. The arithmetic is [`piece_field`]'s, operation for operation.
pub(crate) struct PieceFieldMap {
    maps: PieceMaps,
    transfer: Vec<Matrix4<f64>>,
    l: f64,
    ei: f64,
}

impl PieceFieldMap {
    pub fn new(props: &PieceProps, omega: f64, l: f64, xs: &[f64]) -> Result<Self, BeamError> {
        let maps = piece_maps(props, omega, l)?;
        let transfer = xs.iter().map(|&x| props.transfer(omega, l, x / l)).collect();
        Ok(PieceFieldMap { maps, transfer, l, ei: props.ei })
    }

    /// The field at point `i` of the construction.
    pub fn field(&self, d: &Vector4<f64>, i: usize) -> Vector4<f64> {
        let (p, l) = (&self.maps, self.l);
        let u0 = Vector2::new(d[0] / l, d[1]);
        let ul = Vector2::new(d[2] / l, d[3]);
        let s0 = p.s0_u0 * u0 + p.s0_ul * ul;
        let y0 = Vector4::new(u0[0], u0[1], s0[0], s0[1]);
        let y = self.transfer[i] * y0;
        Vector4::new(y[0] * l, y[1], y[2] * self.ei / l, y[3] * self.ei / (l * l))
    }
}

/// One piece of the mesh.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Piece {
    pub span: usize,
    pub z0_m: f64,
    pub length_m: f64,
    /// index of the left node; the right node is `node + 1`
    pub node: usize,
}

/// Nodes and pieces for frequencies up to `omega_max`.
#[derive(Debug, Clone)]
pub(crate) struct Mesh {
    pub nodes_z_m: Vec<f64>,
    pub pieces: Vec<Piece>,
    pub props: Vec<PieceProps>,
    /// (node, attachment)
    pub node_attachments: Vec<(usize, Attachment)>,
    /// global DOF (2 node + {0: w, 1: θ}) → active index
    pub active: Vec<Option<usize>>,
    pub n_active: usize,
    pub omega_max: f64,
}

impl Mesh {
    pub fn new(model: &BeamModel, omega_max: f64) -> Self {
        let length = model.length_m();
        let tol = 1e-12 * length;
        // breakpoints: span boundaries and attachment positions
        let mut cuts: Vec<f64> = Vec::new();
        for a in model.attachments() {
            cuts.push(a.z_m().clamp(0.0, length));
        }
        let props: Vec<PieceProps> = model.spans().iter().map(|s| PieceProps::of(model, s)).collect();
        let mut nodes = vec![0.0];
        let mut pieces = Vec::new();
        let mut z0 = 0.0;
        for (si, span) in model.spans().iter().enumerate() {
            let z1 = z0 + span.length_m;
            // sub-intervals of this span split at attachments strictly inside it
            let mut bps: Vec<f64> = cuts.iter().copied().filter(|&c| c > z0 + tol && c < z1 - tol).collect();
            bps.sort_by(f64::total_cmp);
            bps.dedup_by(|a, b| (*a - *b).abs() <= tol);
            let mut a = z0;
            let per_m = props[si].max_wave_per_m(omega_max);
            for b in bps.into_iter().chain(std::iter::once(z1)) {
                let n = ((b - a) * per_m).ceil().max(1.0) as usize;
                let l = (b - a) / n as f64;
                for i in 0..n {
                    pieces.push(Piece { span: si, z0_m: a + i as f64 * l, length_m: l, node: nodes.len() - 1 });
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
                    .map(|(i, _)| i)
                    .unwrap_or(0);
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
                    fixed[2 * node + 1] = true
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
        Mesh { nodes_z_m: nodes, pieces, props, node_attachments, active, n_active, omega_max }
    }

    /// Assemble K(ω) over the active DOFs in symmetric band storage (half-bandwidth 3).
    pub fn assemble(&self, omega: f64) -> Result<Banded, BeamError> {
        let mut k = Banded::zeros(self.n_active);
        // pieces of one span share length except where attachments split it; cache per (span, length)
        let mut cache: Vec<(usize, f64, Matrix4<f64>)> = Vec::new();
        for p in &self.pieces {
            let ke = match cache.iter().find(|(s, l, _)| *s == p.span && (*l - p.length_m).abs() <= 1e-15 * p.length_m)
            {
                Some((_, _, m)) => *m,
                None => {
                    let m = piece_stiffness(&self.props[p.span], omega, p.length_m)?;
                    cache.push((p.span, p.length_m, m));
                    m
                }
            };
            let g0 = 2 * p.node;
            for i in 0..4 {
                let Some(ai) = self.active[g0 + i] else {
                    continue;
                };
                for j in 0..=i {
                    let Some(aj) = self.active[g0 + j] else {
                        continue;
                    };
                    k.add(ai, aj, ke[(i, j)]);
                }
            }
        }
        let w2 = omega * omega;
        for &(node, att) in &self.node_attachments {
            let (gw, gt) = (2 * node, 2 * node + 1);
            let (dw, dt) = match att {
                Attachment::PointMass { mass_kg, rotary_inertia_kg_m2, .. } => {
                    (-w2 * mass_kg, -w2 * rotary_inertia_kg_m2)
                }
                Attachment::TranslationalSpring { stiffness_n_m, .. } => (stiffness_n_m, 0.0),
                Attachment::RotationalSpring { stiffness_n_m_rad, .. } => (0.0, stiffness_n_m_rad),
            };
            if let Some(a) = self.active[gw] {
                k.add(a, a, dw);
            }
            if let Some(a) = self.active[gt] {
                k.add(a, a, dt);
            }
        }
        Ok(k)
    }

    /// Number of natural frequencies strictly below ω (Wittrick–Williams with J0 = 0).
    pub fn count_below(&self, omega: f64) -> Result<usize, BeamError> {
        if omega > self.omega_max * (1.0 + 1e-12) {
            return Err(BeamError::Numerical { what: "count requested above the mesh frequency", omega_rad_s: omega });
        }
        let k = self.assemble(omega)?;
        Ok(k.ldlt_in_place().negative)
    }

    /// The count at ω with the factorisation's determinant, for the shared root search ([`super::roots`]); J0 = 0.
    pub(crate) fn count(&self, omega: f64) -> Result<super::roots::Count, BeamError> {
        if omega > self.omega_max * (1.0 + 1e-12) {
            return Err(BeamError::Numerical { what: "count requested above the mesh frequency", omega_rad_s: omega });
        }
        let f = self.assemble(omega)?.ldlt_in_place();
        Ok(super::roots::Count {
            count: f.negative,
            j0: 0,
            negative: f.negative,
            log_abs_det: f.log_abs_det(),
            min_relative_pivot: f.min_relative_pivot,
        })
    }

    /// Expand an active-DOF vector to all 2·nodes DOFs (fixed DOFs are zero).
    pub fn expand(&self, x: &[f64]) -> Vec<f64> {
        self.active.iter().map(|a| a.map_or(0.0, |i| x[i])).collect()
    }
}

/// Symmetric banded matrix, lower half-bandwidth 3, row-major `band[i][j] = K[i][i-j]`.
#[derive(Debug, Clone)]
pub(crate) struct Banded {
    n: usize,
    band: Vec<[f64; 4]>,
}

/// Result of an in-place LDLᵀ factorisation.
pub(crate) struct Ldlt {
    /// number of negative pivots = number of negative eigenvalues (Sylvester's law of inertia)
    pub negative: usize,
    /// smallest |pivot| relative to its diagonal entry, for singularity checks
    pub min_relative_pivot: f64,
    factors: Banded,
}

impl Banded {
    pub fn zeros(n: usize) -> Self {
        Banded { n, band: vec![[0.0; 4]; n] }
    }
    pub fn n(&self) -> usize {
        self.n
    }
    /// Add `v` to K[i][j] (and its mirror); requires i ≥ j, i − j ≤ 3.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        debug_assert!(i - j <= 3, "outside the band");
        self.band[i][i - j] += v;
    }
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i - j > 3 { 0.0 } else { self.band[i][i - j] }
    }

    /// LDLᵀ without pivoting. For the inertia count this is what Wittrick–Williams implementations do: the signs of
    /// the pivots are exact unless a pivot is within rounding of zero, i.e. ω within rounding of an eigenvalue of a
    /// leading sub-structure; an exactly zero pivot is nudged to a tiny positive value.
    pub fn ldlt_in_place(mut self) -> Ldlt {
        let n = self.n;
        let mut negative = 0;
        let mut min_rel = f64::INFINITY;
        // band now stores L (strictly lower) in [i][1..4] and D in [i][0]
        for i in 0..n {
            let diag_orig = self.band[i][0];
            // d_i = K_ii − Σ L_ik² d_k
            let mut d = diag_orig;
            for k in i.saturating_sub(3)..i {
                let lik = self.band[i][i - k];
                d -= lik * lik * self.band[k][0];
            }
            if d == 0.0 {
                d = f64::EPSILON * diag_orig.abs().max(f64::MIN_POSITIVE);
            }
            self.band[i][0] = d;
            if d < 0.0 {
                negative += 1;
            }
            let rel = if diag_orig != 0.0 { (d / diag_orig).abs() } else { d.abs() };
            min_rel = min_rel.min(rel);
            // L_ji for j in i+1..=i+3: (K_ji − Σ_k L_jk L_ik d_k) / d_i
            for j in (i + 1)..n.min(i + 4) {
                let mut v = self.band[j][j - i];
                for k in j.saturating_sub(3)..i {
                    v -= self.band[j][j - k] * self.band[i][i - k] * self.band[k][0];
                }
                self.band[j][j - i] = v / d;
            }
        }
        Ldlt { negative, min_relative_pivot: min_rel, factors: self }
    }
}

impl Ldlt {
    /// ln|det K| = Σ ln|d_i|: the smooth function the fast path's secant iteration follows between count steps
    /// (as a logarithm because the product of pivots of a stiff member chain over- or underflows f64).
    pub(crate) fn log_abs_det(&self) -> f64 {
        // Π|d_i| with the binary exponent split off as it grows (one ln at the end instead of one per pivot,
        // which was ~4 % of a reconcile): |d| < 2^±1000 each, so the running mantissa never over/underflows.
        let (mut mantissa, mut exponent) = (1.0_f64, 0_i64);
        for row in &self.factors.band {
            mantissa *= row[0].abs();
            let bits = mantissa.to_bits();
            let e = ((bits >> 52) & 0x7ff) as i64;
            if e == 0 || e == 0x7ff {
                // zero, subnormal or non-finite: fall back to the sum of logarithms
                return self.factors.band.iter().map(|row| row[0].abs().ln()).sum();
            }
            exponent += e - 1023;
            mantissa = f64::from_bits((bits & !(0x7ff << 52)) | (1023 << 52));
        }
        mantissa.ln() + exponent as f64 * std::f64::consts::LN_2
    }

    /// Solve K x = b with the factors.
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        let f = &self.factors;
        let n = f.n;
        let mut y = b.to_vec();
        for i in 0..n {
            for k in i.saturating_sub(3)..i {
                y[i] -= f.band[i][i - k] * y[k];
            }
        }
        for (i, yi) in y.iter_mut().enumerate() {
            *yi /= f.band[i][0];
        }
        for i in (0..n).rev() {
            for j in (i + 1)..n.min(i + 4) {
                y[i] -= f.band[j][j - i] * y[j];
            }
        }
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn eb(ei: f64, rho_a: f64, k: f64) -> PieceProps {
        PieceProps { ei, rho_a, rho_i: 0.0, shear_flex: 0.0, k }
    }

    #[test]
    fn expm_matches_nalgebra_pade() {
        let a = Matrix4::new(0.1, 1.0, 0.0, -0.3, 0.0, 0.0, 1.0, 0.0, 0.0, -0.2, 0.0, 1.0, 3.7, 0.0, 0.0, 0.0);
        let mine = expm4(&a);
        let reference = a.exp();
        for (x, y) in mine.iter().zip(reference.iter()) {
            assert_relative_eq!(*x, *y, epsilon = 1e-13, max_relative = 1e-13);
        }
    }

    /// The Cayley–Hamilton exponential against the scaled Taylor series on EB and Timoshenko pieces, both
    /// branches (m > 0 oscillating, m < 0 under a stiff foundation), at full and partial piece length.
    #[test]
    fn expm_even_matches_the_taylor_series() {
        let timo = PieceProps { ei: 568.0, rho_a: 1.289, rho_i: 3.9e-5, shear_flex: 1.1e-8, k: 0.0 };
        let cases = [
            (eb(568.0, 1.289, 0.0), 0.0, 0.02),
            (eb(568.0, 1.289, 0.0), 9.0e3, 0.05),
            (eb(568.0, 1.289, 4.25e10), 9.0e3, 0.004),
            (eb(568.0, 1.289, 1.0e8), 2.0e4, 0.03),
            (timo, 1.2e4, 0.03),
            (PieceProps { k: 4.25e10, ..timo }, 3.0e4, 0.004),
        ];
        for (props, omega, l) in cases {
            for s in [1.0, 0.5, 0.1127, 0.9] {
                let reference = expm4(&(props.scaled_system(omega, l) * s));
                let mine = props.transfer(omega, l, s);
                let scale = reference.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
                for (x, y) in mine.iter().zip(reference.iter()) {
                    assert!((x - y).abs() <= 1e-14 * scale, "{props:?} ω {omega} l {l} s {s}: {x} vs {y}");
                }
            }
        }
    }

    #[test]
    fn static_piece_is_textbook_beam_stiffness() {
        let (ei, l) = (568.0, 0.037);
        let k = piece_stiffness(&eb(ei, 1.29, 0.0), 0.0, l).unwrap();
        let c = ei / l.powi(3);
        let expected = Matrix4::new(
            12.0,
            6.0 * l,
            -12.0,
            6.0 * l,
            6.0 * l,
            4.0 * l * l,
            -6.0 * l,
            2.0 * l * l,
            -12.0,
            -6.0 * l,
            12.0,
            -6.0 * l,
            6.0 * l,
            2.0 * l * l,
            -6.0 * l,
            4.0 * l * l,
        ) * c;
        for (x, y) in k.iter().zip(expected.iter()) {
            assert_relative_eq!(*x, *y, epsilon = 1e-9 * c, max_relative = 1e-12);
        }
    }

    #[test]
    fn static_timoshenko_piece_has_shear_flexibility() {
        // Cantilever of one piece: tip flexibility l³/3EI + l/κGA (exact for Timoshenko statics).
        let (ei, l, kga) = (568.0, 0.05, 1.0e7);
        let props = PieceProps { ei, rho_a: 1.29, rho_i: 0.0, shear_flex: 1.0 / kga, k: 0.0 };
        let k = piece_stiffness(&props, 0.0, l).unwrap();
        // clamp the left end: reduced 2×2 on [wl, θl]
        let kr = Matrix2::new(k[(2, 2)], k[(2, 3)], k[(3, 2)], k[(3, 3)]);
        let flex = kr.try_inverse().unwrap()[(0, 0)];
        assert_relative_eq!(flex, l.powi(3) / (3.0 * ei) + l / kga, max_relative = 1e-12);
    }

    #[test]
    fn winkler_piece_low_and_high_branch_are_continuous() {
        // Crossing ω² = k/ρA must not jump: the stiffness is analytic in ω.
        let p = eb(568.0, 1.289, 4.25e10);
        let w_branch = (p.k / p.rho_a).sqrt();
        let a = piece_stiffness(&p, w_branch * (1.0 - 1e-9), 0.004).unwrap();
        let b = piece_stiffness(&p, w_branch * (1.0 + 1e-9), 0.004).unwrap();
        let c = piece_stiffness(&p, w_branch, 0.004).unwrap();
        for ((x, y), z) in a.iter().zip(b.iter()).zip(c.iter()) {
            assert_relative_eq!(*x, *y, epsilon = 1e-6 * a[(0, 0)].abs(), max_relative = 1e-6);
            assert_relative_eq!(*x, *z, epsilon = 1e-6 * a[(0, 0)].abs(), max_relative = 1e-6);
        }
    }

    #[test]
    fn banded_ldlt_solves_and_counts() {
        // a symmetric tridiagonal-ish indefinite matrix with known inertia
        let n = 6;
        let mut k = Banded::zeros(n);
        let diag = [4.0, -3.0, 5.0, -2.0, 6.0, 1.0];
        for (i, d) in diag.iter().enumerate() {
            k.add(i, i, *d);
            if i > 0 {
                k.add(i, i - 1, 0.5);
            }
            if i > 2 {
                k.add(i, i - 3, 0.25);
            }
        }
        let dense = nalgebra::DMatrix::from_fn(n, n, |i, j| k.get(i, j));
        let eig = dense.clone().symmetric_eigen();
        let neg = eig.eigenvalues.iter().filter(|v| **v < 0.0).count();
        let b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let f = k.ldlt_in_place();
        assert_eq!(f.negative, neg);
        let x = f.solve(&b);
        let r = &dense * nalgebra::DVector::from_vec(x) - nalgebra::DVector::from_vec(b);
        assert!(r.norm() < 1e-12, "residual {}", r.norm());
        let det = dense.determinant().abs().ln();
        assert!((f.log_abs_det() - det).abs() < 1e-13 * det.abs().max(1.0), "{} vs {det}", f.log_abs_det());
    }

    /// ln|det| from the split mantissa and exponent equals Σ ln|d_i| where the plain product would overflow
    /// (pivots of 1e200 over 8 rows) or underflow (1e-200).
    #[test]
    fn log_abs_det_survives_what_the_product_would_not() {
        for scale in [1e200, 1e-200, 3.7] {
            let mut k = Banded::zeros(8);
            for i in 0..8 {
                k.add(i, i, if i % 3 == 1 { -scale } else { scale * (1.0 + i as f64) });
            }
            let f = k.ldlt_in_place();
            let sum: f64 = f.factors.band.iter().map(|row| row[0].abs().ln()).sum();
            assert!(
                (f.log_abs_det() - sum).abs() < 1e-12 * sum.abs().max(1.0),
                "{scale}: {} vs {sum}",
                f.log_abs_det()
            );
        }
    }
}
