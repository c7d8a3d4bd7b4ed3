//! Small statistics kernels: median, ordinary least-squares line with standard errors,
//! Student-t tail probabilities and quantiles.
//!
//! Why hand-written: the allowed dependency set has no statistics crate, and only these few
//! functions are needed (the amplitude-dependent-damping verdict is a t-test on a regression
//! slope). The incomplete beta function uses the continued fraction of Numerical Recipes
//! (Lentz's method) and `ln Γ` the Lanczos approximation (g = 7, 9 terms), both accurate to
//! ~1e-14 relative, far below what a significance verdict needs.

use super::error::SignalError;

/// Median of a slice (average of the two middle values for even lengths); `None` if empty or
/// if any value is NaN.
pub fn median(values: &[f64]) -> Option<f64> {
    if values.is_empty() || values.iter().any(|v| v.is_nan()) {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    Some(if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) })
}

/// Linear-interpolated quantile `p` in [0, 1] of an ascending slice (between order statistics, "type 7"; 0 for
/// an empty slice).
pub fn quantile_sorted(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let x = p * (v.len() - 1) as f64;
    let i = x.floor() as usize;
    let t = x - i as f64;
    if i + 1 < v.len() { v[i] * (1.0 - t) + v[i + 1] * t } else { v[i] }
}

/// Median and the normal-consistent median absolute deviation about it (1.4826 · MAD, the standard deviation of
/// Gaussian data, robust to a decay or a hit in the record); `None` if empty or if any value is NaN.
pub fn median_mad(values: &[f64]) -> Option<(f64, f64)> {
    let m = median(values)?;
    let dev: Vec<f64> = values.iter().map(|v| (v - m).abs()).collect();
    Some((m, 1.4826 * median(&dev)?))
}

/// Arithmetic mean; 0 for an empty slice is never returned, `None` instead.
pub fn mean(values: &[f64]) -> Option<f64> {
    if values.is_empty() { None } else { Some(values.iter().sum::<f64>() / values.len() as f64) }
}

/// Root mean square; `None` for an empty slice.
pub fn rms(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        None
    } else {
        Some((values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt())
    }
}

/// Result of an ordinary least-squares fit `y = intercept + slope x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearFit {
    pub intercept: f64,
    pub slope: f64,
    /// Standard error of the slope, `s / sqrt(Sxx)`.
    pub slope_std_error: f64,
    pub intercept_std_error: f64,
    /// Residual standard deviation `s = sqrt(RSS / (n - 2))`.
    pub residual_std: f64,
    pub r_squared: f64,
    pub n: usize,
}

impl LinearFit {
    /// Degrees of freedom of the residuals.
    pub fn dof(&self) -> f64 {
        self.n as f64 - 2.0
    }
}

/// Ordinary least-squares straight line through `(x, y)`. Needs ≥ 3 points and x not constant.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Result<LinearFit, SignalError> {
    let n = x.len();
    if n != y.len() {
        return Err(SignalError::Numerical {
            what: "linear fit",
            reason: format!("{} x values but {} y values", n, y.len()),
        });
    }
    if n < 3 {
        return Err(SignalError::Numerical { what: "linear fit", reason: format!("{n} points, at least 3 needed") });
    }
    let nf = n as f64;
    let mx = x.iter().sum::<f64>() / nf;
    let my = y.iter().sum::<f64>() / nf;
    let mut sxx = 0.0;
    let mut sxy = 0.0;
    let mut syy = 0.0;
    for (xi, yi) in x.iter().zip(y) {
        let dx = xi - mx;
        let dy = yi - my;
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if !super::error::positive(sxx) || !sxx.is_finite() || !syy.is_finite() {
        return Err(SignalError::Numerical {
            what: "linear fit",
            reason: "x values are constant or not finite".into(),
        });
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let rss = (syy - slope * sxy).max(0.0);
    let s2 = rss / (nf - 2.0);
    let s = s2.sqrt();
    let r_squared = if syy > 0.0 { 1.0 - rss / syy } else { 1.0 };
    Ok(LinearFit {
        intercept,
        slope,
        slope_std_error: (s2 / sxx).sqrt(),
        intercept_std_error: (s2 * (1.0 / nf + mx * mx / sxx)).sqrt(),
        residual_std: s,
        r_squared,
        n,
    })
}

/// `ln Γ(x)` for x > 0 (Lanczos, g = 7).
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection formula keeps the approximation in its accurate range.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Continued fraction for the incomplete beta function (Lentz).
fn beta_continued_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let qab = a + b;
    let qap = a + 1.0;
    let qam = a - 1.0;
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// Regularised incomplete beta function `I_x(a, b)`, x in [0, 1].
pub fn regularized_incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_continued_fraction(a, b, x) / a
    } else {
        1.0 - front * beta_continued_fraction(b, a, 1.0 - x) / b
    }
}

/// Two-sided p-value `P(|T| ≥ |t|)` of Student's t with `dof` degrees of freedom.
pub fn student_t_two_sided_p(t: f64, dof: f64) -> f64 {
    if !t.is_finite() {
        return 0.0;
    }
    regularized_incomplete_beta(0.5 * dof, 0.5, dof / (dof + t * t))
}

/// Quantile `q` with `P(T ≤ q) = p` of Student's t (bisection on the CDF; p in (0, 1)).
pub fn student_t_quantile(p: f64, dof: f64) -> f64 {
    let cdf = |t: f64| {
        let tail = 0.5 * student_t_two_sided_p(t, dof);
        if t >= 0.0 { 1.0 - tail } else { tail }
    };
    let (mut lo, mut hi) = (-1e3, 1e3);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_rms() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&[]), None);
        assert!((rms(&[3.0, -3.0]).unwrap() - 3.0).abs() < 1e-15);
        // one outlier moves neither: deviations 2, 1, 0, 1, 97 about 3 have median 1
        let (m, s) = median_mad(&[1.0, 2.0, 3.0, 4.0, 100.0]).unwrap();
        assert_eq!(m, 3.0);
        assert!((s - 1.4826).abs() < 1e-15);
        assert_eq!(median_mad(&[1.0, f64::NAN]), None);
    }

    #[test]
    fn linear_fit_known_line() {
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|v| 2.0 + 0.5 * v).collect();
        let fit = linear_fit(&x, &y).unwrap();
        assert!((fit.slope - 0.5).abs() < 1e-12);
        assert!((fit.intercept - 2.0).abs() < 1e-12);
        assert!(fit.slope_std_error < 1e-6);
        assert!(linear_fit(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).is_err());
    }

    #[test]
    fn student_t_known_values() {
        // t_{0.975, 10} = 2.228138852 (tables).
        let q = student_t_quantile(0.975, 10.0);
        assert!((q - 2.228_138_852).abs() < 1e-6, "{q}");
        // Two-sided p of t = 2.228 with 10 dof is 0.05.
        let p = student_t_two_sided_p(2.228_138_852, 10.0);
        assert!((p - 0.05).abs() < 1e-7, "{p}");
        // Large dof approaches the normal: t_{0.975} -> 1.959964.
        assert!((student_t_quantile(0.975, 1e6) - 1.959_964).abs() < 1e-4);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
    }
}
