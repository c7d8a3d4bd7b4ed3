//! Blind generator of impact-hammer recording sets of the thesis boring bar (dev-only test support).
//!
//! Each set: 5–9 overhangs of the 16 mm bar in its 105 mm Winkler bushing, one hit each plus softer repeats,
//! through a randomised measurement chain, with at most one concealed effect (see `effects::NAMES`). The physics
//! is this module's own (finite elements in `fe`, modal time response in `response`, analog chain in `filter` and
//! `chain`); nothing is shared with the product. The set's directory gets the CSVs, `manifest.json` (what the
//! rig's user knows) and `truth.json` (what was concealed).
#![allow(dead_code)]

pub mod chain;
pub mod detect;
pub mod dmath;
pub mod effects;
pub mod fe;
pub mod filter;
pub mod io;
pub mod model;
mod records;
pub mod response;
pub mod rnd;

use rnd::{Rnd, mix};
use std::path::{Path, PathBuf};

/// What a set conceals.
#[derive(Clone, Debug, PartialEq)]
pub enum SetKind {
    Control,
    /// one of `effects::NAMES`
    Effect(&'static str),
}

/// What a set really is (mirrors truth.json).
#[derive(Clone, Debug)]
pub struct SetTruth {
    pub effect: Option<String>,
    pub form: String,
    pub dir: PathBuf,
    pub seed: u64,
    /// the set's CSV files (as listed in the manifest)
    pub files: Vec<String>,
    /// (file, reason) of the records a careful engineer would reject
    pub bad_records: Vec<(String, String)>,
    /// the detectability figure (null for controls)
    pub detectability: serde_json::Value,
    /// the complete truth.json
    pub json: serde_json::Value,
}

/// The exam: 36 sets for `master_seed` — every effect 3 times (each with its own seed) and 6 controls, in an
/// order shuffled by the master seed (fixed for that seed).
pub fn corpus_plan(master_seed: u64) -> Vec<(u64, SetKind)> {
    let mut kinds: Vec<SetKind> = Vec::new();
    for _ in 0..3 {
        kinds.extend(effects::NAMES.iter().map(|n| SetKind::Effect(n)));
    }
    kinds.extend((0..6).map(|_| SetKind::Control));
    let mut r = Rnd::new(master_seed, 0x706c_616e);
    for i in (1..kinds.len()).rev() {
        kinds.swap(i, r.index(i + 1));
    }
    kinds.into_iter().enumerate().map(|(i, k)| (mix(master_seed ^ mix(0x5e7 + i as u64)), k)).collect()
}

/// Writes one set into `dir` (created; give a new or empty one — files of the same names are overwritten, others
/// are left alone) and returns its truth. Same seed and kind → byte-identical files.
pub fn generate_set(seed: u64, kind: &SetKind, dir: &Path) -> Result<SetTruth, String> {
    if let SetKind::Effect(name) = kind
        && !effects::NAMES.contains(name)
    {
        return Err(format!("unknown effect {name}"));
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    records::generate(seed, kind, dir)
}
