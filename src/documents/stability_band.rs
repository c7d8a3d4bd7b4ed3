//! The `stability` job's uncertainty band (issue 15 item 5): the request part (`band`) and the result part.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::jobs::stability::{BAND_BASIS, StabilityBand};

/// An uncertainty band of the stability limit: quantiles of the limiting depth at evenly spaced spindle speeds over
/// `spindle_speed_rpm`, by seeded Monte Carlo (each mode's f_n, k and ζ drawn from a normal with its `uncertainty`,
/// truncated to the physical range) and by linearisation beside it. Needs explicit modes with `uncertainty` (a bar
/// model's modes have none).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BandDoc {
    /// Probabilities of the quantiles, each in (0, 1), ascending without repeats (1…20 of them); default
    /// [0.05, 0.5, 0.95].
    #[serde(default = "default_probabilities")]
    pub probabilities: Vec<f64>,
    /// Monte Carlo draws (100…100000); default 2000.
    #[serde(default = "default_draws")]
    pub draws: usize,
    /// Seed of the draws (the same seed gives the same band on any machine); default 1.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// How many evenly spaced spindle speeds over `spindle_speed_rpm` (both ends included) the band is computed at
    /// (2…2000); default 200.
    #[serde(default = "default_speeds")]
    pub speeds: usize,
}

fn default_probabilities() -> Vec<f64> {
    vec![0.05, 0.5, 0.95]
}

fn default_draws() -> usize {
    2000
}

/// As a safe-depth `confidence`'s default seed.
fn default_seed() -> u64 {
    1
}

fn default_speeds() -> usize {
    200
}

/// The band of the stability limit in a `stability` result: quantiles `[probability][speed]`.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
pub struct StabilityBandDoc {
    /// The band's spindle speeds [rpm], evenly spaced over the job's range.
    pub spindle_speed_rpm: Vec<f64>,
    /// Probabilities of the quantiles, as requested.
    pub probabilities: Vec<f64>,
    /// The stability limit with the nominal modes at these speeds [m] (the envelope there).
    pub nominal_depth_m: Vec<f64>,
    /// Monte Carlo quantiles of the limit [m], `[probability][speed]`.
    pub monte_carlo_depth_m: Vec<Vec<f64>>,
    /// Linearised quantiles of the limit, nominal + z_p · σ [m], `[probability][speed]`.
    pub linearised_depth_m: Vec<Vec<f64>>,
    /// σ of the linearised limit [m], per speed.
    pub linearised_std_m: Vec<f64>,
    pub draws: usize,
    pub seed: u64,
    /// Draws of a parameter outside its physical range that were redrawn (truncation); many say the band is far
    /// from normal.
    pub redraws: usize,
    /// What was drawn and how the quantiles were formed.
    pub basis: String,
}

impl From<&StabilityBand> for StabilityBandDoc {
    fn from(b: &StabilityBand) -> Self {
        let k = &b.band;
        StabilityBandDoc {
            spindle_speed_rpm: k.spindle_speeds_rpm.clone(),
            probabilities: k.probabilities.clone(),
            nominal_depth_m: k.nominal_m.clone(),
            monte_carlo_depth_m: k.monte_carlo_m.clone(),
            linearised_depth_m: k.linearised_m.clone(),
            linearised_std_m: k.linearised_std_m.clone(),
            draws: k.draws,
            seed: b.seed,
            redraws: k.redraws,
            basis: BAND_BASIS.to_string(),
        }
    }
}
