//! Safe depth of cut at one spindle speed, and nearby speeds that allow deeper cuts.
//!
//! Semantics (decided here, relied on by CAM integration):
//! * `safe_depth_m = limit_depth_m / safety_factor`, with `limit_depth_m` the exact
//!   envelope value at the queried speed. The factor must be ≥ 1: a factor below 1 would
//!   recommend a depth beyond the stability limit and is refused, not clipped.
//! * `better_speeds` lists, inside the search range (default: the problem's range), the
//!   nearest stability-pocket peak (local maximum of the envelope, usually an exact lobe
//!   intersection) below and above the queried speed whose limit is deeper than at the
//!   queried speed, and the speed with the deepest limit in the whole search range. Each
//!   comes with its own safe depth (limit / safety factor). Pocket peaks are sharp: a CAM
//!   system should hold the spindle speed there to within its own tolerance, or back
//!   off towards the pocket, which the envelope in the diagram shows.

use super::envelope::{EnvelopePoint, build_envelope, limit_at_speed, local_maxima};
use super::error::{StabilityError, check_result, require_finite, require_positive};
use super::grid::ChatterGrid;
use super::model::{SpeedRange, StabilityProblem, validate_speed_range};

/// A safe-depth request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafeDepthQuery {
    /// Spindle speed (rev/min), inside the problem's speed range.
    pub spindle_speed_rpm: f64,
    /// Safety factor s ≥ 1: safe depth = limit / s.
    pub safety_factor: f64,
    /// Where to look for better speeds; `None` = the problem's speed range. Must lie
    /// inside the problem's range and contain the queried speed.
    pub search_range_rpm: Option<SpeedRange>,
}

/// Why a speed is suggested.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BetterSpeedKind {
    /// Nearest pocket peak below the queried speed with a deeper limit.
    NearestPeakBelow,
    /// Nearest pocket peak above the queried speed with a deeper limit.
    NearestPeakAbove,
    /// Deepest limit anywhere in the search range; omitted when that speed is already
    /// listed as a nearest peak (which is then also the deepest).
    DeepestInRange,
}

/// A speed that allows a deeper cut than the queried one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BetterSpeed {
    pub spindle_speed_rpm: f64,
    /// Stability limit there (m).
    pub limit_depth_m: f64,
    /// limit / safety factor (m).
    pub safe_depth_m: f64,
    pub lobe_index: u32,
    pub chatter_frequency_hz: f64,
    pub kind: BetterSpeedKind,
}

/// Answer to a [`SafeDepthQuery`].
#[derive(Debug, Clone, PartialEq)]
pub struct SafeDepth {
    pub spindle_speed_rpm: f64,
    /// Recommended maximum depth of cut (m) = `limit_depth_m / safety_factor`.
    pub safe_depth_m: f64,
    /// Stability limit (envelope) at the queried speed (m).
    pub limit_depth_m: f64,
    pub safety_factor: f64,
    /// Lobe number that limits at the queried speed.
    pub limiting_lobe: u32,
    /// Chatter frequency expected at the limit (Hz).
    pub chatter_frequency_hz: f64,
    /// a_lim,min: the speed-independent absolute limit (m).
    pub min_depth_m: f64,
    /// Speeds in the search range allowing deeper cuts (empty if none), by kind.
    pub better_speeds: Vec<BetterSpeed>,
    /// The stability limit over the search range (what the answer was read from).
    pub envelope: Vec<EnvelopePoint>,
}

/// Validates the query against the problem; returns the effective search range.
fn validate_query(p: &StabilityProblem, q: &SafeDepthQuery) -> Result<SpeedRange, StabilityError> {
    let n = require_positive("query.spindle_speed_rpm", q.spindle_speed_rpm)?;
    let range = p.spindle_speed_rpm;
    if !range.contains(n) {
        return Err(StabilityError::SpeedOutsideRange {
            field: "query.spindle_speed_rpm".to_owned(),
            value: n,
            from_rpm: range.from_rpm,
            to_rpm: range.to_rpm,
        });
    }
    let s = require_finite("query.safety_factor", q.safety_factor)?;
    require_positive("query.safety_factor", s)?;
    if s < 1.0 {
        return Err(StabilityError::SafetyFactorBelowOne { field: "query.safety_factor".to_owned(), value: s });
    }
    let Some(search) = q.search_range_rpm else {
        return Ok(range);
    };
    validate_speed_range("query.search_range_rpm", &search)?;
    for (field, value) in
        [("query.search_range_rpm.from_rpm", search.from_rpm), ("query.search_range_rpm.to_rpm", search.to_rpm)]
    {
        if !range.contains(value) {
            return Err(StabilityError::SpeedOutsideRange {
                field: field.to_owned(),
                value,
                from_rpm: range.from_rpm,
                to_rpm: range.to_rpm,
            });
        }
    }
    if !search.contains(n) {
        return Err(StabilityError::SpeedOutsideRange {
            field: "query.spindle_speed_rpm".to_owned(),
            value: n,
            from_rpm: search.from_rpm,
            to_rpm: search.to_rpm,
        });
    }
    Ok(search)
}

fn better(p: &EnvelopePoint, safety_factor: f64, kind: BetterSpeedKind) -> BetterSpeed {
    BetterSpeed {
        spindle_speed_rpm: p.spindle_speed_rpm,
        limit_depth_m: p.depth_m,
        safe_depth_m: p.depth_m / safety_factor,
        lobe_index: p.lobe_index,
        chatter_frequency_hz: p.chatter_frequency_hz,
        kind,
    }
}

/// Safe depth of cut at a spindle speed (see module docs for the semantics).
pub fn safe_depth(p: &StabilityProblem, q: &SafeDepthQuery) -> Result<SafeDepth, StabilityError> {
    let sys = super::model::validate_problem(p)?;
    let search = validate_query(p, q)?;
    let grid = ChatterGrid::build(&sys, p.spindle_speed_rpm.to_rpm)?;
    super::check_lobe_count(&grid, search.from_rpm)?;
    let n = q.spindle_speed_rpm;
    let limit = limit_at_speed(&sys, &grid, n)
        .ok_or(StabilityError::NoLimitAtSpeed { field: "query.spindle_speed_rpm".to_owned(), spindle_speed_rpm: n })?;
    let s = q.safety_factor;
    let env = build_envelope(&sys, &grid, &search, "query.search_range_rpm")?;
    let deeper = |e: &EnvelopePoint| e.depth_m > limit.depth_m * (1.0 + 1e-9);
    let peaks: Vec<&EnvelopePoint> = local_maxima(&env).into_iter().map(|i| &env[i]).filter(|e| deeper(e)).collect();
    let mut better_speeds = Vec::new();
    if let Some(b) = peaks
        .iter()
        .filter(|e| e.spindle_speed_rpm < n)
        .max_by(|a, b| a.spindle_speed_rpm.total_cmp(&b.spindle_speed_rpm))
    {
        better_speeds.push(better(b, s, BetterSpeedKind::NearestPeakBelow));
    }
    if let Some(b) = peaks
        .iter()
        .filter(|e| e.spindle_speed_rpm > n)
        .min_by(|a, b| a.spindle_speed_rpm.total_cmp(&b.spindle_speed_rpm))
    {
        better_speeds.push(better(b, s, BetterSpeedKind::NearestPeakAbove));
    }
    if let Some(b) = env.iter().filter(|e| deeper(e)).max_by(|a, b| a.depth_m.total_cmp(&b.depth_m)) {
        // Listed once: when the nearest peak is also the deepest, it keeps its nearest kind.
        if !better_speeds.iter().any(|x| x.spindle_speed_rpm == b.spindle_speed_rpm) {
            better_speeds.push(better(b, s, BetterSpeedKind::DeepestInRange));
        }
    }
    let safe_depth_m = check_result("safe depth", limit.depth_m / s)?;
    Ok(SafeDepth {
        spindle_speed_rpm: n,
        safe_depth_m,
        limit_depth_m: limit.depth_m,
        safety_factor: s,
        limiting_lobe: limit.lobe_index,
        chatter_frequency_hz: limit.chatter_frequency_hz,
        min_depth_m: grid.global_min.depth_m,
        better_speeds,
        envelope: env,
    })
}

#[cfg(test)]
mod tests {
    use super::super::envelope::local_maxima;
    use super::super::{Mode, StabilityProblem, limit_depth_at, rpm_from_cutting_speed, stability_diagram};
    use super::*;

    fn sdof() -> StabilityProblem {
        StabilityProblem::sdof(725.15, 1.2e6, 0.0045, 2e9, SpeedRange { from_rpm: 1000.0, to_rpm: 20000.0 }, 200)
    }

    fn query(n: f64, s: f64) -> SafeDepthQuery {
        SafeDepthQuery { spindle_speed_rpm: n, safety_factor: s, search_range_rpm: None }
    }

    /// At a stability-pocket peak (exact lobe intersection) the safe depth with s = 1
    /// equals the peak of the envelope and clearly exceeds a_lim,min.
    #[test]
    fn pocket_peak_allows_more_than_absolute_limit() {
        let p = sdof();
        let d = stability_diagram(&p).unwrap();
        let peaks = local_maxima(&d.envelope);
        let peak = peaks
            .iter()
            .map(|&i| d.envelope[i])
            .min_by(|a, b| (a.spindle_speed_rpm - 7000.0).abs().total_cmp(&(b.spindle_speed_rpm - 7000.0).abs()))
            .unwrap();
        let r = safe_depth(&p, &query(peak.spindle_speed_rpm, 1.0)).unwrap();
        eprintln!(
            "pocket peak at {:.3} rpm: limit {:.4e} m = {:.2} × a_lim,min",
            peak.spindle_speed_rpm,
            r.limit_depth_m,
            r.limit_depth_m / r.min_depth_m
        );
        assert!(r.safe_depth_m > r.min_depth_m);
        assert!(r.safe_depth_m > 3.0 * r.min_depth_m);
        assert!((r.limit_depth_m / peak.depth_m - 1.0).abs() < 1e-6);
    }

    /// safe = envelope / s exactly, the envelope value is the exact limit, and it never
    /// exceeds a lobe point at that speed.
    #[test]
    fn safe_depth_is_envelope_over_safety_factor() {
        let p = sdof();
        for n in [1000.0, 1234.5, 3000.0, 7162.0, 9999.0, 15000.0, 20000.0] {
            for s in [1.0, 1.5, 3.0] {
                let r = safe_depth(&p, &query(n, s)).unwrap();
                let lim = limit_depth_at(&p, n).unwrap();
                assert!((r.limit_depth_m / lim.depth_m - 1.0).abs() < 1e-12);
                assert!(r.safe_depth_m <= lim.depth_m / s * (1.0 + 1e-12));
                assert!((r.safe_depth_m * s / r.limit_depth_m - 1.0).abs() < 1e-14);
                assert_eq!(r.limiting_lobe, lim.lobe_index);
                assert!(r.limit_depth_m >= r.min_depth_m * (1.0 - 1e-12));
            }
        }
    }

    /// Better speeds really allow deeper cuts, are where they claim to be, and the
    /// nearest peaks are the nearest deeper pocket peaks on either side.
    #[test]
    fn better_speeds_give_deeper_cuts() {
        let p = sdof();
        let d = stability_diagram(&p).unwrap();
        for n in [2345.0, 7162.0, 12000.0] {
            let r = safe_depth(&p, &query(n, 1.25)).unwrap();
            assert!(!r.better_speeds.is_empty(), "{n}");
            for b in &r.better_speeds {
                assert!(b.limit_depth_m > r.limit_depth_m, "{n}: {b:?}");
                assert!(b.safe_depth_m > r.safe_depth_m);
                let check = limit_depth_at(&p, b.spindle_speed_rpm).unwrap();
                assert!((check.depth_m / b.limit_depth_m - 1.0).abs() < 1e-6, "{b:?} vs {check:?}");
                match b.kind {
                    BetterSpeedKind::NearestPeakBelow => assert!(b.spindle_speed_rpm < n),
                    BetterSpeedKind::NearestPeakAbove => assert!(b.spindle_speed_rpm > n),
                    BetterSpeedKind::DeepestInRange => {}
                }
            }
            // The deepest speed of the range is always among the suggestions.
            let deepest = d.envelope.iter().map(|e| e.depth_m).fold(0.0, f64::max);
            let best = r.better_speeds.iter().map(|b| b.limit_depth_m).fold(0.0, f64::max);
            assert!((best / deepest - 1.0).abs() < 1e-9, "{best} vs {deepest}");
            let speeds: Vec<f64> = r.better_speeds.iter().map(|b| b.spindle_speed_rpm).collect();
            for (i, a) in speeds.iter().enumerate() {
                assert!(speeds[i + 1..].iter().all(|b| b != a), "duplicate suggestion {a}");
            }
            // No deeper pocket peak lies between the query and its nearest peaks.
            let below = r.better_speeds.iter().find(|b| b.kind == BetterSpeedKind::NearestPeakBelow);
            let above = r.better_speeds.iter().find(|b| b.kind == BetterSpeedKind::NearestPeakAbove);
            let lo = below.map_or(p.spindle_speed_rpm.from_rpm, |b| b.spindle_speed_rpm);
            let hi = above.map_or(p.spindle_speed_rpm.to_rpm, |b| b.spindle_speed_rpm);
            for i in local_maxima(&d.envelope) {
                let e = d.envelope[i];
                if e.spindle_speed_rpm > lo && e.spindle_speed_rpm < hi && e.spindle_speed_rpm != n {
                    assert!(e.depth_m <= r.limit_depth_m * (1.0 + 1e-6), "{n}: {e:?}");
                }
            }
            eprintln!(
                "n = {n} rpm: safe {:.3e} m (lobe {}), better: {:?}",
                r.safe_depth_m,
                r.limiting_lobe,
                r.better_speeds.iter().map(|b| (b.spindle_speed_rpm.round(), b.safe_depth_m)).collect::<Vec<_>>()
            );
        }
    }

    #[test]
    fn search_range_limits_suggestions() {
        let p = sdof();
        let q = SafeDepthQuery {
            spindle_speed_rpm: 7162.0,
            safety_factor: 1.0,
            search_range_rpm: Some(SpeedRange { from_rpm: 6000.0, to_rpm: 8000.0 }),
        };
        let r = safe_depth(&p, &q).unwrap();
        assert!(!r.better_speeds.is_empty());
        for b in &r.better_speeds {
            assert!((6000.0..=8000.0).contains(&b.spindle_speed_rpm), "{b:?}");
        }
    }

    fn two_mode() -> StabilityProblem {
        let mut p = sdof();
        p.modes.push(Mode {
            natural_frequency_hz: 900.0,
            stiffness_n_m: 5e6,
            damping_ratio: 0.01,
            direction_deg: 45.0,
        });
        p
    }

    /// Every bad input is refused with an error naming its field.
    #[test]
    fn validation_table_names_the_field() {
        type Mutation = fn(&mut StabilityProblem);
        let problem_cases: Vec<(Mutation, &str)> = vec![
            (|p| p.specific_cutting_force_n_m2 = 0.0, "cutting.specific_cutting_force_n_m2"),
            (|p| p.specific_cutting_force_n_m2 = -2e9, "cutting.specific_cutting_force_n_m2"),
            (|p| p.specific_cutting_force_n_m2 = f64::NAN, "cutting.specific_cutting_force_n_m2"),
            (|p| p.modes.clear(), "modes"),
            (|p| p.modes[0].natural_frequency_hz = 0.0, "modes[0].natural_frequency_hz"),
            (|p| p.modes[1].natural_frequency_hz = -5.0, "modes[1].natural_frequency_hz"),
            (|p| p.modes[0].natural_frequency_hz = f64::INFINITY, "modes[0].natural_frequency_hz"),
            (|p| p.modes[0].stiffness_n_m = 0.0, "modes[0].stiffness_n_m"),
            (|p| p.modes[1].stiffness_n_m = -1.0, "modes[1].stiffness_n_m"),
            (|p| p.modes[0].damping_ratio = 0.0, "modes[0].damping_ratio"),
            (|p| p.modes[0].damping_ratio = 1.0, "modes[0].damping_ratio"),
            (|p| p.modes[1].damping_ratio = -0.01, "modes[1].damping_ratio"),
            (|p| p.modes[0].damping_ratio = f64::NAN, "modes[0].damping_ratio"),
            (|p| p.modes[1].direction_deg = f64::NAN, "modes[1].direction_deg"),
            (|p| p.force_angle_deg = f64::INFINITY, "cutting.force_angle_deg"),
            (|p| p.spindle_speed_rpm.from_rpm = 0.0, "spindle_speed_rpm.from_rpm"),
            (|p| p.spindle_speed_rpm.from_rpm = -100.0, "spindle_speed_rpm.from_rpm"),
            (|p| p.spindle_speed_rpm.to_rpm = 1000.0, "spindle_speed_rpm"),
            (|p| p.spindle_speed_rpm.to_rpm = 500.0, "spindle_speed_rpm"),
            (|p| p.spindle_speed_rpm.to_rpm = 2e6, "spindle_speed_rpm.to_rpm"),
            (|p| p.spindle_speed_rpm.to_rpm = f64::NAN, "spindle_speed_rpm.to_rpm"),
            (|p| p.spindle_speed_rpm.from_rpm = 0.5, "spindle_speed_rpm.from_rpm"),
            (|p| p.max_points_per_lobe = 2, "max_points_per_lobe"),
            (|p| p.lobe_depth_ceiling_m = Some(0.0), "lobe_depth_ceiling_m"),
            (|p| p.modes[0].natural_frequency_hz = 1e-6, "modes[0].natural_frequency_hz"),
            (|p| p.modes[1].natural_frequency_hz = 1e9, "modes[1].natural_frequency_hz"),
            (|p| p.modes[0].stiffness_n_m = 1e-300, "modes[0].stiffness_n_m"),
            (|p| p.modes[0].stiffness_n_m = 1e300, "modes[0].stiffness_n_m"),
            (|p| p.specific_cutting_force_n_m2 = 1e-300, "cutting.specific_cutting_force_n_m2"),
            (|p| p.specific_cutting_force_n_m2 = 1e300, "cutting.specific_cutting_force_n_m2"),
            (|p| p.modes = vec![p.modes[0]; 300], "modes"),
            (|p| p.lobe_depth_ceiling_m = Some(f64::NAN), "lobe_depth_ceiling_m"),
            (
                |p| {
                    p.modes[0].direction_deg = 90.0;
                    p.modes[1].direction_deg = -90.0;
                },
                "no regenerative chatter possible",
            ),
            (
                |p| {
                    p.force_angle_deg = 90.0;
                    p.modes.truncate(1);
                },
                "no regenerative chatter possible",
            ),
        ];
        for (mutate, field) in problem_cases {
            let mut p = two_mode();
            mutate(&mut p);
            let e = stability_diagram(&p).unwrap_err().to_string();
            assert!(e.contains(field), "expected '{field}' in '{e}'");
            let e = safe_depth(&p, &query(5000.0, 1.5)).unwrap_err().to_string();
            assert!(e.contains(field), "expected '{field}' in '{e}'");
        }

        let range = |from_rpm, to_rpm| Some(SpeedRange { from_rpm, to_rpm });
        let query_cases: Vec<(SafeDepthQuery, &str)> = vec![
            (query(500.0, 1.5), "query.spindle_speed_rpm"),
            (query(25000.0, 1.5), "query.spindle_speed_rpm"),
            (query(0.0, 1.5), "query.spindle_speed_rpm"),
            (query(f64::NAN, 1.5), "query.spindle_speed_rpm"),
            (query(5000.0, 0.0), "query.safety_factor"),
            (query(5000.0, -2.0), "query.safety_factor"),
            (query(5000.0, f64::NAN), "query.safety_factor"),
            (query(5000.0, 0.8), "query.safety_factor"),
            (
                SafeDepthQuery { search_range_rpm: range(500.0, 8000.0), ..query(5000.0, 1.5) },
                "query.search_range_rpm.from_rpm",
            ),
            (
                SafeDepthQuery { search_range_rpm: range(2000.0, 30000.0), ..query(5000.0, 1.5) },
                "query.search_range_rpm.to_rpm",
            ),
            (
                SafeDepthQuery { search_range_rpm: range(6000.0, 6000.0), ..query(5000.0, 1.5) },
                "query.search_range_rpm",
            ),
            (
                SafeDepthQuery { search_range_rpm: range(6000.0, 8000.0), ..query(5000.0, 1.5) },
                "query.spindle_speed_rpm",
            ),
        ];
        for (q, field) in query_cases {
            let e = safe_depth(&two_mode(), &q).unwrap_err().to_string();
            assert!(e.contains(field), "expected '{field}' in '{e}'");
        }
        let e = safe_depth(&two_mode(), &query(4000.0, 0.8)).unwrap_err();
        assert!(matches!(e, StabilityError::SafetyFactorBelowOne { .. }));
        let e = limit_depth_at(&two_mode(), 30000.0).unwrap_err().to_string();
        assert!(e.contains("spindle_speed_rpm"), "{e}");
        for (v, d, field) in
            [(360.0, 0.0, "bore_diameter_m"), (360.0, -0.02, "bore_diameter_m"), (0.0, 0.02, "cutting_speed_m_min")]
        {
            let e = rpm_from_cutting_speed(v, d).unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
    }
}
