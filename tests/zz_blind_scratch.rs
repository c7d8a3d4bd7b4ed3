mod blind;
use blind::{fe, model};

fn f_of(ld: f64, k: f64, spec: fe::MeshSpec) -> Vec<f64> {
    let rig = model::Rig { k_true: k, bore: None, sensor_mass: None, sensor_from_tip: 0.02, hammer_from_tip: 0.0 };
    let m = model::build(&rig, &model::Effect::None, ld, false, k);
    model::solve(&m, spec, true).unwrap().freqs()
}

#[test]
fn fe_exact() {
    let exact = [3247.64, 2029.24, 1386.24, 1006.43, 763.667, 599.177, 482.616];
    for spec in [fe::COARSE, fe::FINE] {
        let t = std::time::Instant::now();
        for (i, fx) in exact.iter().enumerate() {
            let f = f_of(3.0 + i as f64, 1.1e11, spec);
            println!("L/D {} f1 {:.4} rel {:.2e}  f2 {:.3}", 3 + i, f[0], f[0] / fx - 1.0, f[1]);
            if i == 4 {
                println!("   f2 rel {:.2e}", f[1] / 4755.35 - 1.0);
            }
        }
        println!("time {:?}", t.elapsed());
    }
}

#[test]
fn fe_converged() {
    let spec = fe::MeshSpec { h_clamp: 0.6e-3, h_free: 1.0e-3, beta_h: 1.0 };
    for ld in [5.0, 9.0] {
        let f = f_of(ld, 1.1e11, spec);
        println!("very fine L/D {ld}: f1 {:.5} f2 {:.4}", f[0], f[1]);
    }
}

/// Timoshenko elements against the exact simply supported Timoshenko beam.
#[test]
fn timoshenko_ss() {
    let sec = model::section(0.0);
    let l = 0.2;
    let m = fe::BarModel {
        length: l,
        sections: vec![(0.0, sec)],
        foundation: vec![],
        timoshenko: true,
        masses: vec![],
        rot_springs: vec![],
        housing: None,
        nodes: vec![],
    };
    let a = m.assemble(fe::MeshSpec { h_clamp: 2e-3, h_free: 2e-3, beta_h: 1.0 }, 0.0);
    let n = a.k.nrows();
    let keep: Vec<usize> = (0..n).filter(|&i| i != 0 && i != n - 2).collect();
    let red = fe::Assembled {
        z: a.z.clone(),
        k: a.k.select_rows(keep.iter()).select_columns(keep.iter()),
        m: a.m.select_rows(keep.iter()).select_columns(keep.iter()),
        n_bar_dofs: keep.len(),
    };
    let modes = fe::solve(red, false).unwrap();
    for (i, lam) in modes.lambda.iter().take(4).enumerate() {
        let k = (i + 1) as f64 * std::f64::consts::PI / l;
        // (ρAω² − κGAk²)(ρIω² − EIk² − κGA) − (κGAk)² = 0, quadratic in x = ω²
        let (a2, b, c) = (
            sec.rho_a * sec.rho_i,
            -(sec.rho_a * (sec.ei * k * k + sec.kga) + sec.kga * k * k * sec.rho_i),
            sec.kga * k * k * (sec.ei * k * k + sec.kga) - (sec.kga * k).powi(2),
        );
        let x = (-b - (b * b - 4.0 * a2 * c).sqrt()) / (2.0 * a2);
        let eb = (sec.ei / sec.rho_a).sqrt() * k * k;
        println!(
            "mode {} FE {:.3} exact {:.3} rel {:.2e} (EB {:.3})",
            i + 1,
            lam.sqrt(),
            x.sqrt(),
            lam.sqrt() / x.sqrt() - 1.0,
            eb
        );
    }
}

#[test]
fn mesh_study() {
    for k in [3e10, 1.1e11, 2e11, 4e12] {
        let reference = f_of(9.0, k, fe::MeshSpec { h_clamp: 0.6e-3, h_free: 1.0e-3, beta_h: 1.0 });
        for spec in [fe::FINE, fe::COARSE, fe::MeshSpec { h_clamp: 1.5e-3, h_free: 3e-3, beta_h: 1.0 }] {
            let f = f_of(9.0, k, spec);
            println!(
                "k {k:e} {spec:?}: f1 {:.2e} f2 {:.2e} f3 {:.2e} f5 {:.2e}",
                f[0] / reference[0] - 1.0,
                f[1] / reference[1] - 1.0,
                f[2] / reference[2] - 1.0,
                f[4] / reference[4] - 1.0
            );
        }
    }
}

fn kinds() -> Vec<blind::SetKind> {
    let mut v = vec![blind::SetKind::Control];
    v.extend(blind::effects::NAMES.iter().map(|n| blind::SetKind::Effect(n)));
    v
}

#[test]
fn smoke() {
    let only = std::env::var("BLIND_ONLY").ok();
    let seed: u64 = std::env::var("BLIND_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(7);
    for kind in kinds() {
        let tag = match &kind {
            blind::SetKind::Control => "control".to_string(),
            blind::SetKind::Effect(n) => n.to_string(),
        };
        if only.as_ref().is_some_and(|o| o != &tag) {
            continue;
        }
        let dir = std::path::PathBuf::from(format!("/tmp/blind_scratch/{tag}_{seed}"));
        let t = std::time::Instant::now();
        let r = blind::generate_set(seed, &kind, &dir);
        match r {
            Ok(tr) => println!("{tag}: {:?} files {} det {}", t.elapsed(), tr.files.len(), tr.detectability),
            Err(e) => println!("{tag}: ERROR {e} after {:?}", t.elapsed()),
        }
    }
}

#[test]
fn g6_format() {
    for (x, s) in [
        (2.877012, "2.87701"),
        (-0.00159, "-0.00159"),
        (-0.2414371, "-0.241437"),
        (123456.7, "123457"),
        (999999.7, "1e+06"),
        (1.5e-7, "1.5e-07"),
        (0.0001, "0.0001"),
        (-12.5, "-12.5"),
        (3.0, "3"),
        (1e-5, "1e-05"),
        (0.000123456789, "0.000123457"),
        (100.0, "100"),
    ] {
        assert_eq!(blind::io::g6(x), s, "{x}");
    }
}

#[test]
fn g6_random() {
    use rand::{RngExt, SeedableRng};
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut bad = 0;
    for _ in 0..200000 {
        let x: f64 = (r.random::<f64>() - 0.5) * 10f64.powf(r.random_range(-12.0..12.0));
        let fast = blind::io::g6(x);
        let exact = format!("{:.5e}", x);
        let back: f64 = fast.parse().unwrap();
        let ex: f64 = exact.parse().unwrap();
        if back != ex {
            bad += 1;
            println!("{x:e}: {fast} vs {exact}");
        }
    }
    assert_eq!(bad, 0);
}

/// CPU time of this thread [s] (utime + stime from /proc, 10 ms ticks).
fn cpu_s() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/stat").unwrap();
    let rest = &s[s.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}

#[test]
fn timing_many() {
    let kind = std::env::var("BLIND_ONLY").unwrap_or("control".into());
    let k = if kind == "control" {
        blind::SetKind::Control
    } else {
        blind::SetKind::Effect(blind::effects::NAMES.iter().find(|n| **n == kind).unwrap())
    };
    let n: u64 = std::env::var("BLIND_N").ok().and_then(|s| s.parse().ok()).unwrap_or(10);
    let mut worst: f64 = 0.0;
    for seed in 100..100 + n {
        let dir = std::path::PathBuf::from(format!("/tmp/blind_scratch/t_{kind}_{seed}"));
        let (t, c) = (std::time::Instant::now(), cpu_s());
        let tr = blind::generate_set(seed, &k, &dir);
        let (wall, cpu) = (t.elapsed().as_secs_f64(), cpu_s() - c);
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
        println!(
            "{kind} seed {seed}: wall {wall:.2} s cpu {cpu:.2} s samples {} recs {} ok {}",
            m["measurement"]["samples"],
            m["recordings"].as_array().unwrap().len(),
            tr.is_ok()
        );
        worst = worst.max(cpu);
        std::fs::remove_dir_all(&dir).unwrap();
    }
    println!("worst cpu {worst:.2} s");
}

fn dft(x: &[f64], fs: f64, f: f64) -> nalgebra::Complex<f64> {
    let w = -2.0 * std::f64::consts::PI * f / fs;
    let step = nalgebra::Complex::from_polar(1.0, w);
    let mut e = nalgebra::Complex::new(1.0, 0.0);
    let mut acc = nalgebra::Complex::new(0.0, 0.0);
    for v in x {
        acc += e * *v;
        e *= step;
    }
    acc
}

/// End to end: sampled force and acceleration (no noise) give the analytic accelerance.
#[test]
fn chain_frf() {
    use blind::{chain, filter, response};
    for (hertz, fam, order, fs) in [
        (false, filter::Family::Butterworth, 8, 12800.0),
        (true, filter::Family::Butterworth, 8, 6400.0),
        (false, filter::Family::Butterworth, 8, 102400.0),
        (true, filter::Family::Bessel, 6, 20480.0),
    ] {
        let mut r = blind::rnd::Rnd::new(1, 1);
        let mut c = chain::Chain::draw(&mut r);
        c.fs = fs;
        c.n = (fs * 1.0) as usize;
        c.anti_alias = filter::Lowpass { family: fam, order, corner_hz: 0.3 * fs };
        c.pretrigger = 0.01;
        let modes = [
            response::ModeDyn {
                w: 2.0 * std::f64::consts::PI * 0.07 * fs,
                zeta: 0.01,
                phi_hit: 3.0,
                phi_sensor: 2.5,
                friction: 0.0,
            },
            response::ModeDyn {
                w: 2.0 * std::f64::consts::PI * 0.23 * fs,
                zeta: 0.02,
                phi_hit: -2.0,
                phi_sensor: 1.5,
                friction: 0.0,
            },
            response::ModeDyn {
                w: 2.0 * std::f64::consts::PI * 1.2 * fs,
                zeta: 0.02,
                phi_hit: 2.0,
                phi_sensor: 1.0,
                friction: 0.0,
            },
        ];
        let p = [response::Pulse { t0: 0.0101, tau: 2e-4, peak: 100.0, hertz }];
        let (f, a) = chain::clean_record(&c, &modes, &p, &chain::Extras::default());
        let mut worst: f64 = 0.0;
        for i in 1..21 {
            let fr = 0.01 * i as f64 * fs;
            let h = dft(&a, fs, fr) / dft(&f, fs, fr);
            let w = 2.0 * std::f64::consts::PI * fr;
            let exact: nalgebra::Complex<f64> = modes
                .iter()
                .map(|m| {
                    nalgebra::Complex::new(-w * w * m.phi_hit * m.phi_sensor, 0.0)
                        / nalgebra::Complex::new(m.w * m.w - w * w, 2.0 * m.zeta * m.w * w)
                })
                .sum();
            worst = worst.max((h / exact - 1.0).norm());
        }
        println!("fs {fs} {fam:?}{order} hertz {hertz}: worst |H/H_exact - 1| up to 0.2 fs = {worst:.2e}");
        // analog vs bilinear filter on the decimated record (force channel / analytic pulse spectrum)
        let mut wf: f64 = 0.0;
        for i in 1..6 {
            let fr = 0.04 * i as f64 * fs;
            let fhat = dft(&f, fs, fr) / fs;
            let ex = response::blow_spectrum(&p, 2.0 * std::f64::consts::PI * fr)
                * nalgebra::Complex::from_polar(1.0, -2.0 * std::f64::consts::PI * fr * p[0].t0)
                * c.anti_alias.at(fr);
            wf = wf.max((fhat / ex - 1.0).norm());
        }
        println!("   force channel vs analog filter x pulse spectrum up to 0.2 fs: {wf:.2e}");
    }
}

/// Coulomb mode: linear amplitude decrease 4 F_c / ω² per cycle and a finite stop.
#[test]
fn coulomb_decay() {
    use blind::response;
    let w = 2.0 * std::f64::consts::PI * 500.0;
    let fc = 0.1;
    let m = response::ModeDyn { w, zeta: 0.0, phi_hit: 1.0, phi_sensor: 1.0, friction: fc };
    let p = [response::Pulse { t0: 1e-3, tau: 1e-4, peak: 100.0, hertz: false }];
    let dt = 1.0 / 500_000.0;
    let a = response::acceleration(&[m], &p, dt, 500_000);
    // displacement peaks from acceleration extremes: ẍ = −ω²(x − c) → per half cycle |ẍ|max/ω²
    let period = (1.0 / 500.0 / dt) as usize;
    let mut amps = vec![];
    for c in 0..60 {
        let s = 2000 + c * period;
        if s + period > a.len() {
            break;
        }
        amps.push(a[s..s + period].iter().fold(0.0f64, |x, y| x.max(y.abs())) / (w * w));
    }
    let dec: Vec<f64> = amps.windows(2).map(|v| v[0] - v[1]).collect();
    println!("amplitudes {:?}", &amps[..8]);
    println!("decrement per cycle {:?} expected {}", &dec[..6], 4.0 * fc / (w * w));
    let stop = a.iter().rposition(|v| *v != 0.0).unwrap() as f64 * dt;
    let a0 = 100.0 * 1e-4 * 2.0 / std::f64::consts::PI / w; // impulse / ω
    println!("stops at {stop:.4} s; expected about {:.4} s", 1e-3 + a0 / (4.0 * fc / (w * w)) / 500.0);
}

#[test]
fn filter_parts() {
    use blind::{filter, response};
    let rate = 102400.0;
    for hertz in [false, true] {
        let p = [response::Pulse { t0: 0.0101, tau: 2e-4, peak: 100.0, hertz }];
        let x: Vec<f64> = (0..102400).map(|i| p[0].force(i as f64 / rate)).collect();
        for fr in [100.0, 1000.0, 2000.0] {
            let d = dft(&x, rate, fr) / rate;
            let ex = response::blow_spectrum(&p, 2.0 * std::f64::consts::PI * fr)
                * nalgebra::Complex::from_polar(1.0, -2.0 * std::f64::consts::PI * fr * p[0].t0);
            println!("hertz {hertz} f {fr}: grid-sum/exact {:.6} {:.6}", (d / ex).norm(), (d / ex).arg());
        }
    }
    for (fam, order) in [(filter::Family::Butterworth, 8), (filter::Family::Bessel, 5)] {
        let lp = filter::Lowpass { family: fam, order, corner_hz: 0.35 * 6400.0 };
        let mut imp = vec![0.0; 102400];
        imp[0] = 1.0;
        lp.digital(rate).run(&mut imp);
        for fr in [100.0, 500.0, 1000.0, 2000.0, 2240.0] {
            let hd = dft(&imp, rate, fr);
            let ha = lp.at(fr);
            println!(
                "{fam:?}{order} f {fr}: |Hd|/|Ha| {:.6} dphase {:.6}  |Ha| {:.4}",
                hd.norm() / ha.norm(),
                (hd / ha).arg(),
                ha.norm()
            );
        }
    }
}
