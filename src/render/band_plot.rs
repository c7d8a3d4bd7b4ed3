//! The uncertainty band of a stability result drawn over its lobes (the `lobes` plot).

use super::chart::{Mark, Series, color, tick};
use crate::documents::stability::StabilityBandDoc;

/// A probability as a percentage label: 0.05 → "5 %".
fn percent(p: f64) -> String {
    format!("{} %", tick(100.0 * p))
}

/// The band of a stability result over the lobes: the Monte Carlo quantiles of the lowest and highest probability
/// as a shaded area and the middle one (the median with the default probabilities) as a line; depths × `k`.
pub(super) fn band_series(b: &StabilityBandDoc, k: f64) -> Vec<Series> {
    let n = &b.spindle_speed_rpm;
    let q = &b.monte_carlo_depth_m;
    let line = |i: usize| n.iter().zip(&q[i]).map(|(n, a)| (*n, a * k)).collect::<Vec<_>>();
    let mut out = Vec::new();
    if q.len() >= 2 {
        let (lo, hi) = (0, q.len() - 1);
        out.push(Series {
            label: format!(
                "limit {}–{} quantiles (Monte Carlo)",
                percent(b.probabilities[lo]),
                percent(b.probabilities[hi])
            ),
            points: line(lo),
            mark: Mark::Band(q[hi].iter().map(|a| a * k).collect()),
            color: color(3),
        });
    }
    if q.len() != 2 && !q.is_empty() {
        let mid = q.len() / 2;
        out.push(Series {
            label: format!("limit {} quantile (Monte Carlo)", percent(b.probabilities[mid])),
            points: line(mid),
            mark: Mark::Line(1),
            color: color(3),
        });
    }
    out
}
