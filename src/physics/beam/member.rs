//! Closed-form exact dynamic stiffness of a uniform Euler–Bernoulli member on a Winkler foundation, its
//! Wittrick–Williams J0 term, its exact mass matrix and its exact interior field.
//!
//! Why closed forms: the general path ([`super::dsm`]) builds every piece matrix from a 4×4 matrix exponential and
//! needs pieces with wavenumber × length ≤ 1.5; for the Euler–Bernoulli spans that dominate reconciliation the same
//! exact matrix is a handful of trigonometric/hyperbolic functions of one number, so a span needs one or a few
//! members instead of dozens of pieces, and each costs one `exp` and one `sin_cos`.
//!
//! Everything depends on the member only through z = (ρAω² − k) l⁴ / EI (the scaled equation is W'''' = z W,
//! ξ = x/l). Three exact representations are used, each where it is well conditioned in f64:
//! * |z| ≤ [`SERIES_WAVE`]⁴ (short in wave terms, including the branch ω² = k/ρA itself): the four entire
//!   functions F_j(z) = Σ z^n/(4n + j)! (the transfer functions at ξ = 1); there is no branch there, so the static
//!   limit and ρAω² = k are exact without a special case, and none of the closed forms' small-x cancellations occur.
//! * z > 0 (ρAω² > k): λ = z^{1/4} = λl, the classical cos/sin/cosh/sinh member with cosh and sinh scaled by
//!   2e^{−λl}, so nothing overflows for any length.
//! * z < 0 (ρAω² < k): β l with β⁴ = (k − ρAω²)/(4EI), the decaying–oscillating foundation solution
//!   e^{±βx}(cos βx, sin βx), scaled by 4e^{−2βl}; the far-end coupling carries e^{−βl} and underflows
//!   harmlessly for stiff clamps (k up to 1e15 N/m²).
//!
//! The normalised clamped–clamped function behind every denominator is D = F2² − F1F3 = (1 − cos λl cosh λl)/(2λ⁴l⁴)
//! on the oscillating branch and (sinh² βl − sin² βl)/(8β⁴l⁴) > 0 on the decaying one; its zeros are the member's
//! clamped–clamped frequencies, counted in closed form by [`Regime::clamped_clamped_count`] (J0).
//!
//! Sign convention as in [`super::dsm`]: DOFs d = [w(0), θ(0), w(l), θ(l)], nodal forces f = [V(0), −M(0), −V(l), M(l)].

use nalgebra::{Complex, ComplexField, Matrix4, Vector4};

/// Largest |z|^{1/4} handled by the power series. Below it the closed forms lose digits to cancellation
/// (1 − cos x cosh x ≈ x⁴/6); above it the series would need many terms. At 1.5 the closed forms' worst
/// cancellation costs less than one digit and eight series terms are exact to rounding.
pub(crate) const SERIES_WAVE: f64 = 1.5;
const SERIES_Z: f64 = SERIES_WAVE * SERIES_WAVE * SERIES_WAVE * SERIES_WAVE;
/// Series terms n = 0..SERIES_TERMS: |z|^n/(4n)! < 1e-19 at n = 7 for |z| ≤ 5.07.
const SERIES_TERMS: usize = 8;

/// Scalar of the closed forms: `f64` for stiffness, `Complex<f64>` for the complex-step mass matrix.
pub(crate) trait Scalar: ComplexField<RealField = f64> + Copy {}
impl<T: ComplexField<RealField = f64> + Copy> Scalar for T {}

/// Nondimensional member stiffness (l = EI = 1); the physical matrix is [`Coeffs::physical`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Coeffs<T> {
    /// V(0) per w(0)
    pub ww0: T,
    /// V(0) per θ(0) (= −M(0) per w(0))
    pub wt0: T,
    /// V(0) per w(l)
    pub wwf: T,
    /// V(0) per θ(l)
    pub wtf: T,
    /// −M(0) per θ(0)
    pub tt0: T,
    /// −M(0) per θ(l)
    pub ttf: T,
}

impl<T: Scalar> Coeffs<T> {
    /// The symmetric 4×4 pattern of a uniform member in units of EI/l³ with l powers on the rotation rows/columns.
    fn pattern(&self) -> [[T; 4]; 4] {
        let c = self;
        [
            [c.ww0, c.wt0, c.wwf, c.wtf],
            [c.wt0, c.tt0, -c.wtf, c.ttf],
            [c.wwf, -c.wtf, c.ww0, -c.wt0],
            [c.wtf, c.ttf, -c.wt0, c.tt0],
        ]
    }
}

impl Coeffs<f64> {
    /// Physical dynamic stiffness [N/m, N, N·m] of a member of length `l` and bending stiffness `ei`.
    pub fn physical(&self, ei: f64, l: f64) -> Matrix4<f64> {
        let p = self.pattern();
        let s = [1.0, l, 1.0, l];
        let c = ei / (l * l * l);
        Matrix4::from_fn(|i, j| c * s[i] * s[j] * p[i][j])
    }

    /// Scaled end forces [V̂(0), −M̂(0)] (V̂ = V l²/EI, M̂ = M l/EI) for scaled end values u = [W0, Θ0, W1, Θ1].
    fn left_forces(&self, u: &[f64; 4]) -> (f64, f64) {
        let p = self.pattern();
        let v0 = (0..4).map(|j| p[0][j] * u[j]).sum();
        let m0 = (0..4).map(|j| p[1][j] * u[j]).sum();
        (v0, m0)
    }
}

/// Which exact representation a member uses at a given z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Regime {
    /// |z| ≤ SERIES_Z: power series in z.
    Series { z: f64 },
    /// z > SERIES_Z: x = λl = z^{1/4}.
    Oscillating { x: f64 },
    /// z < −SERIES_Z: y = βl = (−z/4)^{1/4}.
    Decaying { y: f64 },
}

impl Regime {
    pub fn of(z: f64) -> Self {
        if z.abs() <= SERIES_Z {
            Regime::Series { z }
        } else if z > 0.0 {
            Regime::Oscillating { x: z.sqrt().sqrt() }
        } else {
            Regime::Decaying { y: (-0.25 * z).sqrt().sqrt() }
        }
    }

    /// Stiffness coefficients and J0, the number of clamped–clamped frequencies of the member strictly below
    /// this z (Wittrick–Williams). J0 and the denominator's sign come from the same number `h`, so the count stays
    /// continuous across every member pole even in rounding.
    pub fn stiffness(self) -> (Coeffs<f64>, usize) {
        match self {
            Regime::Series { z } => (series_coeffs(z), 0),
            Regime::Oscillating { x } => {
                let (s, c) = x.sin_cos();
                let t = (-x).exp();
                let h = c - 2.0 * t / (1.0 + t * t);
                (oscillating_coeffs(x, c, s, t, h), clamped_clamped_count(x, h))
            }
            Regime::Decaying { y } => {
                let (s, c) = y.sin_cos();
                (decaying_coeffs(y, c, s, (-y).exp()), 0)
            }
        }
    }
}

/// Roots of cos x cosh x = 1 in (0, x), x = λl on the oscillating branch, given h = cos x − sech x.
///
/// The roots r_1 = 4.730, r_2 = 7.853, … satisfy |r_k − (k + ½)π| < 2e^{−r_k}·1.01, so for x in [kπ, (k+1)π) all of
/// r_1 … r_{k−1} lie below x, r_{k+1} above, and only r_k is in question; h changes sign exactly at each root and
/// has sign (−1)^{n+1} between r_n and r_{n+1}, which decides it. x exactly at a root (h = 0) is not below.
pub(crate) fn clamped_clamped_count(x: f64, h: f64) -> usize {
    let k = (x / std::f64::consts::PI).floor() as usize;
    if k == 0 {
        return 0;
    }
    let past_rk = if k % 2 == 1 { h > 0.0 } else { h < 0.0 };
    if past_rk { k } else { k - 1 }
}

fn re<T: Scalar>(v: f64) -> T {
    T::from_real(v)
}

/// F_j(z) = Σ_n z^n / (4n + j)!, j = 0..3: the transfer functions of W'''' = zW at ξ = 1.
fn series_f<T: Scalar>(z: T) -> [T; 4] {
    const INV_FACT: [f64; 4] = [1.0, 1.0, 0.5, 1.0 / 6.0];
    let mut out = [T::zero(); 4];
    for (j, o) in out.iter_mut().enumerate() {
        let mut term: T = re(INV_FACT[j]);
        let mut sum = term;
        for n in 1..SERIES_TERMS {
            let m = (4 * n + j) as f64;
            term = term * z * re(1.0 / (m * (m - 1.0) * (m - 2.0) * (m - 3.0)));
            sum += term;
        }
        *o = sum;
    }
    out
}

fn series_coeffs<T: Scalar>(z: T) -> Coeffs<T> {
    let [f0, f1, f2, f3] = series_f(z);
    // D = F2² − F1F3 ∈ [0.074, 0.093] for |z| ≤ SERIES_Z: no cancellation
    let inv_d = T::one() / (f2 * f2 - f1 * f3);
    Coeffs {
        ww0: (f0 * f1 - z * f2 * f3) * inv_d,
        wt0: (f1 * f1 - f0 * f2) * inv_d,
        wwf: -f1 * inv_d,
        wtf: f2 * inv_d,
        tt0: (f1 * f2 - f0 * f3) * inv_d,
        ttf: f3 * inv_d,
    }
}

/// Oscillating branch, cosh and sinh scaled by 2e^{−x}: Ĉ = 1 + t², Ŝ = 1 − t², a lone cos or sin gains 2t, and
/// the denominator 1 − cos x cosh x becomes 2t − cĈ = −Ĉh.
fn oscillating_coeffs<T: Scalar>(x: T, c: T, s: T, t: T, h: T) -> Coeffs<T> {
    let one = T::one();
    let two: T = re(2.0);
    let ch = one + t * t;
    let sh = one - t * t;
    let inv = one / (-(ch * h));
    let x2 = x * x;
    Coeffs {
        ww0: x2 * x * (s * ch + c * sh) * inv,
        wt0: x2 * s * sh * inv,
        wwf: -(x2 * x * (sh + two * t * s) * inv),
        wtf: x2 * (ch - two * t * c) * inv,
        tt0: x * (s * ch - c * sh) * inv,
        ttf: x * (sh - two * t * s) * inv,
    }
}

/// Decaying branch (y = βl), numerators and denominator sinh² y − sin² y scaled by 4e^{−2y}.
fn decaying_coeffs<T: Scalar>(y: T, c: T, s: T, t: T) -> Coeffs<T> {
    let one = T::one();
    let t2 = t * t;
    let om = one - t2;
    let op = one + t2;
    let inv = one / (om * om - re::<T>(4.0) * t2 * s * s);
    let y2 = y * y;
    let four_t2cs = re::<T>(4.0) * t2 * c * s;
    Coeffs {
        ww0: re::<T>(4.0) * y2 * y * (one - t2 * t2 + four_t2cs) * inv,
        wt0: re::<T>(2.0) * y2 * (om * om + re::<T>(4.0) * t2 * s * s) * inv,
        wwf: -(re::<T>(8.0) * y2 * y * t * (op * s + om * c) * inv),
        wtf: re::<T>(8.0) * y2 * t * om * s * inv,
        tt0: re::<T>(2.0) * y * (one - t2 * t2 - four_t2cs) * inv,
        ttf: re::<T>(4.0) * y * t * (op * s - om * c) * inv,
    }
}

/// Nondimensional coefficients at a complex z (same representation as the real z chooses).
fn complex_coeffs(regime: Regime, z: Complex<f64>) -> Coeffs<Complex<f64>> {
    match regime {
        Regime::Series { .. } => series_coeffs(z),
        Regime::Oscillating { .. } => {
            let x = z.sqrt().sqrt();
            let (s, c) = (x.sin(), x.cos());
            let t = (-x).exp();
            let h = c - t * 2.0 / (t * t + 1.0);
            oscillating_coeffs(x, c, s, t, h)
        }
        Regime::Decaying { .. } => {
            let y = (-z * 0.25).sqrt().sqrt();
            decaying_coeffs(y, y.cos(), y.sin(), (-y).exp())
        }
    }
}

/// Exact member mass matrix −∂K/∂ω² [kg, kg·m, kg·m²] at z, by a complex step in z.
///
/// Why it is the mass: dᵀK(ω)d is the stationary value of ∫(EI w″² + k w² − ρAω² w²) over fields with the end
/// values d, so its ω²-derivative is −∫ρA w² of the exact field (the field's own variation drops out). Hence
/// dᵀ(−∂K/∂ω²)d is the member's exact kinetic-energy integral and the modal mass needs no quadrature. The complex
/// step Im K(z + iε)/ε has no subtraction, so the derivative is exact to rounding.
pub(crate) fn mass_matrix(z: f64, rho_a: f64, l: f64) -> Matrix4<f64> {
    let regime = Regime::of(z);
    let eps = 1e-20 * z.abs().max(1.0);
    let p = complex_coeffs(regime, Complex::new(z, eps)).pattern();
    let s = [1.0, l, 1.0, l];
    // ∂K/∂ω² = (EI/l³)(dz/dω²) ∂K̂/∂z with dz/dω² = ρA l⁴/EI
    Matrix4::from_fn(|i, j| -rho_a * l * s[i] * s[j] * p[i][j].im / eps)
}

/// The exact field inside one member for given end values: coefficients over a well-conditioned basis.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MemberField {
    regime: Regime,
    /// Series: the scaled state [W, Θ, M̂, V̂] at ξ = 0; otherwise the basis coefficients.
    a: [f64; 4],
}

/// [W, W′, W″, W‴] (ξ-derivatives) of the four basis functions at ξ, one column per function.
///
/// Series: the transfer functions from ξ = 0 (bounded by cosh 1.5). Oscillating: cos xξ, sin xξ, e^{−xξ},
/// e^{−x(1−ξ)}. Decaying: e^{−yξ}(cos, sin)(yξ) and e^{−y(1−ξ)}(cos, sin)(y(1−ξ)). The exponential functions decay
/// away from the end they belong to, so nothing grows inside a long member.
fn basis(regime: Regime, xi: f64) -> Matrix4<f64> {
    match regime {
        Regime::Series { z } => {
            let x4 = xi * xi * xi * xi;
            let [g0, g1, g2, g3] = series_f(z * x4);
            let f = [g0, xi * g1, xi * xi * g2, xi * xi * xi * g3];
            Matrix4::new(
                f[0],
                f[1],
                f[2],
                f[3], //
                z * f[3],
                f[0],
                f[1],
                f[2], //
                z * f[2],
                z * f[3],
                f[0],
                f[1], //
                z * f[1],
                z * f[2],
                z * f[3],
                f[0],
            )
        }
        Regime::Oscillating { x } => {
            let (s, c) = (x * xi).sin_cos();
            let e1 = (-x * xi).exp();
            let e2 = (-x * (1.0 - xi)).exp();
            let (x2, x3) = (x * x, x * x * x);
            Matrix4::new(
                c,
                s,
                e1,
                e2, //
                -x * s,
                x * c,
                -x * e1,
                x * e2, //
                -x2 * c,
                -x2 * s,
                x2 * e1,
                x2 * e2, //
                x3 * s,
                -x3 * c,
                -x3 * e1,
                x3 * e2,
            )
        }
        Regime::Decaying { y } => {
            let u = y * xi;
            let v = y * (1.0 - xi);
            let (su, cu) = u.sin_cos();
            let (sv, cv) = v.sin_cos();
            let e1 = (-u).exp();
            let e2 = (-v).exp();
            let (y2, y3) = (y * y, y * y * y);
            Matrix4::new(
                e1 * cu,
                e1 * su,
                e2 * cv,
                e2 * sv, //
                -y * e1 * (cu + su),
                y * e1 * (cu - su),
                y * e2 * (cv + sv),
                y * e2 * (sv - cv), //
                2.0 * y2 * e1 * su,
                -2.0 * y2 * e1 * cu,
                2.0 * y2 * e2 * sv,
                -2.0 * y2 * e2 * cv, //
                2.0 * y3 * e1 * (cu - su),
                2.0 * y3 * e1 * (cu + su),
                2.0 * y3 * e2 * (sv - cv),
                -2.0 * y3 * e2 * (cv + sv),
            )
        }
    }
}

impl MemberField {
    /// Field of a member at z with scaled end values u = [w(0)/l, θ(0), w(l)/l, θ(l)].
    ///
    /// Series: the left-end forces come from the member's own stiffness rows, then the transfer functions carry the
    /// state. Closed-form branches: the four end values fix the basis coefficients (the 4×4 system is singular only
    /// at a clamped–clamped frequency of the member, which the member-length bound keeps out of the searched band).
    pub fn new(z: f64, u: [f64; 4]) -> Option<Self> {
        let regime = Regime::of(z);
        let a = match regime {
            Regime::Series { .. } => {
                let (v0, minus_m0) = regime.stiffness().0.left_forces(&u);
                [u[0], u[1], -minus_m0, v0]
            }
            _ => {
                let b0 = basis(regime, 0.0);
                let b1 = basis(regime, 1.0);
                let m = Matrix4::from_fn(|i, j| match i {
                    0 => b0[(0, j)],
                    1 => b0[(1, j)],
                    2 => b1[(0, j)],
                    _ => b1[(1, j)],
                });
                let sol = m.lu().solve(&Vector4::from(u))?;
                [sol[0], sol[1], sol[2], sol[3]]
            }
        };
        Some(MemberField { regime, a })
    }

    /// Scaled [W, W′, W″, W‴] at ξ ∈ [0, 1]; physical [w, θ, M, V] = [lW, W′, EI W″/l, EI W‴/l²].
    pub fn at(&self, xi: f64) -> Vector4<f64> {
        basis(self.regime, xi) * Vector4::from(self.a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::beam::dsm::{PieceProps, piece_stiffness};

    fn close(a: f64, b: f64, scale: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * scale
    }

    /// Member matrix from the closed forms vs the matrix-exponential piece of the general path, on both branches,
    /// at the series/closed-form switch and at the branch point ω² = k/ρA.
    #[test]
    fn closed_forms_match_the_matrix_exponential() {
        let (ei, rho_a, l) = (568.0, 1.289, 0.05);
        let props = |k: f64| PieceProps { ei, rho_a, rho_i: 0.0, shear_flex: 0.0, k };
        // z values spanning every regime; the piece exponential is trustworthy for |z| up to ~100 (entries ≤ e^{3.2})
        for &z in &[0.0, 1e-9, -1e-9, 0.5, -0.5, 5.06, 5.07, -5.06, -5.07, 20.0, -20.0, 60.0, -60.0, 150.0, 240.0] {
            // k large enough that every negative z is a real ω (ρAω² = k + z EI/l⁴ > 0)
            let k = 1.0e11;
            let w2 = (z * ei / l.powi(4) + k) / rho_a;
            let (coeffs, j0) = Regime::of(z).stiffness();
            assert_eq!(j0, 0);
            let mine = coeffs.physical(ei, l);
            let reference = piece_stiffness(&props(k), w2.sqrt(), l).unwrap();
            let scale = reference.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            for (a, b) in mine.iter().zip(reference.iter()) {
                assert!(close(*a, *b, scale, 1e-12), "z {z}: {a} vs {b} (scale {scale})");
            }
        }
    }

    #[test]
    fn static_member_is_textbook_and_mass_is_consistent_mass() {
        let (c, _) = Regime::of(0.0).stiffness();
        let k = c.physical(1.0, 1.0);
        let expect = [[12.0, 6.0, -12.0, 6.0], [6.0, 4.0, -6.0, 2.0], [-12.0, -6.0, 12.0, -6.0], [6.0, 2.0, -6.0, 4.0]];
        for i in 0..4 {
            for j in 0..4 {
                assert!((k[(i, j)] - expect[i][j]).abs() < 1e-13, "{i}{j}");
            }
        }
        // the first-order term of the exact stiffness in ω² is the consistent (Hermite) mass matrix
        let m = mass_matrix(0.0, 420.0, 1.0);
        let cm = [
            [156.0, 22.0, 54.0, -13.0],
            [22.0, 4.0, 13.0, -3.0],
            [54.0, 13.0, 156.0, -22.0],
            [-13.0, -3.0, -22.0, 4.0],
        ];
        for i in 0..4 {
            for j in 0..4 {
                assert!((m[(i, j)] - cm[i][j]).abs() < 1e-11, "{i}{j}: {}", m[(i, j)]);
            }
        }
    }

    /// The complex-step mass against a central difference of the real stiffness, on every regime.
    #[test]
    fn mass_matrix_is_the_frequency_derivative() {
        for &z in &[-3.0e4, -400.0, -30.0, -2.0, 0.0, 3.0, 30.0, 200.0, 2000.0, 3.0e4] {
            let m = mass_matrix(z, 1.0, 1.0);
            let dz = 1e-6 * f64::abs(z).max(1.0);
            let kp = Regime::of(z + dz).stiffness().0.physical(1.0, 1.0);
            let km = Regime::of(z - dz).stiffness().0.physical(1.0, 1.0);
            let fd = -(kp - km) / (2.0 * dz);
            let scale = fd.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            for (a, b) in m.iter().zip(fd.iter()) {
                assert!((a - b).abs() < 1e-6 * scale, "z {z}: {a} vs {b}");
            }
        }
    }

    /// J0 by the closed-form count equals a brute-force count of sign changes of cos x cosh x − 1.
    #[test]
    fn clamped_clamped_count_matches_root_scan() {
        let roots: Vec<f64> = {
            let g = |x: f64| x.cos() - 1.0 / x.cosh();
            let mut r = Vec::new();
            let mut a = 0.1;
            while a < 40.0 {
                let b = a + 1e-3;
                if g(a) * g(b) < 0.0 {
                    let (mut lo, mut hi) = (a, b);
                    for _ in 0..60 {
                        let m = 0.5 * (lo + hi);
                        if g(lo) * g(m) <= 0.0 { hi = m } else { lo = m }
                    }
                    r.push(0.5 * (lo + hi));
                }
                a = b;
            }
            r
        };
        assert!((roots[0] - 4.730_040_744_862_704).abs() < 1e-9);
        for i in 0..4000 {
            let x = 1.6 + i as f64 * 0.0097;
            let z = x.powi(4);
            let (_, j0) = Regime::of(z).stiffness();
            let brute = roots.iter().filter(|&&r| r < x).count();
            assert_eq!(j0, brute, "x = {x}");
        }
        // just either side of the first roots
        for &r in &roots[..6] {
            assert_eq!(
                Regime::Oscillating { x: r * (1.0 - 1e-9) }.stiffness().1,
                roots.iter().filter(|&&q| q < r * (1.0 - 1e-9)).count()
            );
            assert_eq!(
                Regime::Oscillating { x: r * (1.0 + 1e-9) }.stiffness().1,
                roots.iter().filter(|&&q| q < r * (1.0 + 1e-9)).count()
            );
        }
    }

    /// The field reproduces its end values and satisfies W'''' = zW (checked through W‴′ by a difference).
    #[test]
    fn member_field_meets_its_end_values() {
        for &z in &[-1.0e6, -300.0, -4.0, 0.0, 3.0, 60.0, 250.0] {
            let u = [0.3, -1.2, 0.7, 0.4];
            let f = MemberField::new(z, u).unwrap();
            let (a, b) = (f.at(0.0), f.at(1.0));
            for (x, y) in [(a[0], u[0]), (a[1], u[1]), (b[0], u[2]), (b[1], u[3])] {
                assert!((x - y).abs() < 1e-12 * (1.0 + f64::abs(z)).sqrt(), "z {z}: {x} vs {y}");
            }
            // end forces agree with the member's stiffness rows
            let (v0, minus_m0) = Regime::of(z).stiffness().0.left_forces(&u);
            let scale = 1.0 + f64::abs(z).powf(0.75);
            assert!((a[3] - v0).abs() < 1e-10 * scale, "z {z}: V {} vs {v0}", a[3]);
            assert!((a[2] + minus_m0).abs() < 1e-10 * scale, "z {z}: M {} vs {}", a[2], -minus_m0);
            let (xi, h) = (0.4, 1e-4);
            let d4 = (f.at(xi + h)[3] - f.at(xi - h)[3]) / (2.0 * h);
            let w = f.at(xi)[0];
            assert!((d4 - z * w).abs() < 1e-5 * (1.0 + f64::abs(z)) * (1.0 + w.abs()), "z {z}: {d4} vs {}", z * w);
        }
    }
}
