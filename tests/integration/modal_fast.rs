//! The fast Euler–Bernoulli path (closed-form members, analytic J0, Brent on det K) against the general path
//! (matrix-exponential pieces, bisection on the count): same frequencies to 2e-9 (1e-9 but for one random bar, where
//! a 40-digit reference puts both within 1e-9 of the truth), same mass-normalised shapes to
//! 1e-7 (or 1e-9 of max|Φ|) — to 1e-5 / 1e-5 where a foundation is stiffer than 2e11 N/m², where the general path
//! is the less accurate of the two (checked against a 40-digit transfer-matrix reference) — on the thesis bars, on 1 000 seeded random bars with every extension, and on the
//! edge cases where an exact path can go wrong (soft, stiff and rigid clamps, a mode on ω² = k/ρA, very short
//! spans). Run with `--nocapture` to see the worst differences.

use boresim::physics::beam::{
    Attachment, BeamModel, BeamTheory, BoreSpec, BoringBar, ClampSegment, ClampSpec, EndSupport, Material,
    ModalSolution, PointMassSpec, Section, Span,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Two exact paths each within 1e-9 of a 40-digit reference can differ by up to 2e-9
/// (`a_short_tip_stretch_against_a_high_precision_reference`).
const FREQ_TOL: f64 = 2e-9;
const PHI_REL_TOL: f64 = 1e-7;
const PHI_ABS_TOL: f64 = 1e-9;
/// Tolerances against the general path where it is the less accurate one (foundations stiffer than 2e11 N/m²).
/// Why 1e-5 in frequency: a stiff foundation raises the general path's mesh frequency (√(k/ρA) enters its upper
/// bracket), so its pieces are short for every span — 0.9 mm in the free 0.4 m of `soft_stiff_and_rigid_clamps`'s
/// 1e15 case — and at a 73 Hz mode each piece is quasi-static: the inertia sits in terms ~m/24 ≈ 2e-11 of the
/// transfer matrix's unit entries, and one rounding of them, the same in every identical piece, moves the mode by
/// up to ~eps·24/m ≈ 1e-5. Measured: 6.8e-7 with the Taylor exponential, 5.9e-6 with the Cayley–Hamilton one (which
/// is the more accurate entry by entry); the fast path is checked against a 40-digit reference there instead.
const STIFF_FREQ_TOL: f64 = 1e-5;
const STIFF_PHI_REL_TOL: f64 = 1e-5;
const STIFF_PHI_ABS_TOL: f64 = 1e-6;

/// Worst differences seen: frequency (relative), Φ relative (at points where |Φ| ≥ 1e-3 max|Φ|) and Φ relative to
/// max|Φ| (all points).
#[derive(Debug, Default, Clone, Copy)]
struct Worst {
    freq: f64,
    phi_rel: f64,
    phi_of_max: f64,
    cases: usize,
    modes: usize,
    /// cases outside the fast path's verified class, which production sends to the general path
    fallbacks: usize,
}

impl Worst {
    fn merge(&mut self, o: Worst) {
        self.freq = self.freq.max(o.freq);
        self.phi_rel = self.phi_rel.max(o.phi_rel);
        self.phi_of_max = self.phi_of_max.max(o.phi_of_max);
        self.cases += o.cases;
        self.modes += o.modes;
        self.fallbacks += o.fallbacks;
    }
}

/// The model as JSON (spans, attachments, supports), for an independent high-precision check of a failure.
fn model_json(model: &BeamModel) -> String {
    let m = model.material();
    let sup = |e: EndSupport| match e {
        EndSupport::Free => "free",
        EndSupport::Pinned => "pinned",
        EndSupport::Clamped => "clamped",
    };
    let spans: Vec<String> = model
        .spans()
        .iter()
        .map(|s| {
            format!(
                r#"{{"l":{:e},"A":{:e},"I":{:e},"k":{:e}}}"#,
                s.length_m, s.section.area_m2, s.section.second_moment_m4, s.foundation_n_m2
            )
        })
        .collect();
    let att: Vec<String> = model
        .attachments()
        .iter()
        .map(|a| match *a {
            Attachment::PointMass { z_m, mass_kg, rotary_inertia_kg_m2 } => {
                format!(r#"{{"kind":"mass","z":{z_m:e},"m":{mass_kg:e},"J":{rotary_inertia_kg_m2:e}}}"#)
            }
            Attachment::TranslationalSpring { z_m, stiffness_n_m } => {
                format!(r#"{{"kind":"tspring","z":{z_m:e},"s":{stiffness_n_m:e}}}"#)
            }
            Attachment::RotationalSpring { z_m, stiffness_n_m_rad } => {
                format!(r#"{{"kind":"rspring","z":{z_m:e},"s":{stiffness_n_m_rad:e}}}"#)
            }
        })
        .collect();
    format!(
        r#"{{"E":{:e},"rho":{:e},"back":"{}","tip":"{}","spans":[{}],"att":[{}]}}"#,
        m.youngs_modulus_pa,
        m.density_kg_m3,
        sup(model.back_end()),
        sup(model.tip_end()),
        spans.join(","),
        att.join(",")
    )
}

/// Compare the production solve (which must take the fast path) with the general one on `model`; the error names
/// the first disagreement.
fn try_compare(model: &BeamModel, n: usize, probes: &[f64], member_wave: Option<f64>) -> Result<Worst, String> {
    if member_wave.is_none() && !ModalSolution::uses_fast_path(model) {
        // outside the verified class production is the general path itself, failures included
        let (p, g) = (ModalSolution::solve(model, n), ModalSolution::solve_general(model, n));
        if let (Err(a), Err(b)) = (&p, &g) {
            return if a == b {
                Ok(Worst { cases: 1, fallbacks: 1, ..Worst::default() })
            } else {
                Err(format!("{a} vs {b}"))
            };
        }
    }
    let general = ModalSolution::solve_general(model, n).map_err(|e| format!("general failed: {e}"))?;
    let fast = match member_wave {
        None => ModalSolution::solve(model, n),
        Some(w) => ModalSolution::solve_fast(model, n, w),
    }
    .map_err(|e| format!("fast path failed: {e}"))?;
    if member_wave.is_none() && !fast.is_fast() {
        // outside the verified class production is the general path itself
        for (a, b) in fast.modes().iter().zip(general.modes()) {
            if a.omega_rad_s != b.omega_rad_s || a.tip_phi != b.tip_phi {
                return Err(format!("fallback is not the general path: {} vs {}", a.omega_rad_s, b.omega_rad_s));
            }
        }
        return Ok(Worst { cases: 1, modes: n, fallbacks: 1, ..Worst::default() });
    }
    let len = model.length_m();
    let mut w = Worst { cases: 1, modes: n, ..Worst::default() };
    // Above GENERAL_PATH_STIFF_LIMIT the reference path itself is off by up to 5.9e-6 in frequency (STIFF_FREQ_TOL; a 40-digit
    // transfer-matrix calculation put the fast path within ~1e-14 there): compare at the reference's accuracy.
    let stiff = model.spans().iter().any(|s| s.foundation_n_m2 > boresim::physics::beam::GENERAL_PATH_STIFF_LIMIT);
    let (freq_tol, phi_rel_tol) = if stiff { (STIFF_FREQ_TOL, STIFF_PHI_REL_TOL) } else { (FREQ_TOL, PHI_REL_TOL) };
    for (k, (a, b)) in fast.modes().iter().zip(general.modes()).enumerate() {
        let df = (a.omega_rad_s / b.omega_rad_s - 1.0).abs();
        if df > freq_tol {
            return Err(format!(
                "mode {} fast {:.17e} Hz general {:.17e} Hz (rel {df:e})",
                k + 1,
                a.frequency_hz,
                b.frequency_hz
            ));
        }
        w.freq = w.freq.max(df);
        // a (near-)double frequency has no unique shape: its shapes are any basis of the mode pair
        let omega = |j: usize| general.modes().get(j).map_or(f64::NAN, |m| m.omega_rad_s);
        let gap = |j: usize| (omega(j) / b.omega_rad_s - 1.0).abs();
        if (k > 0 && gap(k - 1) < 1e-6) || gap(k + 1) < 1e-6 {
            continue;
        }
        // one member per stretch (forced, not production) rebuilds the field from a 4×4 system that is near
        // singular close to a member's clamped–clamped frequencies: a looser absolute shape bound there
        let abs_tol = if member_wave.is_some() { 1e-8 } else { PHI_ABS_TOL };
        let (_, grid) = general.shape_grid(k, 101).map_err(|e| e.to_string())?;
        let max_phi = grid.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let mut points = vec![len];
        points.extend_from_slice(probes);
        for &z in &points {
            let (pa, pb) = (fast.phi(k, z).map_err(|e| e.to_string())?, general.phi(k, z).map_err(|e| e.to_string())?);
            let d = (pa - pb).abs();
            let rel = d / pb.abs().max(f64::MIN_POSITIVE);
            let of_max = d / max_phi;
            if rel > phi_rel_tol && of_max > abs_tol.max(if stiff { STIFF_PHI_ABS_TOL } else { 0.0 }) {
                return Err(format!(
                    "mode {} Φ({z}) fast {pa:.17e} general {pb:.17e} (rel {rel:e}, of max {of_max:e})",
                    k + 1
                ));
            }
            if pb.abs() >= 1e-3 * max_phi {
                w.phi_rel = w.phi_rel.max(rel);
            }
            w.phi_of_max = w.phi_of_max.max(of_max);
        }
        let tip = fast.phi(k, len).map_err(|e| e.to_string())?;
        // tip_phi is the nodal value, phi(tip) the member field rebuilt from the end values: equal to rounding
        if (a.tip_phi - tip).abs() > 1e-10 * max_phi || a.tip_phi < 0.0 {
            return Err(format!("mode {}: tip_phi {} vs Φ(tip) {tip}, must agree and be ≥ 0", k + 1, a.tip_phi));
        }
    }
    let d = fast.diagnostics();
    if d.max_shape_residual >= 1e-9 || d.max_normalisation_error >= 1e-10 {
        return Err(format!("diagnostics {d:?}"));
    }
    Ok(w)
}

fn compare(model: &BeamModel, n: usize, probes: &[f64], what: &str, member_wave: Option<f64>) -> Worst {
    try_compare(model, n, probes, member_wave).unwrap_or_else(|e| panic!("{what}: {e}\n  model {}", model_json(model)))
}

/// Thesis Tables 2 and 4: k = 4.25e10 and 1.1e11 N/m², L/D 3…9, four modes.
#[test]
fn thesis_bars_match_the_general_path() {
    let mut worst = Worst::default();
    for k in [4.25e10, 1.1e11] {
        for ld in 3..=9 {
            let bar = BoringBar::thesis(ld as f64 * 0.016, k);
            let model = bar.beam_model().unwrap();
            let probes = [bar.z_from_tip(0.029), 0.5 * bar.clamp_length_m(), bar.clamp_length_m()];
            assert!(ModalSolution::uses_fast_path(&model), "the thesis bars are in the fast path's class");
            worst.merge(compare(&model, 4, &probes, &format!("thesis L/D {ld} k {k:e}"), None));
        }
    }
    println!("thesis bars: {worst:?}");
    assert_eq!(worst.fallbacks, 0);
}

/// One random bar: overhang 0.02–0.4 m, clamp 0.02–0.2 m in one to three segments (k 1e8–1e14 N/m², log-uniform) or
/// rigid, point masses 0–100 g with rotary inertia at random positions, sometimes a tip mass, a bore over part of
/// the bar, a mouth rotational spring; 1–6 modes and three random probe points.
fn random_case(rng: &mut ChaCha8Rng) -> (BoringBar, usize, [f64; 3]) {
    let overhang = rng.random_range(0.02..0.4);
    let mut bar = BoringBar::thesis(overhang, 4.25e10);
    bar.clamp = if rng.random_range(0.0..1.0) < 0.2 {
        ClampSpec::Rigid
    } else {
        let total = rng.random_range(0.02..0.2);
        let n = rng.random_range(1..=3usize);
        let weights: Vec<f64> = (0..n).map(|_| rng.random_range(0.1..1.0)).collect();
        let sum: f64 = weights.iter().sum();
        ClampSpec::Winkler {
            segments: weights
                .iter()
                .map(|w| ClampSegment {
                    length_m: total * w / sum,
                    winkler_modulus_n_m2: 10f64.powf(rng.random_range(8.0..14.0)),
                })
                .collect(),
        }
    };
    let tip = bar.tip_z_m();
    let masses = rng.random_range(0..=2usize);
    bar.point_masses = (0..masses)
        .map(|_| PointMassSpec {
            position_from_tip_m: rng.random_range(0.0..tip),
            mass_kg: rng.random_range(0.0..0.1),
            rotary_inertia_kg_m2: rng.random_range(0.0..2e-5),
        })
        .collect();
    if rng.random_range(0.0..1.0) < 0.3 {
        bar.tip_mass = Some(PointMassSpec {
            position_from_tip_m: 0.0,
            mass_kg: rng.random_range(0.0..0.1),
            rotary_inertia_kg_m2: rng.random_range(0.0..2e-5),
        });
    }
    if rng.random_range(0.0..1.0) < 0.6 {
        let start = rng.random_range(0.0..0.5 * overhang);
        let length = rng.random_range(0.2..1.0) * (tip - start);
        bar.bore = Some(BoreSpec {
            inner_diameter_m: rng.random_range(0.003..0.012),
            start_from_tip_m: start,
            length_m: length,
        });
    }
    if rng.random_range(0.0..1.0) < 0.4 {
        bar.mouth_rotational_spring_n_m_rad = Some(10f64.powf(rng.random_range(2.0..7.0)));
    }
    let modes = rng.random_range(1..=6usize);
    let probes = [rng.random_range(0.0..tip), rng.random_range(0.0..tip), rng.random_range(0.0..tip)];
    (bar, modes, probes)
}

fn random_block(block: u64, cases: usize, member_wave: Option<f64>) -> Worst {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5EED_0000 + block);
    let mut worst = Worst::default();
    let mut failures = Vec::new();
    for i in 0..cases {
        let (bar, modes, probes) = random_case(&mut rng);
        let model = bar.beam_model().unwrap_or_else(|e| panic!("block {block} case {i}: {e}: {bar:?}"));
        if member_wave.is_some() && !ModalSolution::uses_fast_path(&model) {
            // forced runs only where the two paths are expected to agree (the verified class)
            worst.merge(Worst { cases: 1, fallbacks: 1, ..Worst::default() });
            continue;
        }
        match try_compare(&model, modes, &probes, member_wave) {
            Ok(w) => worst.merge(w),
            Err(e) => {
                failures.push(format!("block {block} case {i} ({modes} modes): {e}\n  model {}", model_json(&model)))
            }
        }
    }
    assert!(failures.is_empty(), "{} of {cases} disagree:\n{}", failures.len(), failures.join("\n"));
    // the class must hold a real share of the random bars, or the cross-check proves little
    assert!(
        worst.cases - worst.fallbacks >= cases / 6,
        "only {} of {cases} in the fast class",
        worst.cases - worst.fallbacks
    );
    worst
}

// 1 000 random bars in four blocks so the test harness spreads them over the cores.
#[test]
fn random_bars_block_0() {
    println!("random bars 0: {:?}", random_block(0, 250, None));
}
#[test]
fn random_bars_block_1() {
    println!("random bars 1: {:?}", random_block(1, 250, None));
}
#[test]
fn random_bars_block_2() {
    println!("random bars 2: {:?}", random_block(2, 250, None));
}
#[test]
fn random_bars_block_3() {
    println!("random bars 3: {:?}", random_block(3, 250, None));
}

/// One member per stretch, however long in wave terms: the count then relies on the analytic J0 (members with
/// clamped–clamped frequencies below the modes), and the results are still the general path's.
#[test]
fn long_members_with_analytic_j0_match_the_general_path() {
    let w = random_block(7, 150, Some(f64::INFINITY));
    println!("one member per stretch: {w:?}");
    // the thesis bar's 6th mode puts several clamped–clamped overhang frequencies below it
    let bar = BoringBar::thesis(0.4, 4.25e10);
    compare(&bar.beam_model().unwrap(), 6, &[0.1, 0.2, 0.3], "long thesis bar, one member", Some(f64::INFINITY));
    // rigid clamp (outside the production class, so against the closed form): a cantilever of one member, J0 up to
    // 5 at the 6th mode; ω_n = (λ_n L)²/L² √(EI/ρA) with 1 + cos λL cosh λL = 0
    let mut bar = BoringBar::thesis(0.4, 4.25e10);
    bar.clamp = ClampSpec::Rigid;
    let model = bar.beam_model().unwrap();
    let fast = ModalSolution::solve_fast(&model, 6, f64::INFINITY).unwrap();
    let general = ModalSolution::solve_general(&model, 6).unwrap();
    let (ei, rho_a): (f64, f64) = (2.0e11 * 2.84e-9, 7860.0 * 1.64e-4);
    let g = |x: f64| 1.0 + x.cos() * x.cosh();
    for (k, m) in fast.modes().iter().enumerate() {
        let (mut a, mut b) =
            ((k as f64 + 0.5) * std::f64::consts::PI - 0.5, (k as f64 + 0.5) * std::f64::consts::PI + 0.5);
        for _ in 0..200 {
            let c = 0.5 * (a + b);
            if g(a) * g(c) <= 0.0 { b = c } else { a = c }
        }
        let exact = (0.5 * (a + b) / 0.4).powi(2) * (ei / rho_a).sqrt();
        let (df, dg) = (m.omega_rad_s / exact - 1.0, general.modes()[k].omega_rad_s / exact - 1.0);
        println!("cantilever mode {}: fast {df:+.1e} general {dg:+.1e} from the closed form", k + 1);
        // 1e-9: the f64 closed form itself carries ~eps·cosh λL (1e-10 at mode 6), as the general path shows
        assert!(df.abs() < 1e-9, "cantilever mode {}: fast {df:e} from the closed form", k + 1);
    }
}

fn segmented(l1: f64, l2: f64, k: f64) -> BoringBar {
    let mut bar = BoringBar::thesis(l1, k);
    bar.clamp = ClampSpec::Winkler { segments: vec![ClampSegment { length_m: l2, winkler_modulus_n_m2: k }] };
    bar
}

#[test]
fn a_very_stiff_clamp_against_a_high_precision_reference() {
    // 0.2 m in a 1e15 N/m² foundation, 0.4 m free: mode 1 by a 40- and 80-digit transfer-matrix calculation (mpmath,
    // both 72.967584600127436267 Hz). The general path is 5.9e-6 off here (6.8e-7 before the Cayley–Hamilton exponential), the fast path must not be.
    let bar = segmented(0.4, 0.2, 1.0e15);
    let s = ModalSolution::solve(&bar.beam_model().unwrap(), 2).unwrap();
    assert!(s.is_fast());
    let f = s.modes()[0].frequency_hz;
    assert!((f / 72.967_584_600_127_44 - 1.0).abs() < 1e-12, "fast {f:.17e}");
}

#[test]
fn soft_stiff_and_rigid_clamps() {
    for (l1, l2, k) in [
        (0.3, 0.01, 1.0e6),
        (0.02, 0.2, 1.0e6),
        (0.3, 0.2, 1.0e12),
        (0.02, 0.01, 1.0e12),
        (0.112, 0.105, 1.0e13),
        (0.112, 0.105, 1.0e15),
        (0.4, 0.2, 1.0e15),
        (0.02, 0.2, 1.0e15),
    ] {
        let bar = segmented(l1, l2, k);
        let probes = [0.5 * l2, l2, l2 + 0.5 * l1];
        let w = compare(&bar.beam_model().unwrap(), 6, &probes, &format!("L1 {l1} L2 {l2} k {k:e}"), None);
        println!("L1 {l1} L2 {l2} k {k:e}: {w:?}");
    }
    for l1 in [0.02, 0.112, 0.4] {
        let mut bar = BoringBar::thesis(l1, 1.0);
        bar.clamp = ClampSpec::Rigid;
        compare(&bar.beam_model().unwrap(), 6, &[0.3 * l1, 0.6 * l1, 0.9 * l1], &format!("rigid L1 {l1}"), None);
        bar.mouth_rotational_spring_n_m_rad = Some(3.0e3);
        compare(&bar.beam_model().unwrap(), 6, &[0.3 * l1, 0.6 * l1, 0.9 * l1], &format!("pinned+spring {l1}"), None);
    }
}

/// k chosen so that mode `m` sits exactly on ω² = k/ρA (the decaying/oscillating switch of the clamp members).
#[test]
fn mode_on_the_branch_frequency() {
    let rho_a = 7860.0 * 1.64e-4;
    for (l1, l2, mode) in [(0.112, 0.105, 2usize), (0.2, 0.05, 3), (0.05, 0.15, 2), (0.3, 0.2, 4)] {
        let g = |k: f64| {
            let s = ModalSolution::solve_general(&segmented(l1, l2, k).beam_model().unwrap(), mode + 1).unwrap();
            s.modes()[mode].omega_rad_s - (k / rho_a).sqrt()
        };
        let (mut a, mut b) = (1.0e5f64, 1.0e13f64);
        assert!(g(a) > 0.0 && g(b) < 0.0);
        for _ in 0..80 {
            let m = (a * b).sqrt();
            if g(m) > 0.0 { a = m } else { b = m }
        }
        let k = (a * b).sqrt();
        let bar = segmented(l1, l2, k);
        let s = ModalSolution::solve(&bar.beam_model().unwrap(), mode + 1).unwrap();
        let branch = (k / rho_a).sqrt();
        assert!((s.modes()[mode].omega_rad_s / branch - 1.0).abs() < 1e-9, "mode on the branch");
        compare(
            &bar.beam_model().unwrap(),
            mode + 2,
            &[0.5 * l2, l2, l2 + 0.5 * l1],
            &format!("branch {l1} {l2}"),
            None,
        );
    }
}

/// Very short stretches: a 0.1 mm bore, a point mass 1 µm from a span boundary, a 1 mm clamp segment.
#[test]
fn very_short_spans() {
    let mut bar = segmented(0.112, 0.105, 4.25e10);
    bar.bore = Some(BoreSpec { inner_diameter_m: 0.008, start_from_tip_m: 0.05, length_m: 1e-4 });
    bar.point_masses =
        vec![PointMassSpec { position_from_tip_m: 0.112 + 1e-6, mass_kg: 0.01, rotary_inertia_kg_m2: 1e-7 }];
    compare(&bar.beam_model().unwrap(), 5, &[0.05, 0.105, 0.2], "short bore + mass by the mouth", None);
    bar.clamp = ClampSpec::Winkler {
        segments: vec![
            ClampSegment { length_m: 1e-3, winkler_modulus_n_m2: 1e13 },
            ClampSegment { length_m: 0.104, winkler_modulus_n_m2: 3e10 },
        ],
    };
    compare(&bar.beam_model().unwrap(), 5, &[0.05, 0.104, 0.2], "1 mm mouth land", None);
}

/// Random case 175 of block 1 (a 2.3 mm stretch at the tip, a near-static first mode at 122 Hz): the one random bar
/// where the two paths differ by more than 1e-9 (1.25e-9). A 40-digit transfer-matrix calculation (mpmath `expm`
/// per span, free–free, det of the end block) puts mode 1 at 122.20948112771372273 Hz: the fast path is 8.3e-10
/// below it, the general path 4.2e-10 above — each within 1e-9 of the truth, so the cross-check compares the two
/// at [`FREQ_TOL`] = 2e-9.
#[test]
fn a_short_tip_stretch_against_a_high_precision_reference() {
    let steel = Material { youngs_modulus_pa: 2.0e11, density_kg_m3: 7.86e3, poisson_ratio: 0.3 };
    let sec = |a: f64, i: f64| Section { area_m2: a, second_moment_m4: i, shear_coefficient: 0.9 };
    let (a0, i0) = (1.64e-4, 2.84e-9);
    let spans = vec![
        Span { length_m: 4.0037072949429105e-2, section: sec(a0, i0), foundation_n_m2: 1.066784066837769e10 },
        Span { length_m: 4.63241182528313e-2, section: sec(a0, i0), foundation_n_m2: 2.6741978002183914e10 },
        Span { length_m: 4.901899458712172e-2, section: sec(a0, i0), foundation_n_m2: 0.0 },
        Span {
            length_m: 2.4961306644150602e-1,
            section: sec(1.4716214917027072e-4, 2.8174387347576514e-9),
            foundation_n_m2: 0.0,
        },
        Span { length_m: 2.2739975507202748e-3, section: sec(a0, i0), foundation_n_m2: 0.0 },
    ];
    let model =
        BeamModel::new(steel, BeamTheory::EulerBernoulli, spans, vec![], EndSupport::Free, EndSupport::Free).unwrap();
    let reference = 122.209_481_127_713_72;
    let fast = ModalSolution::solve(&model, 6).unwrap();
    let general = ModalSolution::solve_general(&model, 6).unwrap();
    assert!(fast.is_fast());
    for (what, s) in [("fast", &fast), ("general", &general)] {
        let f = s.modes()[0].frequency_hz;
        assert!((f / reference - 1.0).abs() < 1e-9, "{what} {f:.17e} Hz vs {reference}");
    }
}

/// General models the boring bar does not build: pinned/clamped ends, springs, a fully bedded free–free bar.
#[test]
fn general_supports_and_springs() {
    let steel = Material { youngs_modulus_pa: 2.0e11, density_kg_m3: 7860.0, poisson_ratio: 0.3 };
    let sec = Section::solid_circle(0.02, 0.3);
    let span = |l: f64, k: f64| Span { length_m: l, section: sec, foundation_n_m2: k };
    let cases: Vec<(Vec<Span>, Vec<Attachment>, EndSupport, EndSupport)> = vec![
        (vec![span(0.5, 0.0)], vec![], EndSupport::Clamped, EndSupport::Clamped),
        (vec![span(0.5, 0.0)], vec![], EndSupport::Pinned, EndSupport::Pinned),
        (vec![span(0.3, 0.0), span(0.2, 0.0)], vec![], EndSupport::Clamped, EndSupport::Pinned),
        (vec![span(0.6, 2.0e9)], vec![], EndSupport::Free, EndSupport::Free),
        (
            vec![span(0.4, 0.0)],
            vec![
                Attachment::TranslationalSpring { z_m: 0.0, stiffness_n_m: 1e6 },
                Attachment::TranslationalSpring { z_m: 0.4, stiffness_n_m: 3e5 },
                Attachment::RotationalSpring { z_m: 0.1, stiffness_n_m_rad: 2e3 },
                Attachment::PointMass { z_m: 0.25, mass_kg: 0.3, rotary_inertia_kg_m2: 1e-4 },
            ],
            EndSupport::Free,
            EndSupport::Free,
        ),
    ];
    for (i, (spans, att, back, tip)) in cases.into_iter().enumerate() {
        let model = BeamModel::new(steel, BeamTheory::EulerBernoulli, spans, att, back, tip).unwrap();
        compare(&model, 6, &[0.05, 0.21, 0.33], &format!("general case {i}"), None);
    }
}

/// ∫ρAΦ² + Σ mΦ² + Σ JΘ² = 1 by an independent fine quadrature of the fast path's exact field.
#[test]
fn fast_shapes_are_mass_normalised_by_quadrature() {
    let mut bar = segmented(0.2, 0.1, 1.0e11);
    bar.bore = Some(BoreSpec { inner_diameter_m: 0.008, start_from_tip_m: 0.01, length_m: 0.15 });
    bar.tip_mass = Some(PointMassSpec { position_from_tip_m: 0.0, mass_kg: 0.05, rotary_inertia_kg_m2: 5e-6 });
    let model = bar.beam_model().unwrap();
    let s = ModalSolution::solve(&model, 5).unwrap();
    let rho = model.material().density_kg_m3;
    for k in 0..5 {
        let mut total = 0.0;
        let mut z0 = 0.0;
        for span in model.spans() {
            // composite Simpson on 4 000 panels per span
            let n = 4000;
            let h = span.length_m / n as f64;
            let f = |z: f64| rho * span.section.area_m2 * s.phi(k, z).unwrap().powi(2);
            let mut acc = f(z0) + f(z0 + span.length_m);
            for i in 1..n {
                acc += if i % 2 == 1 { 4.0 } else { 2.0 } * f(z0 + i as f64 * h);
            }
            total += acc * h / 3.0;
            z0 += span.length_m;
        }
        let tip = s.field(k, model.length_m()).unwrap();
        total += 0.05 * tip[0] * tip[0] + 5e-6 * tip[1] * tip[1];
        assert!((total - 1.0).abs() < 1e-9, "mode {}: modal mass {total}", k + 1);
    }
}
