//! Warnings and plot arrays that every analysis path (impact, free decay, FRF) reports the same way. Kept apart
//! from [`super::analyze`] (which dispatches to the paths) so that the paths do not depend on their dispatcher.

use super::analysis_types::PlotData;
use super::damping::HalfPower;
use super::preprocess::detect_clipping;
use super::spectrum::decimation_indices;
use super::types::{Channel, TimeSeries, Warning, WarningCode};

/// A clipping warning for a channel (and the last clipped sample), if it has flat runs at its extremes.
pub(crate) fn clipping_warning(x: &[f64], ch: &Channel, ts: &TimeSeries, min_run: usize) -> Option<(Warning, usize)> {
    detect_clipping(x, min_run).map(|c| {
        (
            Warning::new(
                WarningCode::Clipping,
                format!(
                    "{} samples in {} flat runs at the extremes ({:.4} / {:.4}) between {:.3} s and {:.3} s: sensor or ADC saturated",
                    c.clipped_samples,
                    c.runs,
                    c.min_value,
                    c.max_value,
                    ts.time_s(c.first_index),
                    ts.time_s(c.last_index)
                ),
            )
            .with_channel(&ch.name)
            .with_value(c.clipped_samples as f64),
            c.last_index,
        )
    })
}

/// Plot arrays of a spectrum, decimated to at most `max_points`, and the indices kept.
pub(crate) fn plot_from(freq: &[f64], mag: &[f64], unit: &str, max_points: usize) -> (PlotData, Vec<usize>) {
    let idx = decimation_indices(mag, max_points);
    (
        PlotData {
            frequency_hz: idx.iter().map(|&i| freq[i]).collect(),
            magnitude: idx.iter().map(|&i| mag[i]).collect(),
            magnitude_unit: unit.to_string(),
            phase_rad: None,
            coherence: None,
        },
        idx,
    )
}

/// The warning that a half-power width is limited by the frequency resolution.
pub(crate) fn resolution_warning(channel: &str, hp: &HalfPower) -> Warning {
    Warning::new(
        WarningCode::ResolutionLimitedHalfPower,
        format!("mode at {:.3} Hz: {}", hp.peak_frequency_hz, hp.damping.notes.join("; ")),
    )
    .with_channel(channel)
    .with_value(hp.width_bins)
}
