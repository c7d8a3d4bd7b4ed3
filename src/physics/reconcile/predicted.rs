//! What a model predicts for one record: its modes, the aliases of those above the Nyquist frequency, the chain's
//! lines and the slots of unexplained persistent lines, and the measured → model matching over them.

use nalgebra::Complex;

use super::matching::match_modes_masked;
use crate::physics::signal::Lowpass;

/// Predicted modes of one record.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictedModes {
    pub frequency_hz: Vec<f64>,
    /// Φ(sensor)·Φ(impact) [1/kg].
    pub modal_constant: Vec<f64>,
    /// Φ(sensor) of the mass-normalised mode [1/√kg] (what turns a modal friction force into a decrement there).
    pub sensor_shape: Vec<f64>,
    /// Damping ratio of each mode (model values).
    pub damping: Vec<f64>,
    /// |gain| of the measurement chain at each mode.
    pub chain_gain: Vec<f64>,
    /// Phase of the measurement chain's gain at each mode [rad] (what turns a real modal constant).
    pub chain_phase: Vec<f64>,
    /// The entry is the alias of a mode above the Nyquist frequency folded into the band (it may or may not be seen:
    /// matching it is optional, and only its frequency is compared).
    pub alias: Vec<bool>,
    /// The entry may be matched to a measured mode (empty: every entry).
    pub visible: Vec<bool>,
    /// The entry is an *unexplained line*: the slot a persistent measured line takes when the model produces nothing
    /// near it, with the stand-in frequency its frequency feature is compared with (empty: none), [`GHOST_SIGMAS`]
    /// standard deviations off. Matching it costs ln²(stand-in/line).
    pub ghost: Vec<Option<f64>>,
}

impl PredictedModes {
    /// Appends one alias slot per mode, after the modes themselves, for a record sampled at `fs` behind the declared
    /// low-pass `lp`: slot n + k is always the alias of mode k, so the number of entries and every entry's meaning
    /// stay fixed while parameters move (a matching computed at one θ stays valid at the next, and an alias may cross
    /// a mode). The alias of a mode above the Nyquist frequency lies at f_a = |f − fs·round(f/fs)| (continuous in f:
    /// below Nyquist it is the mode itself), keeps the mode's decay rate (ζ_a = ζ f/f_a) and reaches H1 weighted by
    /// |G(f)/G(f_a)| (the force's own spectrum ratio is taken as 1). Only aliases that could be seen — of a mode above
    /// Nyquist, away from the fold, above −40 dB of that weight — are offered to the matching (`visible`).
    pub(super) fn with_aliases(mut self, fs: f64, lp: &Lowpass) -> Self {
        let n = self.frequency_hz.len();
        self.visible = vec![true; n];
        for k in 0..n {
            let f = self.frequency_hz[k];
            let fa = (f - fs * (f / fs).round()).abs().max(1e-6 * fs);
            let weight = lp.response(f).norm() / lp.response(fa).norm().max(1e-12);
            self.visible.push(f > 0.5 * fs && fa >= 0.02 * fs && weight >= 1e-2);
            self.frequency_hz.push(fa);
            self.modal_constant.push(self.modal_constant[k]);
            self.damping.push((self.damping[k] * f / fa).min(0.9));
            self.chain_gain.push(self.chain_gain[k] * weight);
            self.chain_phase.push(self.chain_phase[k]);
            self.sensor_shape.push(self.sensor_shape[k]);
            self.alias.push(true);
        }
        self
    }

    /// Appends the frequency-only lines after the modes and aliases: a line of the chain (`(f, None)`: the mounted
    /// sensor's own resonance, which shows in H1 at f_s) or the unexplained-line slot of a persistent measured line
    /// (`(f, Some(stand_in_hz))`, matched at ln²(stand_in/f) on top of [`ALIAS_COST`]). Their modal constant is 0, so no
    /// receptance sum sees them.
    pub(super) fn with_lines(mut self, lines: &[(f64, Option<f64>)]) -> Self {
        let n = self.frequency_hz.len();
        if self.visible.is_empty() {
            self.visible = vec![true; n];
        }
        self.ghost.resize(n, None);
        for &(f, ghost) in lines {
            self.frequency_hz.push(f);
            self.modal_constant.push(0.0);
            self.damping.push(0.01);
            self.chain_gain.push(1.0);
            self.chain_phase.push(0.0);
            self.sensor_shape.push(0.0);
            self.alias.push(true);
            self.visible.push(true);
            self.ghost.push(ghost);
        }
        self
    }

    /// Whether entry `j` is an unexplained-line slot.
    pub fn is_ghost(&self, j: usize) -> bool {
        self.ghost.get(j).is_some_and(|g| g.is_some())
    }

    /// Measured → model assignment over the entries the matching may use (modes, and aliases that could be seen).
    /// An unexplained-line slot costs its own cost on top of an alias's; a masked mode costs nothing when skipped.
    pub(super) fn matching_of(&self, measured_hz: &[f64]) -> Vec<usize> {
        let usable: Vec<usize> =
            (0..self.frequency_hz.len()).filter(|&j| self.visible.get(j).copied().unwrap_or(true)).collect();
        let hz: Vec<f64> = usable.iter().map(|&j| self.frequency_hz[j]).collect();
        let opt: Vec<bool> = usable.iter().map(|&j| self.alias[j]).collect();
        // a slot costs the ln² of its stand-in frequency against its line's
        let extra: Vec<f64> = usable
            .iter()
            .map(|&j| self.ghost.get(j).copied().flatten().map_or(0.0, |g| (g / self.frequency_hz[j]).ln().powi(2)))
            .collect();
        let masked = self.masked();
        let free: Vec<bool> = usable.iter().map(|&j| masked.get(j).copied().unwrap_or(false)).collect();
        match_modes_masked(measured_hz, &hz, &opt, &extra, &free).into_iter().map(|j| usable[j]).collect()
    }

    /// Per entry: a mode (not an alias or a line) whose own receptance peak |A_k|/(2ζ_k ω_k²) is below the other
    /// modes' summed receptance at its frequency — under a stronger neighbour's skirt, it cannot show as a peak of its
    /// own in any record, so a record that shows no peak there says nothing against the model.
    pub(super) fn masked(&self) -> Vec<bool> {
        let two_pi = 2.0 * std::f64::consts::PI;
        let modes: Vec<usize> = (0..self.frequency_hz.len()).filter(|&j| !self.alias[j]).collect();
        let term = |l: usize, w: f64| {
            let wl = two_pi * self.frequency_hz[l];
            let a = Complex::from_polar(self.modal_constant[l] * self.chain_gain[l], self.chain_phase[l]);
            a / Complex::new(wl * wl - w * w, 2.0 * self.damping[l] * wl * w)
        };
        let mut out = vec![false; self.frequency_hz.len()];
        for &k in &modes {
            let w = two_pi * self.frequency_hz[k];
            let own = term(k, w).norm();
            let others: Complex<f64> = modes.iter().filter(|&&l| l != k).map(|&l| term(l, w)).sum();
            out[k] = own.is_finite() && others.norm() > own;
        }
        out
    }
}

/// The shared entries `..k` of `p` (modes, aliases, the chain's lines) followed by every group member's
/// unexplained-line slots: the prediction a pool of several records' modes is matched against.
pub(super) fn merged_slots<'a>(
    p: &PredictedModes,
    k: usize,
    members: impl Iterator<Item = Option<&'a PredictedModes>>,
) -> PredictedModes {
    let mut m = PredictedModes {
        frequency_hz: p.frequency_hz[..k].to_vec(),
        modal_constant: p.modal_constant[..k].to_vec(),
        sensor_shape: p.sensor_shape[..k].to_vec(),
        damping: p.damping[..k].to_vec(),
        chain_gain: p.chain_gain[..k].to_vec(),
        chain_phase: p.chain_phase[..k].to_vec(),
        alias: p.alias[..k].to_vec(),
        visible: p.visible.get(..k).map_or_else(Vec::new, <[bool]>::to_vec),
        ghost: p.ghost.get(..k).map_or_else(Vec::new, <[Option<f64>]>::to_vec),
    };
    let lines: Vec<(f64, Option<f64>)> = members
        .flatten()
        .flat_map(|q| (k..q.frequency_hz.len()).filter(|&j| q.is_ghost(j)).map(|j| (q.frequency_hz[j], q.ghost[j])))
        .collect();
    if !lines.is_empty() {
        m = m.with_lines(&lines);
    }
    m
}

/// The residual of a persistent line left unexplained (its frequency feature), in standard deviations: the χ² cost
/// 10² = 100 of a line the model does not produce. Large enough that a baseline leaving lines unexplained is not
/// consistent with noise; bounded, so that such a line cannot drag the calibration of the bar's own modes (before,
/// it was matched to whatever entry lay nearest, thousands of σ away, and decided the fit).
pub const GHOST_SIGMAS: f64 = 10.0;

#[cfg(test)]
mod tests {
    use super::*;

    fn two_modes() -> PredictedModes {
        PredictedModes {
            frequency_hz: vec![1000.0, 3000.0],
            modal_constant: vec![1.0, 1.0],
            sensor_shape: vec![1.0, 1.0],
            damping: vec![0.01, 0.01],
            chain_gain: vec![1.0, 1.0],
            chain_phase: vec![0.0, 0.0],
            alias: vec![false, false],
            visible: Vec::new(),
            ghost: Vec::new(),
        }
    }

    #[test]
    fn merged_slots_keep_the_shared_entries_and_every_members_lines() {
        // hit 1 shows a persistent line at 2000 Hz, hit 2 misses it: their predictions differ only in that slot
        let hit1 = two_modes().with_lines(&[(2000.0, Some(2010.0))]);
        let hit2 = two_modes();
        let merged = merged_slots(&hit1, 2, [Some(&hit1), Some(&hit2)].into_iter());
        assert_eq!(merged.frequency_hz, vec![1000.0, 3000.0, 2000.0]);
        assert_eq!(merged.ghost, vec![None, None, Some(2010.0)]);
        assert!(merged.is_ghost(2) && !merged.is_ghost(1));
        // the pooled modes of both hits: the line takes its slot, the bar's modes their own entries
        assert_eq!(merged.matching_of(&[1000.0, 2000.0, 3000.0]), vec![0, 2, 1]);
        // no member with a line: the shared entries alone
        let bare = merged_slots(&hit1, 2, [Some(&hit2)].into_iter());
        assert_eq!(bare.frequency_hz, vec![1000.0, 3000.0]);
        assert_eq!(bare.matching_of(&[1000.0, 3000.0]), vec![0, 1]);
    }
}
