//! Numerics of forced responses that are not the solver: statistics of an ensemble, ball trajectory classes, and the
//! resonance peak of a swept FRF with its equivalent damping (thesis Eq. 52) — pure functions the jobs call.

use super::impact::BallStats;

/// Mean, median, standard deviation (n − 1), min and max of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    pub mean: f64,
    pub median: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
    pub n: usize,
}

impl Stats {
    pub fn of(v: &[f64]) -> Stats {
        let n = v.len();
        if n == 0 {
            return Stats::default();
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        let median = if n % 2 == 1 { s[n / 2] } else { 0.5 * (s[n / 2 - 1] + s[n / 2]) };
        let var = if n > 1 { v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64 } else { 0.0 };
        Stats { mean, median, std: var.sqrt(), min: s[0], max: s[n - 1], n }
    }
}

/// Ball trajectory classes 1–4 of the thesis's Table 8, by impact rate per forcing period λ in the measured
/// window and contact fraction φ (our criterion; the thesis describes the classes only qualitatively):
/// 1 "collides continuously" λ ≥ 1 or φ ≥ 0.3; 2 fewer, 0.3 ≤ λ < 1; 3 even fewer, 0.05 ≤ λ < 0.3; 4 few, λ < 0.05.
pub fn trajectory_class(stats: &BallStats, measured_periods: f64) -> u8 {
    let rate = stats.impacts_measured as f64 / measured_periods.max(1e-12);
    if rate >= 1.0 || stats.contact_fraction >= 0.3 {
        1
    } else if rate >= 0.3 {
        2
    } else if rate >= 0.05 {
        3
    } else {
        4
    }
}

/// The resonance peak of a swept FRF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    pub gain: f64,
    pub frequency_ratio: f64,
    /// From Eq. (52): |G|max = 1/(2ζ√(1−ζ²)).
    pub zeta_eq: f64,
    /// Bootstrap standard error of ζ_eq over ensemble members (`None` for one member / the standard bar).
    pub zeta_eq_std: Option<f64>,
    /// Half-power bandwidth ζ ≈ (Ω2 − Ω1)/(2Ω_peak) when both −3 dB points lie inside the sweep.
    pub half_power_zeta: Option<f64>,
    /// Peak gain and ratio of the largest grid point.
    pub grid_gain: f64,
    pub grid_frequency_ratio: f64,
    /// `true` when the peak is the vertex of the SDOF fit 1/|G|² = a Ω⁴ + b Ω² + c, `false` for the grid maximum.
    pub fitted: bool,
}

/// ζ from Eq. (52) inverted: ζ² = (1 − √(1 − 1/G²))/2.
pub fn zeta_from_gain(g: f64) -> f64 {
    if g <= 1.0 {
        return std::f64::consts::FRAC_1_SQRT_2;
    }
    ((1.0 - (1.0 - 1.0 / (g * g)).sqrt()) / 2.0).sqrt()
}

/// Peak of |G|(Ω): the vertex of a least-squares fit of 1/|G|² as a quadratic in Ω² over the contiguous points
/// around the maximum with |G| ≥ |G|max/2 (exact for an SDOF), falling back to the grid maximum.
pub fn find_peak(ratios: &[f64], gains: &[f64]) -> Peak {
    let n = ratios.len();
    let (imax, &gmax) = gains.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap_or((0, &0.0));
    let grid = Peak {
        gain: gmax,
        frequency_ratio: ratios.get(imax).copied().unwrap_or(1.0),
        zeta_eq: zeta_from_gain(gmax),
        zeta_eq_std: None,
        half_power_zeta: None,
        grid_gain: gmax,
        grid_frequency_ratio: ratios.get(imax).copied().unwrap_or(1.0),
        fitted: false,
    };
    if n < 3 || gmax <= 0.0 {
        return grid;
    }
    let (mut lo, mut hi) = (imax, imax);
    while lo > 0 && gains[lo - 1] >= 0.5 * gmax {
        lo -= 1;
    }
    while hi + 1 < n && gains[hi + 1] >= 0.5 * gmax {
        hi += 1;
    }
    while hi - lo < 2 {
        lo = lo.saturating_sub(1);
        if hi - lo < 2 && hi + 1 < n {
            hi += 1;
        }
        if lo == 0 && hi + 1 == n {
            break;
        }
    }
    if hi - lo < 2 {
        return grid;
    }
    // least squares of y = 1/G² on u = Ω² (centred for conditioning)
    let us: Vec<f64> = (lo..=hi).map(|i| ratios[i] * ratios[i]).collect();
    let ys: Vec<f64> = (lo..=hi).map(|i| 1.0 / (gains[i] * gains[i])).collect();
    let u0 = us.iter().sum::<f64>() / us.len() as f64;
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for (u, y) in us.iter().zip(&ys) {
        let x = u - u0;
        let row = nalgebra::Vector3::new(x * x, x, 1.0);
        ata += row * row.transpose();
        atb += row * *y;
    }
    let Some(coef) = ata.lu().solve(&atb) else { return grid };
    let (a, b, c) = (coef[0], coef[1], coef[2]);
    if a <= 0.0 {
        return grid;
    }
    let xv = -b / (2.0 * a);
    let yv = c - b * b / (4.0 * a);
    let uv = xv + u0;
    if yv <= 0.0 || uv < us[0] || uv > us[us.len() - 1] {
        return grid;
    }
    let g = 1.0 / yv.sqrt();
    let ratio = uv.sqrt();
    // half-power: a x² + b x + c = 2 yv
    let disc = b * b - 4.0 * a * (c - 2.0 * yv);
    let half_power_zeta = if disc > 0.0 {
        let (x1, x2) = ((-b - disc.sqrt()) / (2.0 * a), (-b + disc.sqrt()) / (2.0 * a));
        let (u1, u2) = (x1 + u0, x2 + u0);
        let (r_first, r_last) = (ratios[0] * ratios[0], ratios[n - 1] * ratios[n - 1]);
        (u1 > 0.0 && u1 >= r_first && u2 <= r_last).then(|| (u2.sqrt() - u1.sqrt()) / (2.0 * ratio))
    } else {
        None
    };
    Peak {
        gain: g,
        frequency_ratio: ratio,
        zeta_eq: zeta_from_gain(g),
        zeta_eq_std: None,
        half_power_zeta,
        grid_gain: gmax,
        grid_frequency_ratio: ratios[imax],
        fitted: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |G| of a viscous SDOF, normalised by its static deflection.
    fn sdof_gain(r: f64, zeta: f64) -> f64 {
        1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt()
    }

    #[test]
    fn zeta_from_gain_inverts_eq_52() {
        for zeta in [0.002f64, 0.01, 0.05, 0.2, 0.5] {
            let g = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
            assert!((zeta_from_gain(g) - zeta).abs() < 1e-12 * zeta.max(1e-3), "ζ = {zeta}");
        }
        assert_eq!(zeta_from_gain(0.5), std::f64::consts::FRAC_1_SQRT_2, "no resonance: the critical bound");
    }

    #[test]
    fn the_peak_of_an_exact_sdof_frf_is_found_between_grid_points() {
        let zeta = 0.02;
        let ratios: Vec<f64> = (0..41).map(|i| 0.9 + 0.005 * i as f64).collect();
        let gains: Vec<f64> = ratios.iter().map(|r| sdof_gain(*r, zeta)).collect();
        let p = find_peak(&ratios, &gains);
        assert!(p.fitted);
        // 1/|G|² is exactly quadratic in Ω², so the vertex is the true peak: Ω/ω = √(1 − 2ζ²)
        assert!((p.frequency_ratio - (1.0 - 2.0 * zeta * zeta).sqrt()).abs() < 1e-9, "{}", p.frequency_ratio);
        assert!((p.zeta_eq - zeta).abs() < 1e-9, "{}", p.zeta_eq);
        let hp = p.half_power_zeta.expect("both -3 dB points inside the sweep");
        assert!((hp - zeta).abs() < 0.05 * zeta, "half power {hp}");
        assert!(p.grid_gain <= p.gain);
    }

    #[test]
    fn too_few_points_fall_back_to_the_grid_maximum() {
        let p = find_peak(&[0.9, 1.0], &[3.0, 5.0]);
        assert!(!p.fitted);
        assert_eq!((p.gain, p.frequency_ratio), (5.0, 1.0));
    }

    #[test]
    fn stats_of_a_sample() {
        let s = Stats::of(&[3.0, 1.0, 2.0, 4.0]);
        assert_eq!((s.mean, s.median, s.min, s.max, s.n), (2.5, 2.5, 1.0, 4.0, 4));
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(Stats::of(&[]), Stats::default());
    }

    #[test]
    fn trajectory_classes_follow_the_impact_rate() {
        let b = |impacts: u64, contact_fraction: f64| BallStats {
            impacts_measured: impacts,
            contact_fraction,
            ..Default::default()
        };
        assert_eq!(trajectory_class(&b(600, 0.0), 600.0), 1);
        assert_eq!(trajectory_class(&b(0, 0.5), 600.0), 1);
        assert_eq!(trajectory_class(&b(300, 0.0), 600.0), 2);
        assert_eq!(trajectory_class(&b(60, 0.0), 600.0), 3);
        assert_eq!(trajectory_class(&b(10, 0.0), 600.0), 4);
    }
}
