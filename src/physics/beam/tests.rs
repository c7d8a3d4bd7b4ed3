//! Known-answer tests of the exact modal path and each model extension.
//!
//! References:
//! * Blevins, *Formulas for Natural Frequency and Mode Shape* (1979), Table 8-1: uniform beam roots.
//! * Han, Benaroya & Wei, "Dynamics of transversely vibrating beams using four engineering theories",
//!   J. Sound Vib. 225(5), 1999, hinged–hinged Timoshenko frequency equation (their Eq. for the Timoshenko model):
//!   (ρAω² − κGAα²)(ρIω² − EIα² − κGA) − (κGAα)² = 0, α = nπ/L.
//! * Classical cantilever with a tip mass (Blevins Table 8-1 case; also Laura, Pombo & Susemihl, J. Sound Vib.
//!   37(2), 1974): 1 + cos λ cosh λ + λ M̄ (cos λ sinh λ − sin λ cosh λ) = 0, M̄ = m_tip/(ρAL).
//! * Rayleigh's massless-spring estimate for a heavy central mass on a pinned–pinned beam:
//!   ω² ≈ (48EI/L³)/(M + (17/35) ρAL).

use super::*;
use approx::assert_relative_eq;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

fn steel() -> Material {
    Material { youngs_modulus_pa: 2.0e11, density_kg_m3: 7860.0, poisson_ratio: 0.3 }
}

fn uniform(
    theory: BeamTheory,
    section: Section,
    l: f64,
    back: EndSupport,
    tip: EndSupport,
    att: Vec<Attachment>,
) -> BeamModel {
    BeamModel::new(steel(), theory, vec![Span { length_m: l, section, foundation_n_m2: 0.0 }], att, back, tip).unwrap()
}

/// Bisection on a sign change of `f` in [a, b] (test helper; the determinant here is well conditioned).
fn root(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let mut fa = f(a);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let fm = f(m);
        if fa * fm <= 0.0 {
            b = m;
        } else {
            a = m;
            fa = fm;
        }
    }
    0.5 * (a + b)
}

#[test]
fn cantilever_roots_are_exact() {
    let sec = Section::solid_circle(0.016, 0.3);
    let model = uniform(BeamTheory::EulerBernoulli, sec, 0.3, EndSupport::Clamped, EndSupport::Free, vec![]);
    let sol = ModalSolution::solve(&model, 5).unwrap();
    let c = (2.0e11 * sec.second_moment_m4 / (7860.0 * sec.area_m2)).sqrt();
    let roots = [
        1.875_104_068_711_961,
        4.694_091_132_974_175,
        7.854_757_438_237_613,
        10.995_540_734_875_47,
        14.137_168_391_046_47,
    ];
    // 2e-11: with a rigid clamp the general path's count and det K are rounding noise within ±1.2e-11 of mode 1
    // (measured on a 2e-12 grid), so any root search lands somewhere in that band
    for (m, bl) in sol.modes().iter().zip(roots) {
        let exact = (bl / 0.3_f64).powi(2) * c / TWO_PI;
        assert_relative_eq!(m.frequency_hz, exact, max_relative = 2e-11);
    }
    // static tip stiffness 3EI/L³ and normalisation
    let k = sol.static_tip_stiffness_n_m().unwrap();
    assert_relative_eq!(k, 3.0 * 2.0e11 * sec.second_moment_m4 / 0.3_f64.powi(3), max_relative = 1e-10);
    assert!(sol.diagnostics().max_normalisation_error < 1e-10);
    // Φ(tip) of a mass-normalised cantilever mode is 2/√(ρAL) for every mode
    let tip_exact = 2.0 / (7860.0 * sec.area_m2 * 0.3_f64).sqrt();
    for m in sol.modes() {
        assert_relative_eq!(m.tip_phi, tip_exact, max_relative = 1e-8);
    }
}

#[test]
fn timoshenko_hinged_hinged_matches_analytic_reduction() {
    // A stubby bar (L/D = 4) where shear matters: D = 25 mm, L = 100 mm.
    let sec = Section::solid_circle(0.025, 0.3);
    let l = 0.1;
    let eb = uniform(BeamTheory::EulerBernoulli, sec, l, EndSupport::Pinned, EndSupport::Pinned, vec![]);
    let ti = uniform(BeamTheory::Timoshenko, sec, l, EndSupport::Pinned, EndSupport::Pinned, vec![]);
    let s_eb = ModalSolution::solve(&eb, 4).unwrap();
    let s_ti = ModalSolution::solve(&ti, 4).unwrap();
    let m = steel();
    let (ea, ei, ra, ri) = (
        m.youngs_modulus_pa * sec.area_m2,
        m.youngs_modulus_pa * sec.second_moment_m4,
        m.density_kg_m3 * sec.area_m2,
        m.density_kg_m3 * sec.second_moment_m4,
    );
    let _ = ea;
    let kga = sec.shear_coefficient * m.shear_modulus_pa() * sec.area_m2;
    for n in 1..=4 {
        let a = n as f64 * std::f64::consts::PI / l;
        // quadratic in x = ω²: (ρA x − κGAα²)(ρI x − EIα² − κGA) − (κGAα)² = 0, lower root
        let qa = ra * ri;
        let qb = -(ra * (ei * a * a + kga) + ri * kga * a * a);
        let qc = kga * a * a * (ei * a * a + kga) - (kga * a).powi(2);
        let x = (-qb - (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        let f_timo = x.sqrt() / TWO_PI;
        let f_eb = (ei / ra).sqrt() * a * a / TWO_PI;
        assert_relative_eq!(s_eb.modes()[n - 1].frequency_hz, f_eb, max_relative = 1e-11);
        assert_relative_eq!(s_ti.modes()[n - 1].frequency_hz, f_timo, max_relative = 1e-9);
        let reduction = 1.0 - f_timo / f_eb;
        let measured = 1.0 - s_ti.modes()[n - 1].frequency_hz / s_eb.modes()[n - 1].frequency_hz;
        assert_relative_eq!(measured, reduction, max_relative = 1e-6);
        assert!(reduction > 0.01 * n as f64, "shear must matter here (mode {n}: {reduction})");
    }
}

#[test]
fn tip_mass_matches_classical_frequency_equation() {
    let sec = Section::solid_circle(0.016, 0.3);
    let l = 0.2;
    let m_beam = 7860.0 * sec.area_m2 * l;
    for ratio in [0.2, 1.0, 5.0] {
        let mt = ratio * m_beam;
        let model = uniform(
            BeamTheory::EulerBernoulli,
            sec,
            l,
            EndSupport::Clamped,
            EndSupport::Free,
            vec![Attachment::PointMass { z_m: l, mass_kg: mt, rotary_inertia_kg_m2: 0.0 }],
        );
        let sol = ModalSolution::solve(&model, 3).unwrap();
        let c = (2.0e11 * sec.second_moment_m4 / (7860.0 * sec.area_m2)).sqrt();
        let f = |x: f64| 1.0 + x.cos() * x.cosh() + x * ratio * (x.cos() * x.sinh() - x.sin() * x.cosh());
        // bracket roots by scanning (the equation is well scaled for λ < 12)
        let mut roots = Vec::new();
        let mut a = 0.05;
        while roots.len() < 3 {
            let b = a + 0.01;
            if f(a) * f(b) < 0.0 {
                roots.push(root(f, a, b));
            }
            a = b;
        }
        for (m, lam) in sol.modes().iter().zip(roots) {
            assert_relative_eq!(m.frequency_hz, (lam / l).powi(2) * c / TWO_PI, max_relative = 1e-9);
        }
    }
}

/// Clamped–free beam with a tip body (mass m, rotary inertia J): the 4×4 boundary determinant written directly
/// from the classical solution w = C1 cos λx + C2 sin λx + C3 cosh λx + C4 sinh λx.
fn tip_body_determinant(lam: f64, l: f64, ei: f64, rho_a: f64, m: f64, j: f64) -> f64 {
    let w2 = lam.powi(4) * ei / rho_a; // ω²
    let x = lam * l;
    let (c, s, ch, sh) = (x.cos(), x.sin(), x.cosh(), x.sinh());
    // rows: w(0)=0, w'(0)=0, and at the tip the body's inertia loads the beam: with P = −EI w'''(L) the applied
    // force and C = EI w''(L) the applied couple (a static tip load P gives w''' = −P/EI), P = ω² m w(L) and
    // C = ω² J w′(L)
    let r1 = [1.0, 0.0, 1.0, 0.0];
    let r2 = [0.0, 1.0, 0.0, 1.0];
    let d = |k: usize| -> [f64; 4] {
        // k-th derivative / λ^k of the four functions at L
        match k % 4 {
            0 => [c, s, ch, sh],
            1 => [-s, c, sh, ch],
            2 => [-c, -s, ch, sh],
            _ => [s, -c, sh, ch],
        }
    };
    let (d0, d1, d2, d3) = (d(0), d(1), d(2), d(3));
    let r3: Vec<f64> = (0..4).map(|i| ei * lam * lam * d2[i] - w2 * j * lam * d1[i]).collect();
    let r4: Vec<f64> = (0..4).map(|i| ei * lam.powi(3) * d3[i] + w2 * m * d0[i]).collect();
    let mat = nalgebra::Matrix4::from_row_slice(&[
        r1[0], r1[1], r1[2], r1[3], r2[0], r2[1], r2[2], r2[3], r3[0], r3[1], r3[2], r3[3], r4[0], r4[1], r4[2], r4[3],
    ]);
    mat.determinant()
}

#[test]
fn tip_mass_with_rotary_inertia_matches_boundary_determinant() {
    let sec = Section::solid_circle(0.016, 0.3);
    let (l, ei, rho_a) = (0.15, 2.0e11 * sec.second_moment_m4, 7860.0 * sec.area_m2);
    let (m, j) = (0.05, 4.0e-6);
    let model = uniform(
        BeamTheory::EulerBernoulli,
        sec,
        l,
        EndSupport::Clamped,
        EndSupport::Free,
        vec![Attachment::PointMass { z_m: l, mass_kg: m, rotary_inertia_kg_m2: j }],
    );
    let sol = ModalSolution::solve(&model, 3).unwrap();
    for mode in sol.modes() {
        let lam = (mode.omega_rad_s.powi(2) * rho_a / ei).powf(0.25);
        let g = |x: f64| tip_body_determinant(x, l, ei, rho_a, m, j);
        let exact = root(g, lam * (1.0 - 1e-4), lam * (1.0 + 1e-4));
        assert!(
            g(lam * (1.0 - 1e-4)) * g(lam * (1.0 + 1e-4)) < 0.0,
            "determinant must change sign at mode {}",
            mode.number
        );
        assert_relative_eq!(lam, exact, max_relative = 1e-9);
    }
    // and rotary inertia lowers every frequency relative to the same mass without it
    let plain = uniform(
        BeamTheory::EulerBernoulli,
        sec,
        l,
        EndSupport::Clamped,
        EndSupport::Free,
        vec![Attachment::PointMass { z_m: l, mass_kg: m, rotary_inertia_kg_m2: 0.0 }],
    );
    let p = ModalSolution::solve(&plain, 3).unwrap();
    for (a, b) in sol.modes().iter().zip(p.modes()) {
        assert!(a.frequency_hz < b.frequency_hz);
    }
}

#[test]
fn heavy_central_mass_approaches_rayleigh() {
    let sec = Section::solid_circle(0.016, 0.3);
    let l = 0.4;
    let m_beam = 7860.0 * sec.area_m2 * l;
    let mass = 50.0 * m_beam;
    let model = uniform(
        BeamTheory::EulerBernoulli,
        sec,
        l,
        EndSupport::Pinned,
        EndSupport::Pinned,
        vec![Attachment::PointMass { z_m: l / 2.0, mass_kg: mass, rotary_inertia_kg_m2: 0.0 }],
    );
    let sol = ModalSolution::solve(&model, 1).unwrap();
    let k = 48.0 * 2.0e11 * sec.second_moment_m4 / l.powi(3);
    let rayleigh = (k / (mass + 17.0 / 35.0 * m_beam)).sqrt() / TWO_PI;
    // Rayleigh's estimate is an upper bound and within a small fraction for a 50× mass
    assert!(sol.modes()[0].frequency_hz <= rayleigh * (1.0 + 1e-12));
    assert_relative_eq!(sol.modes()[0].frequency_hz, rayleigh, max_relative = 1e-4);
}

#[test]
fn full_length_bore_scales_like_the_hollow_section() {
    // Cantilever with a bore along its whole length = a uniform tube.
    let mut bar = BoringBar::thesis(0.12, 1.0e11);
    bar.clamp = ClampSpec::Rigid;
    bar.bar.section = Section::solid_circle(0.016, 0.33);
    bar.bore = Some(BoreSpec { inner_diameter_m: 0.008, start_from_tip_m: 0.0, length_m: 0.12 });
    let sol = ModalSolution::solve(&bar.beam_model().unwrap(), 2).unwrap();
    let tube = Section::hollow_circle(0.016, 0.008, 0.33);
    let c = (2.0e11 * tube.second_moment_m4 / (7860.0 * tube.area_m2)).sqrt();
    for (m, bl) in sol.modes().iter().zip([1.875_104_068_711_961, 4.694_091_132_974_175]) {
        assert_relative_eq!(m.frequency_hz, (bl / 0.12_f64).powi(2) * c / TWO_PI, max_relative = 1e-10);
    }
}

#[test]
fn clamp_split_into_equal_segments_changes_nothing() {
    let one = BoringBar::thesis(0.112, 4.25e10);
    let mut two = one.clone();
    two.clamp = ClampSpec::Winkler {
        segments: vec![
            ClampSegment { length_m: 0.03, winkler_modulus_n_m2: 4.25e10 },
            ClampSegment { length_m: 0.075, winkler_modulus_n_m2: 4.25e10 },
        ],
    };
    let a = ModalSolution::solve(&one.beam_model().unwrap(), 4).unwrap();
    let b = ModalSolution::solve(&two.beam_model().unwrap(), 4).unwrap();
    for (x, y) in a.modes().iter().zip(b.modes()) {
        assert_relative_eq!(x.frequency_hz, y.frequency_hz, max_relative = 1e-12);
        assert_relative_eq!(x.tip_phi, y.tip_phi, max_relative = 1e-8);
    }
}

/// Pinned root with a rotational spring K, free tip: the boundary determinant from the classical solution.
fn spring_root_determinant(lam: f64, l: f64, ei: f64, kr: f64) -> f64 {
    let x = lam * l;
    let (c, s, ch, sh) = (x.cos(), x.sin(), x.cosh(), x.sinh());
    // w(0)=0: C1 + C3 = 0; EI w''(0) = K w'(0): EI λ²(−C1 + C3) − K λ (C2 + C4) = 0; w''(L)=0; w'''(L)=0
    let m = nalgebra::Matrix4::from_row_slice(&[
        1.0,
        0.0,
        1.0,
        0.0, //
        -ei * lam * lam,
        -kr * lam,
        ei * lam * lam,
        -kr * lam, //
        -c,
        -s,
        ch,
        sh, //
        s,
        -c,
        sh,
        ch,
    ]);
    m.determinant()
}

#[test]
fn rotational_spring_at_the_mouth_matches_boundary_determinant() {
    let mut bar = BoringBar::thesis(0.2, 1.0e11);
    bar.clamp = ClampSpec::Rigid;
    let kr = 3.0e3;
    bar.mouth_rotational_spring_n_m_rad = Some(kr);
    let sol = ModalSolution::solve(&bar.beam_model().unwrap(), 3).unwrap();
    let (ei, rho_a) = (2.0e11 * 2.84e-9, 7860.0 * 1.64e-4);
    for mode in sol.modes() {
        let lam = (mode.omega_rad_s.powi(2) * rho_a / ei).powf(0.25);
        let g = |x: f64| spring_root_determinant(x, 0.2, ei, kr);
        assert!(g(lam * (1.0 - 1e-4)) * g(lam * (1.0 + 1e-4)) < 0.0);
        assert_relative_eq!(lam, root(g, lam * (1.0 - 1e-4), lam * (1.0 + 1e-4)), max_relative = 1e-9);
    }
    // stiff spring tends to the clamped cantilever, soft spring lowers mode 1
    let clamped = ModalSolution::solve(
        &BoringBar { mouth_rotational_spring_n_m_rad: None, ..bar.clone() }.beam_model().unwrap(),
        1,
    )
    .unwrap();
    assert!(sol.modes()[0].frequency_hz < clamped.modes()[0].frequency_hz);
}

#[test]
fn exact_and_fem_agree_on_every_extension_at_once() {
    let mut bar = BoringBar::thesis(0.128, 4.25e10);
    bar.theory = BeamTheory::Timoshenko;
    bar.clamp = ClampSpec::Winkler {
        segments: vec![
            ClampSegment { length_m: 0.01, winkler_modulus_n_m2: 2.0e11 },
            ClampSegment { length_m: 0.095, winkler_modulus_n_m2: 3.0e10 },
        ],
    };
    bar.bore = Some(BoreSpec { inner_diameter_m: 0.00833, start_from_tip_m: 0.02, length_m: 0.18 });
    bar.tip_mass = Some(PointMassSpec { position_from_tip_m: 0.0, mass_kg: 0.02, rotary_inertia_kg_m2: 1.0e-6 });
    bar.point_masses = vec![PointMassSpec { position_from_tip_m: 0.02, mass_kg: 0.005, rotary_inertia_kg_m2: 0.0 }];
    bar.mouth_rotational_spring_n_m_rad = Some(2.0e4);
    let model = bar.beam_model().unwrap();
    let exact = ModalSolution::solve(&model, 5).unwrap();
    let fem = fem::solve(&model, 5, 240).unwrap();
    for (m, f) in exact.modes().iter().zip(&fem.frequencies_hz) {
        assert_relative_eq!(m.frequency_hz, *f, max_relative = 2e-4);
        assert!(*f >= m.frequency_hz * (1.0 - 1e-9), "FEM (consistent mass) bounds from above");
    }
    // shapes agree at the FEM nodes
    for (k, shape) in fem.shapes.iter().enumerate().take(3) {
        for (z, phi) in fem.nodes_z_m.iter().zip(shape).step_by(7) {
            let e = exact.phi(k, *z).unwrap();
            assert!((e - phi).abs() < 2e-3 * exact.modes()[k].tip_phi.abs(), "mode {k} at z={z}: {e} vs {phi}");
        }
    }
}

#[test]
fn bad_inputs_name_their_field() {
    type Mutation = Box<dyn Fn(&mut BoringBar)>;
    let cases: Vec<(Mutation, &str)> = vec![
        (Box::new(|b| b.bar.overhang_m = 0.0), "bar.overhang_m"),
        (Box::new(|b| b.bar.overhang_m = -0.1), "bar.overhang_m"),
        (Box::new(|b| b.bar.overhang_m = f64::NAN), "bar.overhang_m"),
        (Box::new(|b| b.bar.material.youngs_modulus_pa = 1e3), "bar.youngs_modulus_pa"),
        (Box::new(|b| b.bar.material.density_kg_m3 = 1e9), "bar.density_kg_m3"),
        (Box::new(|b| b.bar.material.poisson_ratio = 0.5), "bar.poisson_ratio"),
        (Box::new(|b| b.bar.section.area_m2 = 0.0), "bar.area_m2"),
        (
            Box::new(|b| {
                b.clamp =
                    ClampSpec::Winkler { segments: vec![ClampSegment { length_m: 0.1, winkler_modulus_n_m2: 0.0 }] }
            }),
            "clamp.winkler_modulus_n_m2",
        ),
        (
            Box::new(|b| {
                b.clamp =
                    ClampSpec::Winkler { segments: vec![ClampSegment { length_m: -1.0, winkler_modulus_n_m2: 1e10 }] }
            }),
            "clamp.length_m",
        ),
        (
            Box::new(|b| b.bore = Some(BoreSpec { inner_diameter_m: 0.016, start_from_tip_m: 0.0, length_m: 0.1 })),
            "bore.inner_diameter_m",
        ),
        (
            Box::new(|b| b.bore = Some(BoreSpec { inner_diameter_m: 0.008, start_from_tip_m: 0.0, length_m: 0.5 })),
            "bore.length_m",
        ),
        (
            Box::new(|b| {
                b.point_masses =
                    vec![PointMassSpec { position_from_tip_m: 1.0, mass_kg: 0.01, rotary_inertia_kg_m2: 0.0 }]
            }),
            "point_masses[0].position_from_tip_m",
        ),
        (
            Box::new(|b| {
                b.tip_mass = Some(PointMassSpec { position_from_tip_m: 0.0, mass_kg: -1.0, rotary_inertia_kg_m2: 0.0 })
            }),
            "tip_mass.mass_kg",
        ),
        (Box::new(|b| b.mouth_rotational_spring_n_m_rad = Some(-5.0)), "mouth_rotational_spring_n_m_rad"),
    ];
    for (mutate, field) in cases {
        let mut b = BoringBar::thesis(0.112, 4.25e10);
        mutate(&mut b);
        match b.beam_model() {
            Err(BeamError::Invalid { field: f, .. }) => assert_eq!(f, field),
            other => panic!("expected an error on {field}, got {other:?}"),
        }
    }
    let ok = BoringBar::thesis(0.112, 4.25e10).beam_model().unwrap();
    assert!(matches!(ModalSolution::solve(&ok, 0), Err(BeamError::Invalid { .. })));
    assert!(matches!(ModalSolution::solve(&ok, MAX_MODES + 1), Err(BeamError::Invalid { .. })));
}

#[test]
fn free_free_bar_without_support_is_rejected() {
    let sec = Section::solid_circle(0.016, 0.3);
    let model = uniform(BeamTheory::EulerBernoulli, sec, 0.3, EndSupport::Free, EndSupport::Free, vec![]);
    assert_eq!(ModalSolution::solve(&model, 2).unwrap_err(), BeamError::NotSupported);
}
