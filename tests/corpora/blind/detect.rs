//! Detectability screening by the generator's own model (COARSE mesh for the effect and the clean model alike).
//!
//! The clean model (Euler–Bernoulli, declared bore and sensor mass, uniform bushing) has its modulus k re-fitted
//! to the effect model's in-band frequencies (every mode below 0.8 × the declared corner at every overhang; for
//! masses and the housing only modes whose modal constant is ≥ 1 % of the configuration's largest): Gauss–Newton
//! on ln k minimising Σ (ln f_effect − ln f_clean(k))², each effect mode matched to the nearest clean mode in ln f,
//! ln k kept within a factor 30 of the true k. The effect is kept if ≥ 2 residuals reach 0.3 %, or (masses) an
//! in-band modal constant (FRF peak at equal damping) changes by ≥ 25 %; chain effects: if the response channel's
//! extra transfer changes an in-band FRF peak by ≥ 25 %.

use super::chain::Extras;
use super::dmath as dm;
use super::fe::COARSE;
use super::model::{Effect, Rig, build, solve};
use serde_json::{Value, json};

pub const RES_MIN: f64 = 0.003;
pub const PEAK_MIN: f64 = 0.25;
pub const DAMP_MIN: f64 = 0.30;

/// In-band modes of one configuration: frequency [Hz], modal constant φ_s φ_h [1/kg].
struct Band {
    f: Vec<f64>,
    a: Vec<f64>,
}

/// In-band modes of one configuration. Modal constants are computed when `vectors` (else all count as
/// significant: the effects screened that way — bushing forms, Timoshenko — barely move the mode shapes).
fn band(rig: &Rig, effect: &Effect, ld: f64, truth: bool, k: f64, f_max: f64, vectors: bool) -> Result<Band, String> {
    let model = build(rig, effect, ld, truth, k);
    let modes = solve(&model, COARSE, vectors)?;
    let f = modes.freqs();
    let (zs, zh) = (model.length - rig.sensor_from_tip, model.length - rig.hammer_from_tip);
    let a: Vec<f64> = (0..f.len()).map(|i| if vectors { modes.v_at(i, zs) * modes.v_at(i, zh) } else { 1.0 }).collect();
    let amax = f.iter().zip(&a).filter(|(f, _)| **f < f_max).fold(0.0, |m: f64, (_, a)| m.max(a.abs()));
    let keep: Vec<usize> = (0..f.len()).filter(|&i| f[i] < f_max && a[i].abs() >= 0.01 * amax).collect();
    Ok(Band { f: keep.iter().map(|&i| f[i]).collect(), a: keep.iter().map(|&i| a[i]).collect() })
}

/// Number of clean modes tracked per configuration (far beyond any band).
const TRACK: usize = 24;
/// Grid step in ln k of the cached clean model.
const STEP: f64 = 0.25;
/// The re-fit searches ln k within ln k_true ± this (a factor 30 either way).
const SPAN: f64 = 3.4;

/// The clean model's ln f as a function of ln k, solved on a grid in ln k on demand and interpolated by cubic
/// Lagrange polynomials (smooth; error far below the 0.3 % threshold). Valid for one rig (one chain).
pub struct CleanCache {
    rig: Rig,
    lds: Vec<f64>,
    lk0: f64,
    grid: std::collections::BTreeMap<i64, Vec<Vec<f64>>>,
}

impl CleanCache {
    pub fn new(rig: &Rig, lds: &[f64]) -> CleanCache {
        CleanCache { rig: rig.clone(), lds: lds.to_vec(), lk0: dm::ln(rig.k_true), grid: Default::default() }
    }

    /// Clean frequencies [Hz] solved directly at ln k = lk (one mesh for all k, so smooth in k).
    pub fn exact(&self, lk: f64) -> Result<Vec<Vec<f64>>, String> {
        let mut v = Vec::new();
        for &ld in &self.lds {
            let mut m = build(&self.rig, &Effect::None, ld, false, dm::exp(lk));
            m.k_mesh = Some(4.0 * self.rig.k_true);
            v.push(solve(&m, COARSE, false)?.freqs().into_iter().take(TRACK).collect());
        }
        Ok(v)
    }

    fn node(&mut self, i: i64) -> Result<&Vec<Vec<f64>>, String> {
        if !self.grid.contains_key(&i) {
            let f = self.exact(self.lk0 + STEP * i as f64)?;
            self.grid.insert(i, f.into_iter().map(|c| c.into_iter().map(dm::ln).collect()).collect());
        }
        Ok(&self.grid[&i])
    }

    /// Clean frequencies [Hz] of every configuration at ln k = lk.
    pub fn freqs(&mut self, lk: f64) -> Result<Vec<Vec<f64>>, String> {
        let x = (lk - self.lk0) / STEP;
        let i = x.floor() as i64;
        let t = x - i as f64;
        let w = [
            -t * (t - 1.0) * (t - 2.0) / 6.0,
            (t + 1.0) * (t - 1.0) * (t - 2.0) / 2.0,
            -(t + 1.0) * t * (t - 2.0) / 2.0,
            (t + 1.0) * t * (t - 1.0) / 6.0,
        ];
        let mut out: Vec<Vec<f64>> = Vec::new();
        for (j, wj) in w.iter().enumerate() {
            let g = self.node(i - 1 + j as i64)?;
            if out.is_empty() {
                out = g.iter().map(|c| vec![0.0; c.len()]).collect();
            }
            for (o, c) in out.iter_mut().zip(g) {
                let n = o.len().min(c.len());
                o.truncate(n);
                for (a, b) in o.iter_mut().zip(c) {
                    *a += wj * b;
                }
            }
        }
        Ok(out.into_iter().map(|c| c.into_iter().map(dm::exp).collect()).collect())
    }
}

fn nearest_ln(f: f64, list: &[f64]) -> usize {
    let mut best = 0;
    for (i, g) in list.iter().enumerate() {
        if dm::ln(f / g).abs() < dm::ln(f / list[best]).abs() {
            best = i;
        }
    }
    best
}

fn matches(truth: &[Band], clean: &[Vec<f64>]) -> Vec<Vec<usize>> {
    truth.iter().zip(clean).map(|(b, c)| b.f.iter().map(|f| nearest_ln(*f, c)).collect()).collect()
}

/// One damped Gauss–Newton step in ln k (matching fixed at the start point): the improved ln k, or None.
fn gn_step(
    truth: &[Band],
    lk: f64,
    lk0: f64,
    max_step: f64,
    mut clean: impl FnMut(f64) -> Result<Vec<Vec<f64>>, String>,
) -> Result<Option<f64>, String> {
    let c0 = clean(lk)?;
    let m = matches(truth, &c0);
    let r = residuals(truth, &c0, &m);
    let cost: f64 = r.iter().map(|v| v * v).sum();
    let d = 0.01;
    let rd = residuals(truth, &clean(lk + d)?, &m);
    let jac: Vec<f64> = rd.iter().zip(&r).map(|(a, b)| (a - b) / d).collect();
    let jj: f64 = jac.iter().map(|v| v * v).sum();
    if jj < 1e-300 {
        return Ok(None);
    }
    let mut step = -(jac.iter().zip(&r).map(|(a, b)| a * b).sum::<f64>() / jj).clamp(-max_step, max_step);
    for _ in 0..8 {
        let next = (lk + step).clamp(lk0 - SPAN, lk0 + SPAN);
        let rn = residuals(truth, &clean(next)?, &m);
        if rn.iter().map(|v| v * v).sum::<f64>() < cost {
            return Ok(Some(next));
        }
        step *= 0.5;
    }
    Ok(None)
}

fn residuals(truth: &[Band], clean: &[Vec<f64>], matching: &[Vec<usize>]) -> Vec<f64> {
    let mut r = Vec::new();
    for ((b, c), m) in truth.iter().zip(clean).zip(matching) {
        for (f, &j) in b.f.iter().zip(m) {
            r.push(dm::ln(f / c[j]));
        }
    }
    r
}

/// Result of the screening.
pub struct Screen {
    pub detectable: bool,
    pub figure: Value,
}

/// Structural and chain effects. `f_band` = 0.8 × declared corner [Hz].
pub fn screen(
    rig: &Rig,
    effect: &Effect,
    lds: &[f64],
    f_band: f64,
    x: &Extras,
    cache: &mut CleanCache,
) -> Result<Screen, String> {
    let mass_like = matches!(effect, Effect::TipMass { .. } | Effect::SensorMass { .. } | Effect::Hollow { .. });
    let vectors = mass_like || matches!(effect, Effect::Housing { .. }) || !effect.structural();
    let truth: Vec<Band> =
        lds.iter().map(|&ld| band(rig, effect, ld, true, rig.k_true, f_band, vectors)).collect::<Result<_, _>>()?;
    let n_modes: usize = truth.iter().map(|b| b.f.len()).sum();
    if n_modes == 0 {
        return Ok(Screen { detectable: false, figure: json!({"in_band_modes": 0}) });
    }
    if !effect.structural() {
        // chain effect: the response channel's extra transfer at the in-band modes
        let mut worst: f64 = 0.0;
        for b in &truth {
            for f in &b.f {
                let mut h = 1.0;
                if let Some(r) = x.resonance {
                    h *= dm::cabs(r.at(*f));
                }
                if let Some(l) = x.extra {
                    h *= dm::cabs(l.at(*f));
                }
                worst = worst.max((h - 1.0).abs());
            }
        }
        return Ok(Screen {
            detectable: worst >= PEAK_MIN,
            figure: json!({
                "criterion": "max in-band FRF peak magnitude change by the response-channel transfer",
                "in_band_modes": n_modes,
                "max_peak_change": worst,
            }),
        });
    }
    // Gauss–Newton on x = ln k on the interpolated clean model, then polished on direct solves (the
    // interpolation is only good to ~1e-3 in higher modes, which veer as k changes)
    let lk0 = dm::ln(rig.k_true);
    let mut lk = lk0;
    for _ in 0..12 {
        match gn_step(&truth, lk, lk0, 2.0, |x| cache.freqs(x))? {
            Some(next) if (next - lk).abs() > 1e-5 => lk = next,
            Some(next) => {
                lk = next;
                break;
            }
            None => break,
        }
    }
    // The interpolated clean model is good to ~2e-5 in the lowest modes but only ~1e-3 in higher ones (they veer
    // as k changes): unless every residual is clear of the threshold by that much, finish with a Gauss–Newton step
    // on two direct solves, residuals linearised at that (small) step.
    let ci = cache.freqs(lk)?;
    let mut r = residuals(&truth, &ci, &matches(&truth, &ci));
    if r.iter().any(|v| (v.abs() - RES_MIN).abs() < 0.4 * RES_MIN) {
        let c0 = cache.exact(lk)?;
        let m = matches(&truth, &c0);
        let r0 = residuals(&truth, &c0, &m);
        let d = 0.01;
        let jac: Vec<f64> =
            residuals(&truth, &cache.exact(lk + d)?, &m).iter().zip(&r0).map(|(a, b)| (a - b) / d).collect();
        let jj: f64 = jac.iter().map(|v| v * v).sum();
        let step = if jj > 1e-300 {
            let st = -(jac.iter().zip(&r0).map(|(a, b)| a * b).sum::<f64>() / jj).clamp(-0.2, 0.2);
            (lk + st).clamp(lk0 - SPAN, lk0 + SPAN) - lk
        } else {
            0.0
        };
        lk += step;
        r = r0.iter().zip(&jac).map(|(a, j)| a + j * step).collect();
    }
    let cost: f64 = r.iter().map(|v| v * v).sum();
    let n_over = r.iter().filter(|v| v.abs() >= RES_MIN).count();
    let max_res = r.iter().fold(0.0, |a: f64, b| a.max(b.abs()));
    let mut peak_change: f64 = 0.0;
    if mass_like {
        for (b, &ld) in truth.iter().zip(lds) {
            let c = band(rig, &Effect::None, ld, false, dm::exp(lk), 2.0 * f_band, true)?;
            for (f, a) in b.f.iter().zip(&b.a) {
                let j = nearest_ln(*f, &c.f);
                if c.a[j].abs() > 0.0 {
                    peak_change = peak_change.max((a.abs() / c.a[j].abs() - 1.0).abs());
                }
            }
        }
    }
    let detectable = n_over >= 2 || (mass_like && peak_change >= PEAK_MIN);
    Ok(Screen {
        detectable,
        figure: json!({
            "criterion": if mass_like {
                "in-band ln f residuals after re-fitting k of the clean model; FRF peak (modal constant) change"
            } else {
                "in-band ln f residuals after re-fitting k of the clean model"
            },
            "in_band_modes": n_modes,
            "k_refit_n_m2": dm::exp(lk),
            "rms_ln_f_residual": (cost / r.len() as f64).sqrt(),
            "max_abs_ln_f_residual": max_res,
            "modes_with_residual_ge_0p3pct": n_over,
            "max_peak_change": if mass_like { json!(peak_change) } else { Value::Null },
        }),
    })
}
