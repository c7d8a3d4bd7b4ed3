//! The forward model: from a parameter vector (the baseline's uncertain parameters, then the candidates') to the
//! predicted modes of every record and the normalised residual vector of a [`FeatureSet`].
//!
//! Per record: the record's bar with the baseline values and the extension's structural parts applied → exact
//! modal solve (`ModalSolution`, the production path) → optional machine-base coupling
//! ([`super::coupling`]) → per mode the frequency, the modal constant Φ(sensor)·Φ(impact), the damping mix, the
//! measurement-chain gain. Measured modes are matched to model modes by an order-preserving assignment that
//! minimises Σ ln²(f_model/f_measured); the matching is held fixed while a fit runs (a residual must be a smooth
//! function of the parameters) and redone between fits.
//!
//! Modal solutions are cached by the bit pattern of the structural parameters, so finite-difference columns of
//! damping or chain parameters reuse the solve of the base point. The cache only stores deterministic values: the
//! results do not depend on which thread filled it first.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use nalgebra::Complex;

use super::ReconcileError;
use super::candidates::{Candidate, Extension, Friction, ParamDef};
use super::chain::{chain_gain, chain_response};
use super::coupling::{Participation, coupled_modes, participation};
use super::features::{FeatureKind, FeatureSet, RecordFeatures};
use super::matching::{Matching, pool_modes};
use super::predicted::merged_slots;
pub use super::predicted::{GHOST_SIGMAS, PredictedModes};
use super::problem::{
    Baseline, BaselineParameter, DampingModel, ReconcileOptions, RecordInput, Scale, UncertainParameter,
};
use crate::physics::beam::{
    BeamTheory, BoreSpec, BoringBar, ClampSegment, ClampSpec, MAX_MODES, ModalSolution, PointMassSpec,
};
use crate::physics::{Cancel, beam::BeamError};

/// Bounds of one entry of the parameter vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    pub min: f64,
    pub max: f64,
    pub scale: Scale,
}

/// The parameter vector of one model: the baseline's uncertain parameters, then each candidate's.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub baseline: Vec<UncertainParameter>,
    pub candidates: Vec<(Candidate, Vec<ParamDef>)>,
}

impl Layout {
    pub fn len(&self) -> usize {
        self.baseline.len() + self.candidates.iter().map(|(_, p)| p.len()).sum::<usize>()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn bounds(&self) -> Vec<Bound> {
        let mut b: Vec<Bound> =
            self.baseline.iter().map(|u| Bound { min: u.min, max: u.max, scale: u.scale }).collect();
        for (_, ps) in &self.candidates {
            b.extend(ps.iter().map(|p| Bound { min: p.min, max: p.max, scale: p.scale }));
        }
        b
    }

    /// Parameter names (`clamp.winkler_modulus_n_m2`, `tip_mass.mass_kg`, …) and units.
    pub fn names(&self) -> Vec<(String, &'static str)> {
        let mut n: Vec<(String, &'static str)> =
            self.baseline.iter().map(|u| (u.parameter.name(), u.parameter.unit())).collect();
        for (c, ps) in &self.candidates {
            n.extend(ps.iter().map(|p| (format!("{}.{}", c.name(), p.name), p.unit)));
        }
        n
    }

    /// Whether entry `i` changes the beam (needs new modal solves).
    pub fn is_structural(&self, i: usize) -> bool {
        if i < self.baseline.len() {
            return self.baseline[i].parameter.is_structural();
        }
        let mut j = self.baseline.len();
        for (c, ps) in &self.candidates {
            if i < j + ps.len() {
                return matches!(
                    c,
                    Candidate::Timoshenko
                        | Candidate::TipMass
                        | Candidate::SensorMass
                        | Candidate::ClampMouthLand
                        | Candidate::ClampMouthSpring
                        | Candidate::HollowWithBalls
                );
            }
            j += ps.len();
        }
        false
    }

    /// The extension at parameter vector `theta`.
    pub fn extension(&self, theta: &[f64], options: &ReconcileOptions) -> Extension {
        let mut ext = Extension::default();
        let mut j = self.baseline.len();
        for (c, ps) in &self.candidates {
            c.extend(&mut ext, ps, &theta[j..j + ps.len()], options.cavity);
            j += ps.len();
        }
        ext
    }

    /// Slices of `theta` per candidate, with the candidate's parameter definitions.
    pub fn candidate_values<'a, 'b>(&'b self, theta: &'a [f64]) -> Vec<(Candidate, &'b [ParamDef], &'a [f64])> {
        let mut j = self.baseline.len();
        let mut out = Vec::new();
        for (c, ps) in &self.candidates {
            out.push((*c, ps.as_slice(), &theta[j..j + ps.len()]));
            j += ps.len();
        }
        out
    }

    fn has_base(&self) -> bool {
        self.candidates.iter().any(|(c, _)| *c == Candidate::MachineBaseMode)
    }
}

/// Measured modes of records of one configuration closer than this many combined standard deviations are one mode
/// of the pooled matching ([`Evaluator::matching`]).
const POOL_SIGMAS: f64 = 3.0;

/// Modes of the bar of one record (fixed base), as the cache keeps them.
#[derive(Debug, Clone, PartialEq)]
struct BarModes {
    omega_rad_s: Vec<f64>,
    phi_sensor: Vec<f64>,
    phi_impact: Vec<f64>,
    gamma: Option<Participation>,
}

/// Apply the baseline parameter values to a record's bar.
pub fn apply_baseline(bar: &mut BoringBar, params: &[UncertainParameter], values: &[f64]) {
    for (u, &v) in params.iter().zip(values) {
        match u.parameter {
            BaselineParameter::ClampWinklerModulus => {
                if let ClampSpec::Winkler { segments } = &mut bar.clamp {
                    let first = segments.first().map_or(1.0, |s| s.winkler_modulus_n_m2);
                    for s in segments.iter_mut() {
                        s.winkler_modulus_n_m2 *= v / first;
                    }
                }
            }
            BaselineParameter::YoungsModulus => bar.bar.material.youngs_modulus_pa = v,
            BaselineParameter::Density => bar.bar.material.density_kg_m3 = v,
            BaselineParameter::MouthRotationalSpring => bar.mouth_rotational_spring_n_m_rad = Some(v),
            BaselineParameter::TipMass => {
                let j = bar.tip_mass.map_or(0.0, |t| t.rotary_inertia_kg_m2);
                bar.tip_mass = Some(PointMassSpec { position_from_tip_m: 0.0, mass_kg: v, rotary_inertia_kg_m2: j });
            }
            BaselineParameter::ModalDamping { .. } => {}
        }
    }
}

/// Apply the structural parts of an extension to a record's bar.
pub fn apply_extension(bar: &mut BoringBar, record: &RecordInput, ext: &Extension) -> Result<(), BeamError> {
    if ext.timoshenko {
        bar.theory = BeamTheory::Timoshenko;
    }
    if let Some((m, j)) = ext.tip_mass {
        let (m0, j0) = bar.tip_mass.map_or((0.0, 0.0), |t| (t.mass_kg, t.rotary_inertia_kg_m2));
        bar.tip_mass = Some(PointMassSpec { position_from_tip_m: 0.0, mass_kg: m0 + m, rotary_inertia_kg_m2: j0 + j });
    }
    if let Some(m) = ext.sensor_mass_kg {
        bar.point_masses.push(PointMassSpec {
            position_from_tip_m: record.sensor_from_tip_m,
            mass_kg: m,
            rotary_inertia_kg_m2: 0.0,
        });
    }
    if let Some((l, ratio)) = ext.mouth_land
        && let ClampSpec::Winkler { segments } = &mut bar.clamp
        && let Some(first) = segments.first().copied()
    {
        if l >= first.length_m {
            return Err(BeamError::invalid(
                "clamp_mouth_land.land_length_m",
                format!("{l} m is not shorter than the mouth segment ({} m)", first.length_m),
            ));
        }
        segments[0] = ClampSegment { length_m: first.length_m - l, ..first };
        segments.insert(0, ClampSegment { length_m: l, winkler_modulus_n_m2: first.winkler_modulus_n_m2 * ratio });
    }
    if let Some(k) = ext.mouth_spring_n_m_rad {
        bar.mouth_rotational_spring_n_m_rad = Some(bar.mouth_rotational_spring_n_m_rad.unwrap_or(0.0) + k);
    }
    if let Some((di, fill, geo)) = ext.cavity {
        let tip = bar.tip_z_m();
        let start = geo.start_from_tip_m.min(0.5 * tip);
        let length = geo.length_m.min(tip - start - 0.002);
        if length > 0.0 {
            bar.bore = Some(BoreSpec { inner_diameter_m: di, start_from_tip_m: start, length_m: length });
            let rho = bar.bar.material.density_kg_m3;
            let per_ball = fill * rho * std::f64::consts::PI / 4.0 * di * di * geo.ball_pitch_m;
            let balls = (length / geo.ball_pitch_m).floor() as usize;
            for b in 0..balls {
                bar.point_masses.push(PointMassSpec {
                    position_from_tip_m: start + (b as f64 + 0.5) * geo.ball_pitch_m,
                    mass_kg: per_ball,
                    rotary_inertia_kg_m2: 0.0,
                });
            }
        }
    }
    Ok(())
}

/// Evaluates one model (a [`Layout`]) on the records.
pub struct Evaluator<'a> {
    pub records: &'a [RecordInput],
    pub measured: &'a [RecordFeatures],
    pub features: &'a FeatureSet,
    pub baseline: &'a Baseline,
    pub options: &'a ReconcileOptions,
    pub layout: Layout,
    /// Records whose modes are solved (held-out records of a fold are skipped).
    pub active: Vec<bool>,
    pub cancel: &'a dyn Cancel,
    pub damping: DampingModel,
    /// Configuration index of every record.
    pub config_of: Vec<usize>,
    cache: Mutex<Vec<CacheEntry>>,
    /// Structural keys solved so far. Why a set and not a count of cache misses: Jacobian columns and multistart
    /// scans share this evaluator across rayon threads, so which lookups miss (two threads missing one key at
    /// once, an entry evicted a moment earlier) depends on timing; the distinct keys do not, so the reported
    /// number of solves is identical for any thread count and schedule.
    solved: Mutex<std::collections::HashSet<Vec<u64>>>,
    solves: AtomicUsize,
}

const CACHE_SLOTS: usize = 8;

/// Bit patterns of the structural parameters → the modes of every record.
type CacheEntry = (Vec<u64>, Arc<Vec<Option<BarModes>>>);

impl<'a> Evaluator<'a> {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        records: &'a [RecordInput],
        measured: &'a [RecordFeatures],
        features: &'a FeatureSet,
        baseline: &'a Baseline,
        options: &'a ReconcileOptions,
        layout: Layout,
        active: Vec<bool>,
        cancel: &'a dyn Cancel,
        damping: DampingModel,
    ) -> Self {
        let mut keys: Vec<&str> = Vec::new();
        let config_of = records
            .iter()
            .map(|r| match keys.iter().position(|k| *k == r.configuration) {
                Some(i) => i,
                None => {
                    keys.push(&r.configuration);
                    keys.len() - 1
                }
            })
            .collect();
        Evaluator {
            records,
            measured,
            features,
            baseline,
            options,
            layout,
            active,
            cancel,
            damping,
            config_of,
            cache: Mutex::new(vec![]),
            solved: Mutex::new(Default::default()),
            solves: AtomicUsize::new(0),
        }
    }

    /// Modal solves done so far: distinct structural parameter sets × the active records solved for each.
    pub fn solves(&self) -> usize {
        self.solves.load(Ordering::Relaxed)
    }

    /// Modes solved for record `r`: one more than the most any record of its configuration shows (the same count for
    /// every hit of a configuration, so that their predictions are identical and [`Self::matching`] pools them).
    fn model_modes(&self, r: usize) -> usize {
        let same = (0..self.records.len()).filter(|&q| self.config_of[q] == self.config_of[r]);
        let shown = same.map(|q| self.measured[q].modes.len()).max().unwrap_or(0);
        // two more where aliases of modes above the Nyquist frequency may fold into the band
        let extra = if self.records[r].acquisition().is_some() { 2 } else { 0 };
        ((shown + 1).max(self.baseline.modes) + extra).min(MAX_MODES)
    }

    /// Damping ratio of bar mode k under `theta`.
    fn bar_damping(&self, theta: &[f64], k: usize) -> f64 {
        let declared: Vec<(usize, f64)> = self
            .layout
            .baseline
            .iter()
            .zip(theta)
            .filter_map(|(u, &v)| match u.parameter {
                BaselineParameter::ModalDamping { mode } => Some((mode, v)),
                _ => None,
            })
            .collect();
        if let Some(&(_, v)) = declared.iter().find(|(m, _)| *m == k) {
            return v;
        }
        if let Some(&(_, v)) = declared.iter().max_by_key(|(m, _)| *m).filter(|(m, _)| k > *m) {
            return v;
        }
        self.baseline.damping_of(k).unwrap_or(0.01)
    }

    fn solve_bars(&self, theta: &[f64]) -> Result<Arc<Vec<Option<BarModes>>>, ReconcileError> {
        let key: Vec<u64> =
            (0..self.layout.len()).filter(|&i| self.layout.is_structural(i)).map(|i| theta[i].to_bits()).collect();
        if let Ok(c) = self.cache.lock()
            && let Some((_, v)) = c.iter().find(|(k, _)| *k == key)
        {
            return Ok(v.clone());
        }
        if self.cancel.is_cancelled() {
            return Err(ReconcileError::Cancelled);
        }
        let nb = self.layout.baseline.len();
        let ext = self.layout.extension(theta, self.options);
        let with_gamma = self.layout.has_base();
        let mut out = Vec::with_capacity(self.records.len());
        for (r, rec) in self.records.iter().enumerate() {
            if !self.active[r] {
                out.push(None);
                continue;
            }
            let beam = |e: BeamError| ReconcileError::Beam { record: rec.name.clone(), source: e };
            let mut bar = rec.bar.clone();
            apply_baseline(&mut bar, &self.layout.baseline, &theta[..nb]);
            apply_extension(&mut bar, rec, &ext).map_err(beam)?;
            let model = bar.beam_model().map_err(beam)?;
            let sol = ModalSolution::solve(&model, self.model_modes(r)).map_err(beam)?;
            let tip = bar.tip_z_m();
            let (zs, zi) = (tip - rec.sensor_from_tip_m, tip - rec.impact_from_tip_m);
            let n = sol.modes().len();
            let phi_sensor = (0..n).map(|k| sol.phi(k, zs)).collect::<Result<Vec<_>, _>>().map_err(beam)?;
            let phi_impact = (0..n).map(|k| sol.phi(k, zi)).collect::<Result<Vec<_>, _>>().map_err(beam)?;
            let gamma = if with_gamma { Some(participation(&sol, bar.clamp_length_m(), zs, zi)?) } else { None };
            out.push(Some(BarModes {
                omega_rad_s: sol.modes().iter().map(|m| m.omega_rad_s).collect(),
                phi_sensor,
                phi_impact,
                gamma,
            }));
        }
        let solved_records = out.iter().filter(|m| m.is_some()).count();
        if let Ok(mut seen) = self.solved.lock()
            && seen.insert(key.clone())
        {
            self.solves.fetch_add(solved_records, Ordering::Relaxed);
        }
        let v = Arc::new(out);
        if let Ok(mut c) = self.cache.lock() {
            if c.len() >= CACHE_SLOTS {
                c.remove(0);
            }
            c.push((key, v.clone()));
        }
        Ok(v)
    }

    /// Predicted modes of every active record (`None` for inactive ones).
    pub fn predict(&self, theta: &[f64]) -> Result<Vec<Option<PredictedModes>>, ReconcileError> {
        let bars = self.solve_bars(theta)?;
        let ext = self.layout.extension(theta, self.options);
        let mut out = Vec::with_capacity(bars.len());
        for (r, b) in bars.iter().enumerate() {
            let Some(b) = b else {
                out.push(None);
                continue;
            };
            let n = b.omega_rad_s.len();
            let zeta: Vec<f64> = (0..n).map(|k| self.bar_damping(theta, k)).collect();
            let p = match (ext.base, &b.gamma) {
                (Some(base), Some(part)) => {
                    let zb = base.damping_ratio;
                    let cm = coupled_modes(&b.omega_rad_s, &b.phi_sensor, &b.phi_impact, part, &base.motion)?;
                    let g: Vec<_> = cm.iter().map(|m| chain_response(&ext, m.frequency_hz, self.options)).collect();
                    PredictedModes {
                        frequency_hz: cm.iter().map(|m| m.frequency_hz).collect(),
                        modal_constant: cm.iter().map(|m| m.at_sensor * m.at_impact).collect(),
                        sensor_shape: cm.iter().map(|m| m.at_sensor).collect(),
                        damping: cm
                            .iter()
                            .map(|m| {
                                (0..n).map(|k| m.energy_weights[k] * zeta[k]).sum::<f64>() + m.energy_weights[n] * zb
                            })
                            .collect(),
                        chain_gain: g.iter().map(|g| g.norm()).collect(),
                        chain_phase: g.iter().map(|g| g.arg()).collect(),
                        alias: vec![false; cm.len()],
                        visible: Vec::new(),
                        ghost: Vec::new(),
                    }
                }
                _ => {
                    let f: Vec<f64> = b.omega_rad_s.iter().map(|w| w / (2.0 * std::f64::consts::PI)).collect();
                    // the chain's complex gain once per mode: its modulus scales the modal constant, its phase turns it
                    let g: Vec<_> = f.iter().map(|&f| chain_response(&ext, f, self.options)).collect();
                    PredictedModes {
                        chain_gain: g.iter().map(|g| g.norm()).collect(),
                        chain_phase: g.iter().map(|g| g.arg()).collect(),
                        frequency_hz: f,
                        modal_constant: (0..n).map(|k| b.phi_sensor[k] * b.phi_impact[k]).collect(),
                        sensor_shape: b.phi_sensor.clone(),
                        damping: zeta,
                        alias: vec![false; n],
                        visible: Vec::new(),
                        ghost: Vec::new(),
                    }
                }
            };
            let p = match self.records[r].acquisition() {
                Some((fs, lp)) => p.with_aliases(fs, &lp),
                None => p,
            };
            let mut lines: Vec<(f64, Option<f64>)> = Vec::new();
            if let Some(f) = ext.sensor_resonance_hz {
                lines.push((f, None));
            }
            for x in self.measured[r].modes.iter().filter(|x| x.persistent_line) {
                // a persistent line left unexplained stands at GHOST_SIGMAS standard deviations
                let s = x.frequency_std_hz.hypot(self.options.frequency_floor_rel * x.frequency_hz);
                lines.push((x.frequency_hz, Some(x.frequency_hz + GHOST_SIGMAS * s)));
            }
            let p = if lines.is_empty() { p } else { p.with_lines(&lines) };
            out.push(Some(p));
        }
        Ok(out)
    }

    /// The matching of measured to model modes at `theta`. Records of one configuration whose predictions are the
    /// same (same overrides, same chain) are matched together: their measured modes are pooled (a mode that several
    /// hits show, within [`POOL_SIGMAS`] of each other, is one entry) and the pool is matched once, so that a mode one
    /// hit shows and another misses is the same model mode in both — a record showing fewer modes alone could
    /// otherwise take a weak model mode the other hits leave unmatched.
    pub fn matching(&self, theta: &[f64]) -> Result<Matching, ReconcileError> {
        let pred = self.predict(theta)?;
        let mut out: Matching = vec![Vec::new(); self.measured.len()];
        let mut done = vec![false; self.measured.len()];
        for r in 0..self.measured.len() {
            if done[r] {
                continue;
            }
            let Some(p) = &pred[r] else {
                out[r] = (0..self.measured[r].modes.len()).collect();
                continue;
            };
            // the bar's own entries (modes, aliases, the chain's lines) decide the group; the unexplained-line slots
            // after them are per record (a persistent line one hit shows and another misses), so they are merged
            let own = |pq: &PredictedModes| pq.frequency_hz.len() - pq.ghost.iter().filter(|g| g.is_some()).count();
            let k = own(p);
            let group: Vec<usize> = (r..self.measured.len())
                .filter(|&q| {
                    !done[q]
                        && self.config_of[q] == self.config_of[r]
                        && pred[q].as_ref().is_some_and(|pq| {
                            own(pq) == k
                                && pq.frequency_hz[..k] == p.frequency_hz[..k]
                                && pq.visible.get(..k) == p.visible.get(..k)
                        })
                })
                .collect();
            let floor = self.options.frequency_floor_rel;
            let modes: Vec<Vec<(f64, f64)>> = group
                .iter()
                .map(|&q| {
                    let m = &self.measured[q].modes;
                    m.iter().map(|x| (x.frequency_hz, x.frequency_std_hz.hypot(floor * x.frequency_hz))).collect()
                })
                .collect();
            let own_matching = |q: usize| {
                let f: Vec<f64> = self.measured[q].modes.iter().map(|x| x.frequency_hz).collect();
                pred[q].as_ref().map_or_else(|| (0..f.len()).collect(), |pq| pq.matching_of(&f))
            };
            if group.len() == 1 {
                done[r] = true;
                out[r] = own_matching(r);
                continue;
            }
            // one record alone: its own matching; several: the pool's, against the shared entries and every
            // member's line slots (a record with two of its own modes in one pool entry, or one of its modes matched
            // to a slot it has no line for, keeps its own)
            let (pool, entries) = pool_modes(&modes, POOL_SIGMAS);
            let merged = merged_slots(p, k, group.iter().map(|&q| pred[q].as_ref()));
            let pooled = merged.matching_of(&pool);
            for ((&q, e), m) in group.iter().zip(entries).zip(&modes) {
                done[q] = true;
                let pq = pred[q].as_ref();
                // q's own slot for its measured mode i, when i is one of its persistent lines
                let slot_of = |i: usize| {
                    let f = m[i].0;
                    pq.and_then(|pq| (k..pq.frequency_hz.len()).find(|&j| pq.is_ghost(j) && pq.frequency_hz[j] == f))
                };
                let mapped: Option<Vec<usize>> = e.and_then(|e| {
                    e.iter()
                        .enumerate()
                        .map(|(i, &pe)| {
                            let j = pooled[pe];
                            if j < k || !merged.is_ghost(j) { Some(j) } else { slot_of(i) }
                        })
                        .collect()
                });
                out[q] = mapped.unwrap_or_else(|| own_matching(q));
            }
        }
        Ok(out)
    }

    /// Normalised residuals of the features listed in `which` (indices into the feature set). Under
    /// [`DampingModel::PerConfiguration`] each configuration's damping ratio per model mode is profiled (the weighted
    /// least-squares value given everything else) over the damping-level features of `which` itself.
    pub fn residuals(&self, theta: &[f64], matching: &Matching, which: &[usize]) -> Result<Vec<f64>, ReconcileError> {
        let values = self.model_values(theta, matching, which)?;
        let mut out = Vec::with_capacity(which.len());
        for (&fi, v) in which.iter().zip(values) {
            let f = &self.features.features[fi];
            let r = (v - f.measured) / f.sigma;
            if !r.is_finite() {
                return Err(ReconcileError::Numerical(format!("non-finite residual for feature {fi}")));
            }
            out.push(r);
        }
        Ok(out)
    }

    /// The model's value of every feature of `which`, in the feature's own terms (Hz, damping ratio, ln |H|, ln |r|).
    pub fn model_values(
        &self,
        theta: &[f64],
        matching: &Matching,
        which: &[usize],
    ) -> Result<Vec<f64>, ReconcileError> {
        let pred = self.predict(theta)?;
        let friction = self.friction(theta);
        let base = self.base_damping(&pred, matching, which, friction);
        let mut out = Vec::with_capacity(which.len());
        for &fi in which {
            let f = &self.features.features[fi];
            let p = pred[f.record].as_ref().ok_or_else(|| {
                ReconcileError::Numerical(format!("record {} was not solved for this feature", f.record))
            })?;
            let j = matching[f.record][f.mode];
            // a measured mode matched to an alias tells its frequency only
            if p.alias[j] && f.kind != FeatureKind::Frequency {
                out.push(f.measured);
                continue;
            }
            // a line the model leaves unexplained stands at its slot's fixed value
            if let Some(g) = p.ghost.get(j).copied().flatten() {
                out.push(g);
                continue;
            }
            let z0 = || base.get(&(self.config_of[f.record], j)).copied().unwrap_or(p.damping[j]);
            let v = match f.kind {
                FeatureKind::Frequency => p.frequency_hz[j],
                FeatureKind::Damping | FeatureKind::DampingLevel { .. } | FeatureKind::DampingSlope { .. } => {
                    self.damping_feature(p, f, j, z0(), friction)
                }
                FeatureKind::PeakAmplitude => {
                    let h = self.peak_receptance_with(p, &matching[f.record], f.record, j, friction);
                    if !(h.is_finite() && h > 0.0) {
                        return Err(ReconcileError::Numerical(format!(
                            "record {}: predicted FRF peak {h} of mode {} is not positive",
                            f.record,
                            j + 1
                        )));
                    }
                    h.ln()
                }
                FeatureKind::ModalConstant => {
                    let c = p.modal_constant[j].abs() * p.chain_gain[j];
                    // a node of the model at the sensor or the hit: far from any measured modal constant
                    if c.is_finite() && c > 0.0 { c.ln() } else { -50.0 }
                }
                // the model's modes are real: only the chain turns them; compared modulo a half turn (the sign of
                // r is not compared), as the equivalent angle nearest the measured one
                FeatureKind::ModalPhase => f.measured + super::features::fold_half_turn(p.chain_phase[j] - f.measured),
            };
            out.push(v);
        }
        Ok(out)
    }

    /// The model's value of a damping feature with base ratio `z0` and friction.
    fn damping_feature(
        &self,
        p: &PredictedModes,
        f: &super::features::Feature,
        j: usize,
        z0: f64,
        friction: Option<Friction>,
    ) -> f64 {
        let friction =
            friction.map(|fr| fr.for_mode(j, p.sensor_shape[j], 2.0 * std::f64::consts::PI * p.frequency_hz[j]));
        match (f.kind, friction) {
            (FeatureKind::Damping, _) => self.effective_damping(p, f.record, j, z0, friction),
            (FeatureKind::DampingLevel { displacement_m, inverse_mean_per_m }, Some(fr)) => match fr {
                Friction::Linear { gain_per_m } => z0 + gain_per_m * displacement_m,
                Friction::Coulomb { amplitude_m } => z0 + amplitude_m * inverse_mean_per_m,
                // resolved above
                Friction::CoulombModal { .. } | Friction::CoulombPerMode { .. } => z0,
            },
            (FeatureKind::DampingLevel { .. }, None) => z0,
            (FeatureKind::DampingSlope { inverse_slope }, Some(fr)) => match fr {
                Friction::Linear { gain_per_m } => gain_per_m,
                Friction::Coulomb { amplitude_m } => amplitude_m * inverse_slope,
                Friction::CoulombModal { .. } | Friction::CoulombPerMode { .. } => 0.0,
            },
            (FeatureKind::DampingSlope { .. }, None) => 0.0,
            _ => z0,
        }
    }

    /// Profiled base damping per (configuration, model mode) over the damping-level features of `which`
    /// ([`DampingModel::PerConfiguration`]; empty otherwise): the weighted mean of measured − friction part, within the
    /// declared bounds (three fixed-point passes for the whole-decay features, whose friction part depends on ζ₀).
    fn base_damping(
        &self,
        pred: &[Option<PredictedModes>],
        matching: &Matching,
        which: &[usize],
        friction: Option<Friction>,
    ) -> std::collections::HashMap<(usize, usize), f64> {
        let mut out = std::collections::HashMap::new();
        let DampingModel::PerConfiguration { min, max } = self.damping else { return out };
        let items: Vec<(usize, usize, &super::features::Feature)> = which
            .iter()
            .map(|&fi| &self.features.features[fi])
            .filter(|f| {
                f.kind.is_damping_level()
                    && pred[f.record].as_ref().is_some_and(|p| !p.alias[matching[f.record][f.mode]])
            })
            .map(|f| (self.config_of[f.record], matching[f.record][f.mode], f))
            .collect();
        let passes = if friction.is_some() { 3 } else { 1 };
        for _ in 0..passes {
            let mut acc: std::collections::HashMap<(usize, usize), (f64, f64)> = std::collections::HashMap::new();
            for &(c, j, f) in &items {
                let Some(p) = pred[f.record].as_ref() else { continue };
                let z0 = out.get(&(c, j)).copied().unwrap_or(f.measured);
                let extra = self.damping_feature(p, f, j, z0, friction) - z0;
                let w = 1.0 / (f.sigma * f.sigma);
                let e = acc.entry((c, j)).or_insert((0.0, 0.0));
                e.0 += w * (f.measured - extra);
                e.1 += w;
            }
            for (k, (sw, w)) in acc {
                out.insert(k, (sw / w).clamp(min, max));
            }
        }
        out
    }

    /// Number of profiled damping parameters of `which` (one per configuration and model mode with damping features).
    pub fn profiled_parameters(&self, matching: &Matching, which: &[usize]) -> usize {
        if !matches!(self.damping, DampingModel::PerConfiguration { .. }) {
            return 0;
        }
        let mut keys: Vec<(usize, usize)> = which
            .iter()
            .map(|&fi| &self.features.features[fi])
            .filter(|f| f.kind.is_damping_level())
            .map(|f| (self.config_of[f.record], matching[f.record][f.mode]))
            .collect();
        keys.sort_unstable();
        keys.dedup();
        keys.len()
    }

    /// Predicted modes with the damping of every record replaced by its profiled (per-configuration) value — what
    /// reports and plots show.
    pub fn predict_with_damping(
        &self,
        theta: &[f64],
        matching: &Matching,
    ) -> Result<Vec<Option<PredictedModes>>, ReconcileError> {
        let mut pred = self.predict(theta)?;
        let all: Vec<usize> = (0..self.features.len()).collect();
        let base = self.base_damping(&pred, matching, &all, self.friction(theta));
        for (r, p) in pred.iter_mut().enumerate() {
            if let Some(p) = p {
                for (j, z) in p.damping.iter_mut().enumerate() {
                    if let Some(v) = base.get(&(self.config_of[r], j)) {
                        *z = *v;
                    }
                }
            }
        }
        Ok(pred)
    }

    /// The friction of the model at `theta` (`None` without the friction candidate).
    pub fn friction(&self, theta: &[f64]) -> Option<Friction> {
        self.layout.extension(theta, self.options).friction
    }

    /// Damping of mode `j` as a whole decay sees it, from base ratio `z0`. With friction the envelope after a hit of
    /// initial displacement amplitude X0 at the sensor decays non-exponentially; the linear damping with the same
    /// ∫X dt (which sets the FRF peak and dominates a fit over the decay) is [`Friction::effective`]. X0 =
    /// |Φ(sensor)Φ(impact)|·|F̂(ω)|/ω from the measured force pulse.
    pub fn effective_damping(
        &self,
        p: &PredictedModes,
        record: usize,
        j: usize,
        z0: f64,
        friction: Option<Friction>,
    ) -> f64 {
        let Some(fr) = friction else { return z0 };
        let w = 2.0 * std::f64::consts::PI * p.frequency_hz[j];
        let fr = fr.for_mode(j, p.sensor_shape[j], w);
        let Some(fh) = self.measured[record].pulse_spectrum(p.frequency_hz[j]) else { return z0 };
        let x0 = p.modal_constant[j].abs() * fh / w;
        if !(x0.is_finite() && x0 > 0.0) {
            return z0;
        }
        fr.effective(z0, x0)
    }

    /// |H| of the model at its own mode `j` (modal sum, measured ζ where a measured mode is matched).
    pub fn peak_receptance(&self, p: &PredictedModes, matching: &[usize], record: usize, j: usize) -> f64 {
        self.peak_receptance_with(p, matching, record, j, None)
    }

    /// [`Evaluator::peak_receptance`] with friction gain γ: the mode's own term uses its effective damping (the
    /// measured whole-decay ζ of a nonlinear decay is not the ζ that shapes the FRF peak).
    pub fn peak_receptance_with(
        &self,
        p: &PredictedModes,
        matching: &[usize],
        record: usize,
        j: usize,
        friction: Option<Friction>,
    ) -> f64 {
        let wj = 2.0 * std::f64::consts::PI * p.frequency_hz[j];
        let mut h = Complex::new(0.0, 0.0);
        for l in 0..p.frequency_hz.len() {
            let wl = 2.0 * std::f64::consts::PI * p.frequency_hz[l];
            let measured =
                matching.iter().position(|&m| m == l).and_then(|i| self.measured[record].modes[i].damping.map(|d| d.0));
            let zeta = if friction.is_some() && l == j {
                self.effective_damping(p, record, l, measured.unwrap_or(p.damping[l]), friction)
            } else {
                measured.unwrap_or(p.damping[l])
            };
            h += p.modal_constant[l] / Complex::new(wl * wl - wj * wj, 2.0 * zeta * wl * wj);
        }
        h.norm() * p.chain_gain[j]
    }

    /// |receptance| of the model (sensor / impact) at `frequency_hz` with the model's damping and chain, for plots.
    pub fn receptance(&self, theta: &[f64], p: &PredictedModes, frequency_hz: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * frequency_hz;
        let mut h = Complex::new(0.0, 0.0);
        for l in 0..p.frequency_hz.len() {
            let wl = 2.0 * std::f64::consts::PI * p.frequency_hz[l];
            h += p.modal_constant[l] / Complex::new(wl * wl - w * w, 2.0 * p.damping[l] * wl * w);
        }
        h.norm() * chain_gain(&self.layout.extension(theta, self.options), frequency_hz, self.options)
    }
}
