//! Root search shared by both exact modal paths: per mode, bisection on the Wittrick–Williams count until the bracket
//! holds that mode alone and no member (piece) pole, then Brent's method on det K inside it.
//!
//! Why one routine: the fast path ([`super::fast`]) and the general path ([`super::modal`] on [`super::dsm`]'s
//! matrix-exponential pieces) differ only in how K(ω) is built. On both, the count is exact, and inside an isolating
//! bracket det K is analytic with one simple zero whose sign is the count's parity (the general path's pieces are
//! short enough that they have no pole in the band, J0 = 0). Pure count bisection to 1.4e-14 costs ~47 evaluations
//! per mode; isolation plus Brent costs a few counts for all modes together plus ~8–12 per mode.

use super::BeamError;

/// One Wittrick–Williams evaluation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Count {
    /// natural frequencies strictly below ω: J0 + negative pivots
    pub count: usize,
    pub j0: usize,
    pub negative: usize,
    pub log_abs_det: f64,
    pub min_relative_pivot: f64,
}

impl Count {
    /// det K scaled by e^{−reference}: the sign is the pivots' parity.
    pub(crate) fn scaled_det(&self, reference: f64) -> f64 {
        let m = (self.log_abs_det - reference).clamp(-700.0, 700.0).exp();
        if self.negative % 2 == 1 { -m } else { m }
    }
}

/// Relative bracket width in ω at which both paths stop (~1.4e-14).
pub(crate) const REL_TOL: f64 = 4.0 * f64::EPSILON * 16.0;

/// The lowest `n_modes` natural frequencies [rad/s] in [0, `omega_hi`] from the counts there (`zero`, `top`) to
/// [`REL_TOL`]: the entry point both paths call.
pub(crate) fn lowest_modes<F>(
    n_modes: usize,
    zero: Count,
    omega_hi: f64,
    top: Count,
    evaluations: &mut usize,
    eval: F,
) -> Result<Vec<f64>, BeamError>
where
    F: FnMut(f64) -> Result<Count, BeamError>,
{
    let lo = End { omega: 0.0, at: zero };
    let hi = End { omega: omega_hi, at: top };
    isolate_and_solve(n_modes, lo, hi, REL_TOL, evaluations, eval)
}

/// Bracket end: ω with its evaluation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct End {
    pub omega: f64,
    pub at: Count,
}

/// The lowest `n_modes` natural frequencies [rad/s] between `lo0` (count 0, usually ω = 0) and `hi0` (count ≥
/// `n_modes`), to relative width `rel_tol`; `eval` is the count at ω and `evaluations` counts its calls.
fn isolate_and_solve<F>(
    n_modes: usize,
    lo0: End,
    hi0: End,
    rel_tol: f64,
    evaluations: &mut usize,
    mut eval: F,
) -> Result<Vec<f64>, BeamError>
where
    F: FnMut(f64) -> Result<Count, BeamError>,
{
    let mut lo = vec![lo0; n_modes];
    let mut hi = vec![hi0; n_modes];
    let mut omegas = Vec::with_capacity(n_modes);
    for j in 0..n_modes {
        // bisect on the count until [lo, hi] holds mode j alone and no member pole
        loop {
            let (l, h) = (lo[j], hi[j]);
            if l.at.count == j && h.at.count == j + 1 && l.at.j0 == h.at.j0 {
                break;
            }
            if h.omega - l.omega <= rel_tol * h.omega {
                break;
            }
            let mid = if l.omega == 0.0 {
                0.25 * h.omega
            } else if h.omega > 2.0 * l.omega {
                (l.omega * h.omega).sqrt()
            } else {
                0.5 * (l.omega + h.omega)
            };
            let at = eval(mid)?;
            *evaluations += 1;
            let e = End { omega: mid, at };
            for m in 0..n_modes {
                if at.count > m {
                    if mid < hi[m].omega {
                        hi[m] = e;
                    }
                } else if mid > lo[m].omega {
                    lo[m] = e;
                }
            }
        }
        let (l, h) = (lo[j], hi[j]);
        let omega = if l.at.count == j && h.at.count == j + 1 && l.at.j0 == h.at.j0 {
            let (omega, above) = brent(&mut eval, l, h, rel_tol, evaluations)?;
            for bracket in lo.iter_mut().skip(j + 1) {
                if above.omega > bracket.omega {
                    *bracket = above;
                }
            }
            omega
        } else {
            // a double root, or a mode exactly on a member pole: the count alone has resolved it
            0.5 * (l.omega + h.omega)
        };
        omegas.push(omega);
    }
    Ok(omegas)
}

/// Brent's method (Brent 1973, `zeroin`) in s = ω² on det K over a bracket holding one mode and no member (piece) pole.
///
/// In such a bracket det K is analytic with one simple zero and its sign is (−1)^{s{K}}, i.e. the count's parity,
/// so the bracket Brent keeps is the count's bracket. Stops when it is narrower than `rel_tol` in ω. Returns the
/// root and the final bracket end above it (a valid lower end for the next mode).
fn brent<F>(eval: &mut F, lo: End, hi: End, rel_tol: f64, evaluations: &mut usize) -> Result<(f64, End), BeamError>
where
    F: FnMut(f64) -> Result<Count, BeamError>,
{
    let reference = lo.at.log_abs_det.max(hi.at.log_abs_det);
    let upper_sign = hi.at.scaled_det(reference) > 0.0;
    // (s, scaled det, evaluation)
    let mut a = (lo.omega * lo.omega, lo.at.scaled_det(reference), lo.at);
    let mut b = (hi.omega * hi.omega, hi.at.scaled_det(reference), hi.at);
    let mut c = a;
    let mut d = b.0 - a.0;
    let mut e = d;
    for _ in 0..200 {
        if (b.1 > 0.0) == (c.1 > 0.0) {
            c = a;
            d = b.0 - a.0;
            e = d;
        }
        if c.1.abs() < b.1.abs() {
            a = b;
            b = c;
            c = a;
        }
        // an s-space half-width rel_tol·s is an ω-space relative width rel_tol
        let tol1 = rel_tol * b.0.abs();
        let xm = 0.5 * (c.0 - b.0);
        if xm.abs() <= tol1 || b.1 == 0.0 {
            let above = if (b.1 > 0.0) == upper_sign { b } else { c };
            return Ok((b.0.sqrt(), End { omega: above.0.sqrt(), at: above.2 }));
        }
        let (fa, fb, fc) = (a.1, b.1, c.1);
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            // inverse quadratic interpolation, or the secant when only two points differ
            let s = fb / fa;
            let (mut p, mut q);
            if a.0 == c.0 {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b.0 - a.0) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * xm * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        let s_new = b.0 + if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        let at = eval(s_new.sqrt())?;
        *evaluations += 1;
        b = (s_new, at.scaled_det(reference), at);
    }
    Err(BeamError::Numerical { what: "root iteration did not converge", omega_rad_s: b.0.sqrt() })
}
