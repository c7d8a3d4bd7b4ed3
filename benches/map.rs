//! Benchmark of the L/D = 7 thesis map (8 gap × 10 force cells, `examples/thesis/parametric_map_ld7_gap_force.json`
//! with its default search and simulation settings): one run, cells in parallel on the rayon pool as the service
//! computes them (one part per cell). A single run takes minutes, so this is a timed binary rather than a criterion
//! loop: it prints the wall time, the summed cell CPU time and the slowest cells (which dominate: sustained-contact
//! cells at high force).
//!
//! `cargo bench --bench map` (release). `BORESIM_MAP_CELLS=N` limits the run to the first N cells;
//! `BORESIM_MAP_DOC=path.json` times another map document (e.g. with other search or ensemble settings).

use std::time::Instant;

use boresim::documents::JobDocument;
use boresim::jobs::{self, JobSpec, PartOutput};
use boresim::physics::{NeverCancel, NoProgress};
use rayon::prelude::*;

fn main() {
    let default = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/thesis/parametric_map_ld7_gap_force.json");
    let path = std::env::var("BORESIM_MAP_DOC").ok().filter(|p| !p.is_empty()).unwrap_or_else(|| default.to_owned());
    let doc: JobDocument =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("map document")).expect("document");
    println!("document: {path}");
    let spec = JobSpec::try_from(&doc).expect("valid map");
    let total = jobs::parts(&spec);
    let n = std::env::var("BORESIM_MAP_CELLS").ok().and_then(|v| v.parse().ok()).unwrap_or(total).min(total);
    let start = Instant::now();
    let timed: Vec<(usize, f64, PartOutput)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let t = Instant::now();
            let out = jobs::run_part(&spec, i, &NoProgress, &NeverCancel).expect("cell");
            eprintln!("cell {i:>2}: {:.1} s", t.elapsed().as_secs_f64());
            (i, t.elapsed().as_secs_f64(), out)
        })
        .collect();
    let wall = start.elapsed().as_secs_f64();
    let cpu: f64 = timed.iter().map(|t| t.1).sum();
    let mut slow: Vec<(usize, f64)> = timed.iter().map(|t| (t.0, t.1)).collect();
    slow.sort_by(|a, b| b.1.total_cmp(&a.1));
    println!(
        "parametric_map L/D 7, {n} of {total} cells, {} threads: wall {wall:.1} s, summed cell time {cpu:.1} s",
        rayon::current_num_threads()
    );
    println!("slowest cells (index: s): {:?}", &slow[..slow.len().min(8)]);
    if n == total {
        let parts = timed.into_iter().map(|t| t.2).collect();
        let t = Instant::now();
        let merged = jobs::merge(&spec, parts).expect("merge");
        println!("merge: {:.3} s", t.elapsed().as_secs_f64());
        if let jobs::JobOutput::ParametricMap(m) = merged {
            print_minimum_region(&spec, &m);
        }
    }
}

/// The README's comparison with the thesis: for every force, the gap with the smallest peak RMS (and the RMS of
/// every gap, in µm).
fn print_minimum_region(spec: &JobSpec, m: &boresim::jobs::map::ParametricMapOutput) {
    let JobSpec::ParametricMap(job) = spec else { return };
    if m.axes.len() != 2 {
        return;
    }
    let base_gap_mm = job.setup().damper.as_ref().map_or(0.0, |d| d.diametral_clearance_m() * 1e3);
    let base_force_n = job.setup().force_x_n;
    let (gaps, forces) = (&m.axes[0].values, &m.axes[1].values);
    println!("force_x [N] | optimal gap [mm] | peak RMS per gap [µm] ({:?} × {base_gap_mm:.3} mm)", gaps);
    for (fi, f) in forces.iter().enumerate() {
        let rms: Vec<f64> = (0..gaps.len()).map(|gi| m.cells[gi * forces.len() + fi].peak_rms_x_m).collect();
        let best = (0..gaps.len()).min_by(|&a, &b| rms[a].total_cmp(&rms[b])).unwrap_or(0);
        let list: Vec<String> = rms.iter().map(|r| format!("{:.1}", r * 1e6)).collect();
        println!("{:.2} | {:.3} | {}", f * base_force_n, gaps[best] * base_gap_mm, list.join(" "));
    }
}
