//! One set: the draws in order, the truth modes, the records, manifest.json and truth.json.

use super::chain::{Chain, ConfigNoise, Saturation, clean_record, finish};
use super::detect::{self, Screen};
use super::dmath as dm;
use super::effects::{self, Context, PER_MODE};
use super::fe::{COARSE, FINE};
use super::io::{write_csv, write_json};
use super::model::{self, Effect, L2, Rig};
use super::response::{ModeDyn, Pulse, blow_spectrum};
use super::rnd::Rnd;
use super::{SetKind, SetTruth};
use serde_json::{Value, json};
use std::f64::consts::PI;
use std::path::Path;

/// A rejected-record reason (truth only).
#[derive(Clone, Copy, Debug)]
enum Bad {
    Saturation(Saturation),
    Missed,
    Double,
}

impl Bad {
    fn reason(&self) -> &'static str {
        match self {
            Bad::Saturation(_) => "accelerometer_saturation",
            Bad::Missed => "missed_hit",
            Bad::Double => "double_hit",
        }
    }
}

struct Hit {
    number: usize,
    pulses: Vec<Pulse>,
    bad: Option<Bad>,
}

struct Config {
    ld: f64,
    /// viscous modal damping ratio of mode k: zeta[k % PER_MODE]
    zeta: Vec<f64>,
    hits: Vec<Hit>,
}

/// One truth mode of one configuration.
#[derive(Clone, Copy, Debug)]
struct Mode {
    f: f64,
    zeta: f64,
    phi_hit: f64,
    phi_sensor: f64,
    friction: f64,
}

impl Mode {
    fn dyn_(&self) -> ModeDyn {
        ModeDyn {
            w: 2.0 * PI * self.f,
            zeta: self.zeta,
            phi_hit: self.phi_hit,
            phi_sensor: self.phi_sensor,
            friction: self.friction,
        }
    }
    /// modal displacement amplitude right after the blow [m·√kg]
    fn amplitude(&self, pulses: &[Pulse]) -> f64 {
        let w = 2.0 * PI * self.f;
        self.phi_hit.abs() * dm::cabs(blow_spectrum(pulses, w)) / (w * (1.0 - self.zeta * self.zeta).sqrt())
    }
    /// equivalent viscous damping ratio at modal amplitude a: ζ + 2F_c/(π ω² a) (energy per cycle)
    fn zeta_eq(&self, a: f64) -> f64 {
        self.zeta + 2.0 * self.friction / (PI * dm::powi(2.0 * PI * self.f, 2) * a)
    }
}

fn draw_lds(r: &mut Rnd, n: usize) -> Vec<f64> {
    loop {
        let mut v: Vec<f64> = (0..n).map(|_| (r.uniform(3.0, 10.0) * 100.0).round() / 100.0).collect();
        v.sort_by(f64::total_cmp);
        if v.windows(2).all(|w| w[1] - w[0] >= 0.4 - 1e-9) {
            return v;
        }
    }
}

fn pulse(chain: &Chain, r: &mut Rnd, peak: f64, stretch: f64) -> Pulse {
    let tau = (chain.tau * r.uniform(0.9, 1.1) * stretch).clamp(1.0e-4, 5.0e-4);
    Pulse { t0: chain.pretrigger - r.unit() / chain.fs, tau, peak, hertz: chain.hertz }
}

/// Damping, hits (1 + soft repeats + the bad record) of every configuration for this chain.
fn draw_configs(
    r: &mut Rnd,
    lds: &[f64],
    chain: &Chain,
    repeats: &[usize],
    bad: Option<(usize, usize)>,
) -> Vec<Config> {
    let mut out = Vec::new();
    for (i, &ld) in lds.iter().enumerate() {
        let z1 = r.log_uniform(0.003, 0.03);
        let zeta: Vec<f64> = (0..PER_MODE).map(|k| if k == 0 { z1 } else { z1 * r.uniform(0.6, 1.5) }).collect();
        let peak = r.log_uniform(10.0, 300.0);
        let p1 = pulse(chain, r, peak, 1.0);
        let mut hits = vec![Hit { number: 1, pulses: vec![p1], bad: None }];
        if repeats.contains(&i) {
            let s = r.uniform(0.2, 0.5);
            hits.push(Hit { number: 2, pulses: vec![pulse(chain, r, p1.peak * s, dm::pow(s, -0.2))], bad: None });
        }
        if let Some((_, kind)) = bad.filter(|b| b.0 == i) {
            let peak = r.log_uniform(10.0, 300.0);
            let p = pulse(chain, r, peak, 1.0);
            let (pulses, b) = match kind {
                0 => {
                    (vec![p], Bad::Saturation(Saturation { frac: r.uniform(0.3, 0.6), window: r.uniform(0.005, 0.02) }))
                }
                1 => (vec![], Bad::Missed),
                _ => {
                    let second = p.peak * r.uniform(0.3, 0.8);
                    let mut q = pulse(chain, r, second, 1.0);
                    q.t0 = p.t0 + r.uniform(0.5e-3, 3.0e-3);
                    (vec![p, q], Bad::Double)
                }
            };
            hits.push(Hit { number: hits.len() + 1, pulses, bad: Some(b) });
        }
        out.push(Config { ld, zeta, hits });
    }
    out
}

/// Truth modes up to 1.6 fs (beyond 3× the Nyquist frequency) of every configuration on the fine mesh.
fn truth_modes(rig: &Rig, effect: &Effect, cfgs: &[Config], chain: &Chain) -> Result<Vec<Vec<Mode>>, String> {
    let mut out = Vec::new();
    for c in cfgs {
        let m = model::build(rig, effect, c.ld, true, rig.k_true);
        let modes = model::solve(&m, FINE, true)?;
        let (zs, zh) = (m.length - rig.sensor_from_tip, m.length - rig.hammer_from_tip);
        let f = modes.freqs();
        let mut v = Vec::new();
        for (k, fk) in f.iter().enumerate().take_while(|(_, f)| **f <= 1.6 * chain.fs) {
            let mut zeta = c.zeta[k % PER_MODE];
            if let Effect::Housing { zeta_h, .. } = effect {
                let s = modes.housing_share(k);
                zeta = (1.0 - s) * zeta + s * zeta_h;
            }
            v.push(Mode { f: *fk, zeta, phi_hit: modes.v_at(k, zh), phi_sensor: modes.v_at(k, zs), friction: 0.0 });
        }
        out.push(v);
    }
    Ok(out)
}

/// Size the Coulomb forces on the median overhang's strongest hit and apply them at every overhang.
fn size_friction(modes: &mut [Vec<Mode>], cfgs: &[Config], ratio: &[f64], corner: f64) -> Vec<f64> {
    let med = cfgs.len() / 2;
    let hit = &cfgs[med].hits[0].pulses;
    let fc: Vec<f64> = modes[med]
        .iter()
        .enumerate()
        .take_while(|(_, m)| m.f < corner)
        .map(|(k, m)| ratio[k % PER_MODE] * m.zeta * PI * dm::powi(2.0 * PI * m.f, 2) * (m.amplitude(hit) / 10.0) / 2.0)
        .collect();
    for ms in modes.iter_mut() {
        for (m, f) in ms.iter_mut().zip(&fc) {
            m.friction = *f;
        }
    }
    fc
}

/// Friction detectability: change of the equivalent damping across the decay (1 → 1/10 of the amplitude) and
/// between the hit levels, over the in-band modes with a significant modal constant.
fn friction_screen(modes: &[Vec<Mode>], cfgs: &[Config], f_band: f64) -> Screen {
    let (mut across, mut between): (f64, f64) = (0.0, 0.0);
    for (ms, c) in modes.iter().zip(cfgs) {
        let amax = ms.iter().filter(|m| m.f < f_band).fold(0.0, |a: f64, m| a.max((m.phi_hit * m.phi_sensor).abs()));
        for m in ms.iter().filter(|m| m.f < f_band && m.friction > 0.0) {
            if (m.phi_hit * m.phi_sensor).abs() < 0.01 * amax {
                continue;
            }
            let a1 = m.amplitude(&c.hits[0].pulses);
            across = across.max(m.zeta_eq(a1 / 10.0) / m.zeta_eq(a1) - 1.0);
            for h in c.hits.iter().skip(1).filter(|h| h.bad.is_none()) {
                between = between.max(m.zeta_eq(m.amplitude(&h.pulses)) / m.zeta_eq(a1) - 1.0);
            }
        }
    }
    Screen {
        detectable: across.max(between) >= detect::DAMP_MIN,
        figure: json!({
            "criterion": "relative change of the equivalent damping zeta + 2F_c/(pi w^2 a) across the decay \
                          (a0 -> a0/10, first hits) and between the hit levels, in-band modes",
            "max_change_across_decay": across,
            "max_change_between_hits": between,
        }),
    }
}

/// Chains tried per set of overhangs, sets of overhangs tried per set.
const CHAIN_TRIES: usize = 20;
const RIG_TRIES: usize = 10;

/// An accepted effect draw: the effect, its detectability figure, truth modes if already computed.
type Accepted = (Effect, Value, Option<Vec<Vec<Mode>>>);

pub fn generate(seed: u64, kind: &SetKind, dir: &Path) -> Result<SetTruth, String> {
    let name = match kind {
        SetKind::Control => None,
        SetKind::Effect(n) => Some(*n),
    };
    let mut r = Rnd::new(seed, 1);
    let k_true = r.log_uniform(3e10, 2e11);
    let k_believed = if r.chance(0.5) { 4.25e10 } else { 1.1e11 };
    let declare_bore = r.chance(0.5) || name == Some("hollow_with_balls");
    let bore = declare_bore.then(|| r.uniform(0.002, 0.004));
    let sensor_mass = r.chance(0.5).then(|| r.uniform(0.001, 0.003));
    let mut rig = Rig { k_true, bore, sensor_mass, sensor_from_tip: 0.02, hammer_from_tip: 0.0 };
    // the overhangs (with their repeats and the bad record) are redrawn when no chain suits them
    for _ in 0..RIG_TRIES {
        let n_cfg = 5 + r.index(5);
        let lds = draw_lds(&mut r, n_cfg);
        let mut repeats: Vec<usize> = Vec::new();
        let n_rep = 2 + r.index(2);
        while repeats.len() < n_rep {
            let i = r.index(lds.len());
            if !repeats.contains(&i) {
                repeats.push(i);
            }
        }
        let bad = r.chance(0.15).then(|| (r.index(lds.len()), r.index(3)));
        let base: Vec<Vec<f64>> = lds
            .iter()
            .map(|&ld| Ok(model::solve(&model::build(&rig, &Effect::None, ld, true, k_true), COARSE, false)?.freqs()))
            .collect::<Result<_, String>>()?;
        let f1: Vec<f64> = base.iter().map(|f| f[0]).collect();
        let mut cache: Option<detect::CleanCache> = None;
        for _ in 0..CHAIN_TRIES {
            let chain = Chain::draw(&mut r);
            rig.sensor_from_tip = chain.sensor_from_tip;
            rig.hammer_from_tip = chain.hammer_from_tip;
            let corner = chain.anti_alias.corner_hz;
            let f_band = 0.8 * corner;
            let f_top = base.iter().flatten().filter(|f| **f < corner).fold(0.0, |a: f64, b| a.max(*b));
            let cfgs = draw_configs(&mut r, &lds, &chain, &repeats, bad);
            if !base.iter().flatten().any(|f| *f < f_band) {
                continue; // nothing in band at all: redraw the chain
            }
            let cx = Context { chain: &chain, f1: &f1, f_top };
            // the clean model depends on the sensor position only through a declared sensor mass (else only the
            // mesh nodes move, ~1e-6 in f): keep its cache across chains then
            if rig.sensor_mass.is_some() || cache.is_none() {
                cache = Some(detect::CleanCache::new(&rig, &lds));
            }
            let cache = cache.as_mut().expect("set above");
            let mut accepted: Option<Accepted> = None;
            match name {
                None => accepted = Some((Effect::None, Value::Null, None)),
                Some(n) => {
                    for _ in 0..20 {
                        let Some(effect) = effects::draw(n, &cx, &mut r) else { break };
                        let (sc, modes) = if let Effect::Friction { ratio } = &effect {
                            let mut modes = truth_modes(&rig, &effect, &cfgs, &chain)?;
                            size_friction(&mut modes, &cfgs, ratio, corner);
                            (friction_screen(&modes, &cfgs, f_band), Some(modes))
                        } else {
                            (detect::screen(&rig, &effect, &lds, f_band, &effects::extras(&effect), cache)?, None)
                        };
                        if sc.detectable {
                            accepted = Some((effect, sc.figure, modes));
                            break;
                        }
                        if !effects::has_parameters(n) {
                            break;
                        }
                    }
                }
            }
            if let Some((effect, figure, modes)) = accepted {
                let modes = match modes {
                    Some(m) => m,
                    None => truth_modes(&rig, &effect, &cfgs, &chain)?,
                };
                return write_set(seed, dir, name, &rig, k_believed, &chain, &cfgs, &effect, &modes, figure);
            }
        }
    }
    Err(format!("seed {seed}: no detectable draw after {RIG_TRIES} overhang sets x {CHAIN_TRIES} chains"))
}

fn ld_tag(ld: f64) -> String {
    format!("LD{:.2}", ld)
}

#[allow(clippy::too_many_arguments)]
fn write_set(
    seed: u64,
    dir: &Path,
    name: Option<&str>,
    rig: &Rig,
    k_believed: f64,
    chain: &Chain,
    cfgs: &[Config],
    effect: &Effect,
    modes: &[Vec<Mode>],
    figure: Value,
) -> Result<SetTruth, String> {
    let x = effects::extras(effect);
    let corner = chain.anti_alias.corner_hz;
    let mut recs: Vec<(usize, usize)> = Vec::new(); // (config, hit index), manifest order: hit number, then L/D
    for h in 0..4 {
        for (c, cfg) in cfgs.iter().enumerate() {
            if h < cfg.hits.len() {
                recs.push((c, h));
            }
        }
    }
    let mut noise: Vec<Option<ConfigNoise>> = vec![None; cfgs.len()];
    let (mut files, mut bad_records, mut manifest_recs, mut truth_recs) = (vec![], vec![], vec![], vec![]);
    for (ri, &(c, h)) in recs.iter().enumerate() {
        let cfg = &cfgs[c];
        let hit = &cfg.hits[h];
        let md: Vec<ModeDyn> = modes[c].iter().map(Mode::dyn_).collect();
        let (mut force, mut acc) = clean_record(chain, &md, &hit.pulses, &x);
        let mut nr = Rnd::new(seed, 1000 + ri as u64);
        let nz = *noise[c].get_or_insert_with(|| ConfigNoise::draw(chain, &force, &acc, &mut nr));
        let sat = match hit.bad {
            Some(Bad::Saturation(s)) => Some(s),
            _ => None,
        };
        finish(chain, &nz, sat, &mut force, &mut acc, &mut nr);
        let file = format!("{}_hit{}.csv", ld_tag(cfg.ld), hit.number);
        write_csv(&dir.join(&file), chain.fs, &force, &acc)?;
        let overhang = model::overhang(cfg.ld);
        let round9 = |x: f64| (x * 1e9).round() / 1e9;
        manifest_recs.push(json!({
            "file": file, "L_over_D": cfg.ld, "overhang_m": overhang, "hit": hit.number,
            "sensor_from_tip_m": rig.sensor_from_tip, "impact_from_tip_m": rig.hammer_from_tip,
            "sensor_from_clamp_mouth_m": round9(overhang - rig.sensor_from_tip),
        }));
        if let Some(b) = hit.bad {
            bad_records.push((file.clone(), b.reason().to_string()));
        }
        let tm: Vec<Value> = modes[c]
            .iter()
            .filter(|m| m.f < corner)
            .map(|m| {
                json!({"f_hz": m.f, "zeta": m.zeta, "modal_constant_per_kg": m.phi_hit * m.phi_sensor,
                       "coulomb_force_n_per_sqrt_kg": (m.friction > 0.0).then_some(m.friction)})
            })
            .collect();
        let pulses: Vec<Value> = hit
            .pulses
            .iter()
            .map(|p| {
                json!({"start_s": p.t0, "duration_s": p.tau, "peak_N": p.peak,
                            "shape": if p.hertz { "sin^1.5" } else { "half-sine" }})
            })
            .collect();
        truth_recs.push(json!({
            "file": file, "L_over_D": cfg.ld, "hit": hit.number, "bad": hit.bad.map(|b| b.reason()),
            "pulses": pulses, "snr_db_first_hit": nz.snr_db, "accel_noise_rms_m_s2": nz.accel_rms,
            "dc_offsets": {"force_N": nz.dc.0, "accel_m_s2": nz.dc.1},
            "adc_range": nz.range.map(|(f, a)| json!({"force_N": f, "accel_m_s2": a})),
            "saturation": match hit.bad { Some(Bad::Saturation(s)) => json!({"clip_fraction_of_peak": s.frac,
                "window_s": s.window}), _ => Value::Null },
            "modes": tm,
        }));
        files.push(file);
    }
    let mut bar = json!({
        "description": "16 mm steel boring bar with flats, nominal data as used in the thesis model",
        "D_m": model::D, "E_Pa": model::E, "rho_kg_m3": model::RHO, "A_m2": model::A0, "I_m4": model::I0,
        "poisson": model::NU,
        "clamp": {"type": "bushing", "clamped_length_L2_m": L2, "believed_winkler_modulus_n_m2": k_believed,
                  "note": "clamp stiffness not measured; the believed value is the user's model"},
        "model_length_note": "bar modelled as L2 + overhang, free-free, overhang = (L/D)*D",
    });
    if let Some(d) = rig.bore {
        bar["bore_diameter_m"] = json!(d);
    }
    let aa = chain.anti_alias;
    let mut meas = json!({
        "sampling_rate_Hz": chain.fs, "record_length_s": chain.record_length(), "samples": chain.n,
        "pretrigger_s": chain.pretrigger,
        "anti_alias": {"type": aa.family.name(), "order": aa.order, "corner_Hz": aa.corner_hz, "channels": "both"},
        "excitation": "modal impact hammer near the tool tip, transverse direction",
        "force_channel": "hammer load cell, N", "response_channel": "accelerometer, transverse, m/s^2",
        "sensor_position_from_tip_m": rig.sensor_from_tip, "impact_position_from_tip_m": rig.hammer_from_tip,
    });
    if let Some(m) = rig.sensor_mass {
        meas["sensor_mass_kg"] = json!(m);
    }
    let manifest = json!({
        "id": format!("blind-{seed:016x}"),
        "title": "Impact-hammer recordings of a 16 mm steel boring bar clamped in a bushing, several overhangs",
        "bar": bar, "measurement": meas, "columns": ["time_s", "force_N", "accel_m_s2"],
        "recordings": manifest_recs,
        "notes": "hit 2 and higher (where present) are further hits of the same set-up.",
    });
    write_json(&dir.join("manifest.json"), &manifest)?;
    let (form, mut params) = effects::describe(effect, rig.sensor_mass);
    if let Effect::Friction { ratio } = effect {
        let fc: Vec<f64> = modes[cfgs.len() / 2].iter().map(|m| m.friction).filter(|f| *f > 0.0).collect();
        params = json!({"coulomb_force_per_mode_n_per_sqrt_kg": fc,
                        "ratio_zeta_coulomb_at_tenth_amplitude_to_zeta": &ratio[..fc.len()],
                        "sized_on_L_over_D": cfgs[cfgs.len() / 2].ld});
    }
    let chain_json = json!({
        "sampling_rate_Hz": chain.fs, "samples": chain.n, "pretrigger_s": chain.pretrigger,
        "anti_alias": {"type": aa.family.name(), "order": aa.order, "corner_Hz": aa.corner_hz},
        "simulation": if matches!(effect, Effect::Friction { .. }) {
            format!("continuous response on a {}x oversampled grid, bilinear pre-warped IIR, decimated",
                    chain.oversample())
        } else {
            "exact: pole-residue expansion of the analog chain times the modal accelerance, at the samples".into()
        },
        "anti_alias_corner_definition": "-3 dB (Bessel magnitude-normalised)",
        "sensor_from_tip_m": rig.sensor_from_tip, "hammer_from_tip_m": rig.hammer_from_tip,
        "force_noise_rms_N": chain.force_noise,
        "mains": chain.mains.map(|m| json!({"f_hz": m.f, "level_db_above_noise": m.level_db, "third_ratio": m.third})),
        "adc_16bit_range_factors": chain.adc.map(|(f, a)| json!({"force": f, "accel": a})),
        "pulse_shape": if chain.hertz { "sin^1.5" } else { "half-sine" }, "pulse_duration_nominal_s": chain.tau,
    });
    let truth = json!({
        "effect": name, "form": form, "params": params, "k_true_n_m2": rig.k_true,
        "k_believed_n_m2": k_believed, "declared_bore_m": rig.bore, "declared_sensor_mass_kg": rig.sensor_mass,
        "chain": chain_json, "detectability": figure, "seed": seed,
        "bad_records": bad_records.iter().map(|(f, r)| json!({"file": f, "reason": r})).collect::<Vec<_>>(),
        "records": truth_recs,
    });
    write_json(&dir.join("truth.json"), &truth)?;
    Ok(SetTruth {
        effect: name.map(String::from),
        form: truth["form"].as_str().unwrap_or_default().to_string(),
        dir: dir.to_path_buf(),
        seed,
        files,
        bad_records,
        detectability: truth["detectability"].clone(),
        json: truth,
    })
}
