//! A 9-recording reconcile: the public control set `tests/data/hammer-ld3-9-control/` (nine 1 s hammer records of
//! the thesis bar at L/D 3 … 9 and two repeat hits, 12.8 kHz, 4.5 kHz low-pass on both channels) against the thesis
//! model with the clamp modulus uncertain and damping per configuration, every candidate of the library (singles,
//! then pairs), leave one configuration out — `examples/reconcile/hammer_control.json`, through the job path. The
//! measured time covers the whole job: reading and analysing the nine recordings, the baseline calibration, every
//! candidate fit with its validation folds, and the report with its plots. One timed run is printed first; criterion
//! then takes 10 samples.
//! Run: `cargo bench --bench reconcile -- --warm-up-time 1 --measurement-time 1`.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use boresim::documents::recordings::DirResolver;
use boresim::documents::{JobDocument, JobResultDoc, to_spec};
use boresim::jobs;
use boresim::physics::{NeverCancel, NoProgress};
use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/reconcile");
    let doc: JobDocument =
        serde_json::from_str(&std::fs::read_to_string(dir.join("hammer_control.json")).unwrap()).unwrap();
    let run = || {
        let spec = to_spec(&doc, &DirResolver(dir.clone())).expect("job document");
        jobs::run(&spec, &NoProgress, &NeverCancel).expect("reconcile")
    };
    let t = Instant::now();
    let out = run();
    let v = serde_json::to_value(JobResultDoc::from(&out)).unwrap();
    println!(
        "9-recording reconcile: {:.1} s wall, {} modal solves; verdict: {}",
        t.elapsed().as_secs_f64(),
        v["modal_solves"],
        v["verdict"]
    );
    let mut g = c.benchmark_group("reconcile");
    g.sampling_mode(SamplingMode::Flat).sample_size(10);
    g.bench_function("control set, 9 recordings, all candidates", |b| b.iter(|| black_box(run())));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
