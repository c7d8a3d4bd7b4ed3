//! Benchmark of the exact modal solve: the 7 thesis overhangs (L/D = 3…9) × 4 modes, and the reconciliation-sized
//! case, one 2-mode solve of the thesis L/D 7 bar. The `general_` cases run the general (matrix-exponential piece)
//! path on the same bars, for the before/after comparison on one build.
//! Run: `cargo bench --bench modal` (on a loaded machine: `taskset -c 1 cargo bench --bench modal`).

use boresim::physics::beam::{BoringBar, ModalSolution};
use criterion::{Criterion, criterion_group, criterion_main};

fn seven_overhangs_four_modes(c: &mut Criterion) {
    let models: Vec<_> =
        (3..=9).map(|ld| BoringBar::thesis(ld as f64 * 0.016, 4.25e10).beam_model().unwrap()).collect();
    c.bench_function("modal_exact_7_overhangs_x_4_modes", |b| {
        b.iter(|| {
            for m in &models {
                let s = ModalSolution::solve(std::hint::black_box(m), 4).unwrap();
                std::hint::black_box(s.modes()[3].frequency_hz);
            }
        })
    });
    c.bench_function("general_7_overhangs_x_4_modes", |b| {
        b.iter(|| {
            for m in &models {
                let s = ModalSolution::solve_general(std::hint::black_box(m), 4).unwrap();
                std::hint::black_box(s.modes()[3].frequency_hz);
            }
        })
    });
}

fn ld7_two_modes(c: &mut Criterion) {
    let model = BoringBar::thesis(7.0 * 0.016, 4.25e10).beam_model().unwrap();
    c.bench_function("modal_exact_ld7_2_modes", |b| {
        b.iter(|| {
            let s = ModalSolution::solve(std::hint::black_box(&model), 2).unwrap();
            std::hint::black_box(s.modes()[1].frequency_hz)
        })
    });
    c.bench_function("general_ld7_2_modes", |b| {
        b.iter(|| {
            let s = ModalSolution::solve_general(std::hint::black_box(&model), 2).unwrap();
            std::hint::black_box(s.modes()[1].frequency_hz)
        })
    });
}

criterion_group!(benches, seven_overhangs_four_modes, ld7_two_modes);
criterion_main!(benches);
