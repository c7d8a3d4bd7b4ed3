//! The noise floor of a record: the power spectral density of what a channel shows when nothing excites it,
//! measured from the record itself, and the significance threshold a spectral line must pass to count as a mode.
//!
//! **Estimator.** The channel is cut into Hann-windowed segments (50 % overlap, length `L` ≈ n/16, a power of two
//! between 64 and 4096 with at least 8 segments). In every frequency bin the *lower quartile* of the segments'
//! periodograms is taken and divided by the expected lower quartile of that many unit-exponential values (the
//! distribution the periodogram of Gaussian noise follows in every bin; ≈ ln(4/3) = 0.2877 for many segments); this
//! is the noise power in that bin. A decaying
//! structural response only adds power to the segments near the hit, so as long as the response has died out in a
//! quarter of the segments the quartile sees noise alone; a mode that rings through the whole record raises the
//! floor near its own frequency only, which makes the test there conservative, never optimistic. A 5-bin running
//! median smooths the estimate. A stationary tone (mains hum) is in every segment, but a narrow one is removed by
//! that median, so a tone can still pass the test below: tones are set apart afterwards by their behaviour in time
//! (present before the hit, no decay; `impact.rs`).
//!
//! **Normalisation.** `psd` is per sample: for any window `w` of length N over a stretch of this noise, the DFT bin
//! `X_k = Σ w_n x_n e^{−2πikn/N}` has `E|X_k|² = psd(f_k) · Σ w_n²` (exact for white noise, and for coloured noise
//! whose spectrum varies slowly over the window's bandwidth).
//!
//! **Significance test.** Under the null hypothesis "noise only", `z_k = |X_k|² / (psd(f_k) Σ w²)` is unit
//! exponential in every bin, and summed over `n` independent hits it is Gamma(n, 1). A line is significant when its
//! largest `z` exceeds the threshold `T` at which the *family-wise* false-alarm probability over all `M` bins
//! searched is `α`: `M · P(Gamma(n,1) > T) = α` ([`significance_threshold`]). With the defaults (α = 10⁻³ per record)
//! a record of pure noise yields a spurious mode once in a thousand records.

use super::error::{SignalError, check_finite, check_sample_rate};
use super::spectrum::real_fft;
use super::stats::quantile_sorted;

/// Noise power spectral density of a channel, on the segment grid.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseFloor {
    /// Bin frequencies of the segment grid [Hz].
    pub frequency_hz: Vec<f64>,
    /// Noise power per sample (see the module docs) in the channel's unit squared.
    pub psd: Vec<f64>,
    /// Segment length [samples].
    pub segment_len: usize,
    /// Number of segments the quartile was taken over.
    pub segments: usize,
}

/// Expected value of the interpolated sample quantile `p` of `n` unit-exponential values: the order statistics have
/// E[X₍ₖ₎] = Σ_{i<k} 1/(n − i) (Rényi), which for few segments lies well above the population quantile −ln(1 − p).
fn exponential_quantile_mean(n: usize, p: f64) -> f64 {
    if n == 0 {
        return 1.0;
    }
    let order = |k: usize| (0..k).map(|i| 1.0 / (n - i) as f64).sum::<f64>();
    let x = p * (n - 1) as f64;
    let i = x.floor() as usize;
    let t = x - i as f64;
    let a = order(i + 1);
    let b = if i + 2 <= n { order(i + 2) } else { a };
    a * (1.0 - t) + b * t
}

impl NoiseFloor {
    /// Noise power per sample at `frequency_hz` (log-linear interpolation on the segment grid, flat beyond it).
    pub fn at(&self, frequency_hz: f64) -> f64 {
        let f = &self.frequency_hz;
        if f.len() < 2 || frequency_hz <= f[0] {
            return self.psd.first().copied().unwrap_or(0.0);
        }
        let df = f[1] - f[0];
        let x = frequency_hz / df;
        let i = x.floor() as usize;
        if i + 1 >= f.len() {
            return self.psd[f.len() - 1];
        }
        let t = x - i as f64;
        let (a, b) = (self.psd[i].max(f64::MIN_POSITIVE), self.psd[i + 1].max(f64::MIN_POSITIVE));
        (a.ln() * (1.0 - t) + b.ln() * t).exp()
    }

    /// RMS of the noise in the channel's unit (the square root of the mean floor over the grid).
    pub fn rms(&self) -> f64 {
        if self.psd.is_empty() {
            return 0.0;
        }
        // Σ_k |X_k|² over the two-sided spectrum = N Σ x² ⇒ σ² = mean over bins of psd.
        let n = self.psd.len();
        let inner: f64 = self.psd[1..n - 1].iter().sum::<f64>() * 2.0 + self.psd[0] + self.psd[n - 1];
        (inner / (2 * (n - 1)) as f64).sqrt()
    }
}

/// Segment length for a record of `n` samples: ≈ n/16, a power of two in [64, 4096], keeping ≥ 8 segments.
pub fn segment_length(n: usize) -> usize {
    let mut l = (n / 16).max(64).next_power_of_two().min(4096);
    while l > 64 && 2 * n / l < 9 {
        l /= 2;
    }
    l
}

/// Estimates the noise floor of `x` (one channel, any unit) sampled at `sample_rate_hz`.
// the running median reads a window of `raw` around each k: an index loop says that most plainly
#[allow(clippy::needless_range_loop)]
pub fn noise_floor(x: &[f64], sample_rate_hz: f64) -> Result<NoiseFloor, SignalError> {
    check_sample_rate(sample_rate_hz)?;
    check_finite("noise floor input", x)?;
    let n = x.len();
    if n < 128 {
        return Err(SignalError::TooFewSamples {
            channel: "noise floor input".into(),
            found: n,
            min: 128,
            purpose: "a noise-floor estimate",
        });
    }
    let l = segment_length(n);
    let hop = l / 2;
    let w: Vec<f64> = (0..l).map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / l as f64).cos()).collect();
    let sum_w2: f64 = w.iter().map(|v| v * v).sum();
    let bins = l / 2 + 1;
    let mut per_bin: Vec<Vec<f64>> = vec![Vec::new(); bins];
    let mut start = 0;
    let mut segments = 0;
    while start + l <= n {
        let seg = &x[start..start + l];
        let mean = seg.iter().sum::<f64>() / l as f64;
        let xw: Vec<f64> = seg.iter().zip(&w).map(|(v, wi)| (v - mean) * wi).collect();
        for (k, c) in real_fft(&xw, l).iter().enumerate() {
            per_bin[k].push(c.norm_sqr() / sum_w2);
        }
        segments += 1;
        start += hop;
    }
    let bias = exponential_quantile_mean(segments, 0.25);
    let raw: Vec<f64> = per_bin
        .iter_mut()
        .map(|v| {
            v.sort_by(f64::total_cmp);
            quantile_sorted(v, 0.25) / bias
        })
        .collect();
    // 5-bin running median; the DC bin (mean removed per segment) takes its neighbour's value.
    let mut psd = vec![0.0; bins];
    for k in 0..bins {
        let a = k.saturating_sub(2).max(1);
        let b = (k + 3).min(bins);
        let mut v: Vec<f64> = raw[a..b.max(a + 1)].to_vec();
        v.sort_by(f64::total_cmp);
        psd[k] = v[v.len() / 2];
    }
    let df = sample_rate_hz / l as f64;
    Ok(NoiseFloor { frequency_hz: (0..bins).map(|k| k as f64 * df).collect(), psd, segment_len: l, segments })
}

/// `P(Gamma(n, 1) > t)` = e^{−t} Σ_{k<n} t^k / k! (the upper tail of a sum of n unit exponentials).
pub fn gamma_upper_tail(n: usize, t: f64) -> f64 {
    if t <= 0.0 {
        return 1.0;
    }
    let mut term = 1.0;
    let mut sum = 1.0;
    for k in 1..n.max(1) {
        term *= t / k as f64;
        sum += term;
    }
    (-t).exp() * sum
}

/// The threshold `T` with `bins · P(Gamma(n, 1) > T) = alpha` (family-wise false-alarm probability `alpha` over
/// `bins` independent bins, `n` hits summed), found by bisection.
pub fn significance_threshold(alpha: f64, bins: usize, n: usize) -> f64 {
    let target = alpha / bins.max(1) as f64;
    let (mut lo, mut hi) = (0.0f64, 10.0f64);
    while gamma_upper_tail(n, hi) > target {
        hi *= 2.0;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if gamma_upper_tail(n, mid) > target { lo = mid } else { hi = mid }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
        // Box–Muller
        let u1: f64 = rng.random::<f64>().max(1e-300);
        let u2: f64 = rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    #[test]
    fn white_noise_floor_is_its_variance() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let sigma = 0.3;
        let x: Vec<f64> = (0..20_000).map(|_| sigma * gaussian(&mut rng)).collect();
        let nf = noise_floor(&x, 10_000.0).unwrap();
        let mean = nf.psd[2..nf.psd.len() - 2].iter().sum::<f64>() / (nf.psd.len() - 4) as f64;
        assert!((mean / (sigma * sigma) - 1.0).abs() < 0.05, "mean psd {mean} vs {}", sigma * sigma);
        assert!((nf.rms() / sigma - 1.0).abs() < 0.05, "rms {}", nf.rms());
    }

    #[test]
    fn a_decaying_burst_does_not_raise_the_floor() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let fs = 12_800.0;
        let x: Vec<f64> = (0..12_800)
            .map(|i| {
                let t = i as f64 / fs;
                let burst = if t > 0.01 {
                    50.0 * (-(t - 0.01) / 0.02).exp() * (2.0 * std::f64::consts::PI * 1000.0 * t).sin()
                } else {
                    0.0
                };
                burst + 0.01 * gaussian(&mut rng)
            })
            .collect();
        let nf = noise_floor(&x, fs).unwrap();
        let at = nf.at(1000.0);
        assert!(at < 3.0 * 1e-4, "floor at the burst frequency {at} vs noise 1e-4");
    }

    #[test]
    fn threshold_matches_the_exponential_tail() {
        // n = 1: T = ln(M / alpha)
        let t = significance_threshold(1e-3, 5000, 1);
        assert!((t - (5000.0f64 / 1e-3).ln()).abs() < 1e-9, "{t}");
        // n = 3: check the tail at the threshold
        let t3 = significance_threshold(1e-2, 1000, 3);
        assert!((gamma_upper_tail(3, t3) * 1000.0 / 1e-2 - 1.0).abs() < 1e-9);
    }
}
