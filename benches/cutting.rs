//! Benchmark of a 20 × 20 simulated-stability scan (`examples/cutting/scan_20x20_ld7_tap_test.json`: the thesis
//! L/D 7 bar's first mode as a tap-test mode, 2000–6000 rpm × 2–40 µm, default simulation settings): one run, cells
//! in parallel on the rayon pool as the service computes them (one part per cell), plus one single cut timed alone.
//! A timed binary rather than a criterion loop: it prints wall time, summed cell time and steps per second.
//!
//! `cargo bench --bench cutting` (release). `BORESIM_SCAN_DOC=path.json` times another scan document.

use std::time::Instant;

use boresim::documents::JobDocument;
use boresim::jobs::{self, JobOutput, JobSpec, PartOutput};
use boresim::physics::{NeverCancel, NoProgress};
use rayon::prelude::*;

fn main() {
    let default = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/cutting/scan_20x20_ld7_tap_test.json");
    let path = std::env::var("BORESIM_SCAN_DOC").ok().filter(|p| !p.is_empty()).unwrap_or_else(|| default.to_owned());
    let doc: JobDocument =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("scan document")).expect("document");
    println!("document: {path}");
    let spec = JobSpec::try_from(&doc).expect("valid scan");
    let n = jobs::parts(&spec);
    // one cell alone first (warms the allocator and the page cache)
    let t = Instant::now();
    jobs::run_part(&spec, 0, &NoProgress, &NeverCancel).expect("cell 0");
    println!("one cell alone: {:.1} ms", 1e3 * t.elapsed().as_secs_f64());
    let start = Instant::now();
    let timed: Vec<(f64, PartOutput)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let t = Instant::now();
            let out = jobs::run_part(&spec, i, &NoProgress, &NeverCancel).expect("cell");
            (t.elapsed().as_secs_f64(), out)
        })
        .collect();
    let wall = start.elapsed().as_secs_f64();
    let cpu: f64 = timed.iter().map(|t| t.0).sum();
    let parts = timed.into_iter().map(|t| t.1).collect();
    let merged = jobs::merge(&spec, parts).expect("merge");
    println!(
        "cutting_scan, {n} cells, {} threads: wall {wall:.2} s, summed cell time {cpu:.2} s ({:.1} ms per cell)",
        rayon::current_num_threads(),
        1e3 * cpu / n as f64
    );
    if let JobOutput::CuttingScan(s) = merged {
        let mut worst: f64 = 0.0;
        for b in &s.boundary {
            if let (Some(d), Some(l)) = (b.depth_m, b.linear_limit_m) {
                worst = worst.max((d / l - 1.0).abs());
            }
        }
        println!("largest |simulated boundary / linear limit − 1| over the speeds: {:.1} %", 100.0 * worst);
    }
}
