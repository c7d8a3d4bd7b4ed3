//! The development corpus: hammer-test sets of the thesis bar written the way a rig writes them — one CSV per hit
//! (`time_s, force_N, accel_m_s2`, time rounded to 1 µs) and a manifest of what the user knows (the schema of the
//! public control set `tests/data/hammer-ld3-9-control/manifest.json`, extended by the chain) — with at most one
//! concealed effect, from the truth model of [`super::fe`] and [`super::hammer`].
//!
//! What varies per set (what the real world varies, issue 11 item 6): the sample rate (6.4–51.2 kHz), the record
//! length (0.25–2 s), the anti-alias Butterworth's order (4–8) and corner (0.30–0.45 fs, both channels, declared),
//! pre-trigger, pulse width, hit force (15–250 N), SNR (35–60 dB against the first hit), force noise, a mains tone in
//! 30 % of the sets, DC offsets, the overhangs (5–8 configurations, L/D 3–10), softer repeat hits at two of them,
//! the sensor position, the true clamp modulus (3e10–2e11 N/m², believed 4.25e10 or 1.1e11), a declared coolant hole
//! in half the sets, and the damping **per configuration** (ζ1 log-uniform 0.003–0.03 per overhang, every higher
//! mode ×U(0.6, 1.5)). One set in seven carries an unusable record (saturated accelerometer, no hit, double hit).
//!
//! Effects, with both the library's forms and others (see [`EFFECT_FORMS`]): a Timoshenko bar; a tip mass 5–40 g;
//! a sensor mass 5–20 g (half the sets also declare a known sensor of 1–3 g); a mouth land (two segments) or a hard
//! land with a soft rear (three); a mouth spring; a base mode of the housing, either crossing the bar's f1 range (the
//! modes veer) or at 0.8–4 kHz; friction as micro-slip (ζ0 + γX) or as dry Coulomb friction (ζ0 + c/X); a bore
//! (Ø6–9.5 mm, balls or not, possibly enlarging the coolant hole); a mounted-sensor resonance and an undeclared
//! response-only low-pass inside the band.

use std::collections::BTreeMap;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};

use super::fe::{self, TruthBar, TruthClamp};
use super::hammer::{self, Acquisition, Chain, HammerMode, Pulse, TruthFriction};

pub const D: f64 = 0.016;
const AREA: f64 = 1.64e-4;
const SECOND_MOMENT: f64 = 2.84e-9;
const L2: f64 = 0.105;

/// The library's candidate names, each concealed in the development corpus.
pub const EFFECTS: [&str; 10] = [
    "timoshenko",
    "tip_mass",
    "sensor_mass",
    "clamp_mouth_land",
    "clamp_mouth_spring",
    "machine_base_mode",
    "amplitude_dependent_damping",
    "hollow_with_balls",
    "sensor_resonance",
    "anti_alias_filter",
];

/// One generated set: its files, the manifest a user would have, and the truth.
#[derive(Debug, Clone)]
pub struct DevSet {
    pub files: BTreeMap<String, Vec<u8>>,
    pub manifest: Value,
    pub effect: Option<&'static str>,
    pub truth: String,
    /// Files that a careful engineer would reject, with the reason.
    pub bad: Vec<(String, String)>,
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

fn log_uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    uniform(rng, lo.ln(), hi.ln()).exp()
}

fn pick<T: Copy>(rng: &mut ChaCha8Rng, v: &[T]) -> T {
    v[((rng.random::<f64>() * v.len() as f64) as usize).min(v.len() - 1)]
}

/// Six significant digits, as a DAQ export writes them.
fn sig6(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let e = v.abs().log10().floor() as i32;
    if (-4..6).contains(&e) {
        let decimals = (5 - e).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.5e}")
    }
}

fn csv(fs: f64, force: &[f64], accel: &[f64]) -> Vec<u8> {
    let mut s = String::with_capacity(force.len() * 32);
    s.push_str("time_s,force_N,accel_m_s2\n");
    for (i, (f, a)) in force.iter().zip(accel).enumerate() {
        s.push_str(&format!("{:.6},{},{}\n", i as f64 / fs, sig6(*f), sig6(*a)));
    }
    s.into_bytes()
}

/// The truth bar of one configuration, before the effect.
fn clean_bar(overhang_m: f64, k: f64, coolant_m: f64) -> TruthBar {
    let hole_a = std::f64::consts::PI / 4.0 * coolant_m * coolant_m;
    let hole_i = std::f64::consts::PI / 64.0 * coolant_m.powi(4);
    TruthBar {
        overhang_m,
        diameter_m: D,
        area_m2: AREA - hole_a,
        second_moment_m4: SECOND_MOMENT - hole_i,
        youngs_modulus_pa: 2.0e11,
        density_kg_m3: 7860.0,
        poisson_ratio: 0.33,
        shear_coefficient: 6.0 * 1.33 / (7.0 + 6.0 * 0.33),
        timoshenko: false,
        clamp: TruthClamp::Winkler(vec![(L2, k)]),
        masses: Vec::new(),
        mouth_spring_n_m_rad: None,
        bore: None,
        coolant_hole_m: coolant_m,
        base: None,
    }
}

/// Generate the set concealing `effect` (`None`: a control) for `seed`.
pub fn dev_set(effect: Option<&'static str>, seed: u64) -> Result<DevSet, String> {
    let tag = effect.map_or(0u64, |e| 1 + EFFECTS.iter().position(|x| *x == e).unwrap_or(0) as u64);
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (tag << 52) ^ 0xD5E7);
    // ---- acquisition
    let fs = pick(&mut rng, &[6400.0, 8192.0, 10240.0, 12800.0, 16384.0, 25600.0, 51200.0]);
    let mut duration = log_uniform(&mut rng, 0.25, 2.0);
    if fs * duration > 65536.0 {
        duration = 65536.0 / fs;
    }
    let aa_order = pick(&mut rng, &[4u32, 6, 8]);
    let aa_corner = uniform(&mut rng, 0.30, 0.45) * fs;
    let pre = uniform(&mut rng, 0.002, 0.03);
    let width = uniform(&mut rng, 1e-4, 4e-4);
    let snr_db = uniform(&mut rng, 35.0, 60.0);
    let force_noise = log_uniform(&mut rng, 0.002, 0.02);
    let hum = (rng.random::<f64>() < 0.3).then(|| (pick(&mut rng, &[50.0, 60.0]), uniform(&mut rng, 15.0, 25.0)));
    let dc = (uniform(&mut rng, -0.05, 0.05), uniform(&mut rng, -2.0, 2.0));
    let sensor = uniform(&mut rng, 0.010, 0.030);
    let impact = uniform(&mut rng, 0.0, 0.003);
    let k_true = log_uniform(&mut rng, 3e10, 2e11);
    let belief = pick(&mut rng, &[4.25e10, 1.1e11]);
    let coolant = if rng.random::<f64>() < 0.5 { uniform(&mut rng, 0.002, 0.004) } else { 0.0 };
    // overhangs: 5–8 distinct L/D in [3, 10], spacing ≥ 0.4
    let n_conf = 5 + (rng.random::<f64>() * 4.0) as usize;
    let mut lds: Vec<f64> = Vec::new();
    while lds.len() < n_conf.min(8) {
        let ld = (uniform(&mut rng, 3.0, 10.0) * 4.0).round() / 4.0;
        if lds.iter().all(|x| (x - ld).abs() >= 0.4) {
            lds.push(ld);
        }
    }
    lds.sort_by(f64::total_cmp);
    let repeats: Vec<usize> = {
        let a = (rng.random::<f64>() * lds.len() as f64) as usize % lds.len();
        let mut b = (rng.random::<f64>() * lds.len() as f64) as usize % lds.len();
        if b == a {
            b = (a + 1) % lds.len();
        }
        vec![a, b]
    };
    let zeta1: Vec<f64> = lds.iter().map(|_| log_uniform(&mut rng, 0.003, 0.03)).collect();
    let zeta_mul: Vec<f64> = (0..8).map(|_| uniform(&mut rng, 0.6, 1.5)).collect();
    // ---- the effect
    let mut chain = Chain::default();
    let mut friction_kind: Option<(bool, f64)> = None; // (coulomb, ratio)
    let mut declared_sensor = None;
    let mut edit: Box<dyn Fn(&mut TruthBar)> = Box::new(|_| {});
    let mut base_damping = 0.02;
    let mut base_veer: Option<(f64, f64)> = None; // (mass, frequency relative in the f1 range)
    let truth = match effect {
        None => format!("control (k = {k_true:.3e} N/m²)"),
        Some("timoshenko") => {
            edit = Box::new(|b| b.timoshenko = true);
            "Timoshenko beam".into()
        }
        Some("tip_mass") => {
            let m = log_uniform(&mut rng, 0.005, 0.040);
            let rg = uniform(&mut rng, 0.003, 0.008);
            edit = Box::new(move |b| b.masses.push((0.0, m, m * rg * rg)));
            format!("tip mass {:.1} g, r_g {:.1} mm", 1e3 * m, 1e3 * rg)
        }
        Some("sensor_mass") => {
            let m = log_uniform(&mut rng, 0.005, 0.020);
            if rng.random::<f64>() < 0.5 {
                declared_sensor = Some(uniform(&mut rng, 0.001, 0.003));
            }
            edit = Box::new(move |b| b.masses.push((sensor, m, 0.0)));
            format!("sensor mass {:.1} g (declared {:?} g)", 1e3 * m, declared_sensor.map(|d| 1e3 * d))
        }
        Some("clamp_mouth_land") => {
            if rng.random::<f64>() < 0.5 {
                let l = uniform(&mut rng, 0.004, 0.015);
                let r = log_uniform(&mut rng, 4.0, 20.0);
                edit = Box::new(move |b| b.clamp = TruthClamp::Winkler(vec![(l, r * k_true), (L2 - l, k_true)]));
                format!("mouth land {:.1} mm at {:.1}× k", 1e3 * l, r)
            } else {
                let l = uniform(&mut rng, 0.003, 0.012);
                let r = log_uniform(&mut rng, 5.0, 20.0);
                let rear = uniform(&mut rng, 0.3, 0.6) * L2;
                let soft = uniform(&mut rng, 0.3, 0.8);
                edit = Box::new(move |b| {
                    b.clamp = TruthClamp::Winkler(vec![(l, r * k_true), (L2 - l - rear, k_true), (rear, soft * k_true)])
                });
                format!("hard land {:.1} mm at {r:.1}× k, soft rear {:.0} mm at {soft:.2}× k", 1e3 * l, 1e3 * rear)
            }
        }
        Some("clamp_mouth_spring") => {
            let kr = log_uniform(&mut rng, 1e4, 2e5);
            edit = Box::new(move |b| b.mouth_spring_n_m_rad = Some(kr));
            format!("mouth spring {kr:.3e} N·m/rad")
        }
        Some("machine_base_mode") => {
            let mb = log_uniform(&mut rng, 0.3, 3.0);
            base_damping = uniform(&mut rng, 0.01, 0.05);
            let veer = rng.random::<f64>() < 0.5;
            let rel = uniform(&mut rng, 0.0, 1.0);
            base_veer = Some((mb, if veer { rel } else { -log_uniform(&mut rng, 800.0, 4000.0) }));
            format!(
                "housing {mb:.2} kg, ζ_b {base_damping:.3}, {}",
                if veer { "crossing the f1 range" } else { "fixed" }
            )
        }
        Some("amplitude_dependent_damping") => {
            let coulomb = rng.random::<f64>() < 0.5;
            let ratio = uniform(&mut rng, 0.5, 1.5);
            friction_kind = Some((coulomb, ratio));
            format!("{} friction, ratio {ratio:.2}", if coulomb { "Coulomb" } else { "micro-slip" })
        }
        Some("hollow_with_balls") => {
            let di = uniform(&mut rng, 0.006, 0.0095);
            let start = uniform(&mut rng, 0.020, 0.030);
            let len_max = uniform(&mut rng, 0.10, 0.18);
            let balls = rng.random::<f64>() < 0.5;
            let ball_rel = uniform(&mut rng, 0.90, 0.97);
            edit = Box::new(move |b| {
                let tip = b.tip_z();
                let len = len_max.min(tip - start - 0.002);
                b.bore = Some((di, start, len));
                if balls {
                    let db = ball_rel * di;
                    let mass = 7860.0 * std::f64::consts::PI / 6.0 * db.powi(3);
                    for n in 0..(len / db).floor() as usize {
                        b.masses.push((start + (n as f64 + 0.5) * db, mass, 0.0));
                    }
                }
            });
            format!("bore Ø{:.2} mm from {:.0} mm, balls {balls}", 1e3 * di, 1e3 * start)
        }
        Some("sensor_resonance") | Some("anti_alias_filter") => String::new(),
        Some(other) => return Err(format!("unknown effect {other}")),
    };
    // ---- modes per configuration
    let f1_clean: Vec<f64> = lds
        .iter()
        .map(|&ld| {
            fe::solve(&clean_bar(ld * D, k_true, coolant), 40, 1e5, 1, sensor, impact).map(|m| m.frequency_hz[0])
        })
        .collect::<Result<_, _>>()?;
    let base_of = |f1s: &[f64]| -> Option<(f64, f64)> {
        base_veer.map(|(mb, rel)| {
            let fb = if rel >= 0.0 {
                let (lo, hi) =
                    (f1s.iter().copied().fold(f64::INFINITY, f64::min), f1s.iter().copied().fold(0.0, f64::max));
                lo * (hi / lo).powf(rel)
            } else {
                -rel
            };
            (mb, mb * (2.0 * std::f64::consts::PI * fb).powi(2))
        })
    };
    let base = base_of(&f1_clean);
    let mut conf_modes: Vec<Vec<HammerMode>> = Vec::new();
    for (c, &ld) in lds.iter().enumerate() {
        let mut bar = clean_bar(ld * D, k_true, coolant);
        edit(&mut bar);
        bar.base = base;
        if let Some(m) = declared_sensor {
            bar.masses.push((sensor, m, 0.0));
        }
        let modes = fe::solve_extrapolated(&bar, 60, 3.0 * fs, 14, sensor, impact)?;
        let mut rank = 0;
        let hm: Vec<HammerMode> = (0..modes.frequency_hz.len())
            .map(|k| {
                let wb = modes.base_energy[k].clamp(0.0, 1.0);
                let z = (1.0 - wb) * zeta1[c] * if rank == 0 { 1.0 } else { zeta_mul[rank.min(7)] } + wb * base_damping;
                if wb < 0.5 {
                    rank += 1;
                }
                HammerMode {
                    frequency_hz: modes.frequency_hz[k],
                    damping_ratio: z,
                    at_sensor: modes.at_sensor[k],
                    at_impact: modes.at_impact[k],
                }
            })
            .collect();
        conf_modes.push(hm);
    }
    // ---- chain effects, placed against the highest bar mode inside the band
    let top_mode = conf_modes
        .iter()
        .flat_map(|m| m.iter().map(|x| x.frequency_hz))
        .filter(|f| *f < 0.9 * aa_corner)
        .fold(0.0, f64::max);
    let mut truth = truth;
    match effect {
        Some("sensor_resonance") => {
            let fr = (uniform(&mut rng, 1.3, 3.0) * top_mode).min(0.45 * fs);
            let z = uniform(&mut rng, 0.01, 0.05);
            chain.sensor_resonance = Some((fr, z));
            truth = format!("sensor resonance {fr:.0} Hz, ζ {z:.3}");
        }
        Some("anti_alias_filter") => {
            let fc = uniform(&mut rng, 0.5, 1.5) * top_mode;
            let order = pick(&mut rng, &[2u32, 4, 6]);
            chain.response_lowpass = Some((fc, order));
            truth = format!("undeclared response low-pass {fc:.0} Hz, order {order}");
        }
        _ => {}
    }
    // ---- records
    let mut files = BTreeMap::new();
    let mut recordings = Vec::new();
    let first_force: Vec<f64> = lds.iter().map(|_| log_uniform(&mut rng, 15.0, 250.0)).collect();
    // friction sized on the median configuration's first hit: ζ_eq at a tenth of its initial amplitude = (1 + ratio)·ζ0
    let friction = friction_kind.map(|(coulomb, ratio)| {
        let mid = lds.len() / 2;
        let m0 = conf_modes[mid][0];
        let x0 = hammer::initial_displacement_amplitude(&m0, first_force[mid], width);
        let add = ratio * m0.damping_ratio;
        if coulomb {
            TruthFriction::Coulomb { c_m: add * 0.1 * x0 }
        } else {
            TruthFriction::Linear { gamma_per_m: add / (0.1 * x0) }
        }
    });
    let bad_at =
        (rng.random::<f64>() < 1.0 / 7.0).then(|| (rng.random::<f64>() * lds.len() as f64) as usize % lds.len());
    let bad_kind = pick(&mut rng, &["clipped", "no_hit", "double_hit"]);
    let mut bad = Vec::new();
    for (c, &ld) in lds.iter().enumerate() {
        let hits = if repeats.contains(&c) { 2 } else { 1 } + usize::from(bad_at == Some(c));
        let mut noise = 0.0;
        for h in 0..hits {
            let is_bad = bad_at == Some(c) && h + 1 == hits;
            let force = if h == 0 || is_bad { first_force[c] } else { first_force[c] * uniform(&mut rng, 0.2, 0.5) };
            let mut pulses = vec![Pulse { at_s: pre, peak_n: force, width_s: width }];
            let mut clip = None;
            if is_bad {
                match bad_kind {
                    "no_hit" => pulses.clear(),
                    "double_hit" => pulses.push(Pulse {
                        at_s: pre + uniform(&mut rng, 5e-4, 3e-3),
                        peak_n: force * uniform(&mut rng, 0.3, 0.8),
                        width_s: width,
                    }),
                    _ => {}
                }
            }
            let mut acq = Acquisition {
                sample_rate_hz: fs,
                duration_s: duration,
                pulses,
                anti_alias: (aa_corner, aa_order),
                chain,
                friction,
                accel_noise_std: 0.0,
                force_noise_std: force_noise,
                hum: None,
                dc,
                clip: None,
                seed: seed.wrapping_mul(7919).wrapping_add((c * 10 + h) as u64).wrapping_add(tag << 40),
            };
            if h == 0 {
                let peak = hammer::clean_peak(&conf_modes[c], &acq);
                noise = peak * 10f64.powf(-snr_db / 20.0);
                if is_bad && bad_kind == "clipped" {
                    clip = Some((uniform(&mut rng, 0.3, 0.6) * peak, uniform(&mut rng, 0.005, 0.02)));
                }
            }
            if is_bad && bad_kind == "clipped" && clip.is_none() {
                let peak = hammer::clean_peak(&conf_modes[c], &acq);
                clip = Some((uniform(&mut rng, 0.3, 0.6) * peak, uniform(&mut rng, 0.005, 0.02)));
            }
            acq.accel_noise_std = noise;
            acq.hum = hum.map(|(f, db)| (f, noise * 10f64.powf(db / 20.0) * std::f64::consts::SQRT_2));
            acq.clip = clip;
            let (fv, av) = hammer::simulate(&conf_modes[c], &acq);
            let file = format!("LD{}_hit{}.csv", format!("{ld}").replace('.', "p"), h + 1);
            files.insert(file.clone(), csv(fs, &fv, &av));
            if is_bad {
                bad.push((file.clone(), bad_kind.to_string()));
            }
            recordings.push(json!({"file": file, "L_over_D": ld, "overhang_m": ld * D, "hit": h + 1,
                "sensor_from_tip_m": sensor, "impact_from_tip_m": impact}));
        }
    }
    let mut bar = json!({"D_m": D, "E_Pa": 2.0e11, "rho_kg_m3": 7860.0, "A_m2": AREA, "I_m4": SECOND_MOMENT,
        "poisson": 0.33, "clamp": {"clamped_length_L2_m": L2, "believed_winkler_modulus_n_m2": belief}});
    if coolant > 0.0 {
        bar["bore_diameter_m"] = json!(coolant);
    }
    let mut measurement = json!({"sampling_rate_Hz": fs, "record_length_s": duration,
        "samples": (duration * fs).round() as usize, "pretrigger_s": pre,
        "anti_alias": {"type": "butterworth", "order": aa_order, "corner_Hz": aa_corner, "channels": "both"},
        "sensor_position_from_tip_m": sensor, "impact_position_from_tip_m": impact});
    if let Some(m) = declared_sensor {
        measurement["sensor_mass_kg"] = json!(m);
    }
    let manifest = json!({"id": format!("dev-{}-{seed}", effect.unwrap_or("control")),
        "title": "development hammer set", "bar": bar, "measurement": measurement,
        "columns": ["time_s", "force_N", "accel_m_s2"], "recordings": recordings});
    Ok(DevSet { files, manifest, effect, truth, bad })
}
