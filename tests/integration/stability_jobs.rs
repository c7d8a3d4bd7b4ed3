//! The `stability` job and the safe-depth request: Eq. (54) and the lobe relation through the job document, the
//! impact-damper bar's envelope raised by the ratio of ζ(1+ζ), bad cutting data rejected by field, and the
//! envelope's uncertainty band over HTTP (result section, plot, CSV, 422s).

use boresim::documents::stability::SafeDepthRequestDoc;
use boresim::documents::{JobDocument, JobResultDoc};
use boresim::jobs::{self, JobSpec};
use boresim::physics::{NeverCancel, NoProgress};
use serde_json::{Value, json};

use crate::common::{Backend, TestDb, TestServer};

fn example(name: &str) -> Value {
    let p = format!("{}/examples/thesis/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn run(v: &Value) -> Value {
    let doc: JobDocument = serde_json::from_value(v.clone()).unwrap();
    let spec = JobSpec::try_from(&doc).unwrap();
    serde_json::to_value(JobResultDoc::from(&jobs::run(&spec, &NoProgress, &NeverCancel).unwrap())).unwrap()
}

/// Issue 5, Done-when 1, through the job document: a_lim,min = 2kζ(1+ζ)/K_f and n = 60ω_c/(2πk + ε).
#[test]
fn sdof_document_meets_eq54_and_the_lobe_relation() {
    let r = run(&example("stability_sdof_issue_example.json"));
    let (k, z, kf, fnat) = (1.2e6, 0.0045, 2.0e9, 725.15);
    let eq54 = 2.0 * k * z * (1.0 + z) / kf;
    let min = r["min_depth_m"].as_f64().unwrap();
    assert!((min / eq54 - 1.0).abs() < 1e-3, "{min} vs {eq54}");
    for lobe in r["lobes"].as_array().unwrap().iter().take(5) {
        let idx = lobe["index"].as_f64().unwrap();
        for p in lobe["points"].as_array().unwrap().iter().step_by(7) {
            let fc = p["chatter_frequency_hz"].as_f64().unwrap();
            let rr = fc / fnat;
            // SDOF phase: ψ = atan2(−2ζr, 1 − r²) (below −π/2 above resonance), ε = 3π + 2ψ
            let psi = (-2.0 * z * rr).atan2(1.0 - rr * rr);
            let eps = 3.0 * std::f64::consts::PI + 2.0 * psi;
            let n = 60.0 * 2.0 * std::f64::consts::PI * fc / (2.0 * std::f64::consts::PI * idx + eps);
            let got = p["spindle_speed_rpm"].as_f64().unwrap();
            assert!((got / n - 1.0).abs() < 1e-3, "lobe {idx}: {got} vs {n}");
            let re = (1.0 - rr * rr) / (k * ((1.0 - rr * rr).powi(2) + (2.0 * z * rr).powi(2)));
            let a = -1.0 / (2.0 * kf * re);
            assert!((p["depth_m"].as_f64().unwrap() / a - 1.0).abs() < 1e-3);
        }
    }
}

/// Issue 5, Done-when 4: the impact-damper bar's envelope lies above the standard one by the ratio of ζ(1+ζ).
#[test]
fn impact_damper_raises_the_envelope_by_the_damping_ratio() {
    let std = run(&example("stability_ld7_standard.json"));
    let mut id = example("stability_ld7_impact_damper.json");
    // a short sweep keeps the test fast; the README's figure uses the full default sweep
    id["damper_sweep"] = json!({"frequency_ratio": {"from": 0.9, "to": 1.1, "count": 9}, "ensemble": 2,
                                "simulation": {"transient_periods": 50, "measured_periods": 100}});
    let id = run(&id);
    let z_eq = id["zeta_eq"].as_f64().unwrap();
    let z = 0.0045;
    assert!(z_eq > 3.0 * z, "the damper adds damping: ζ_eq = {z_eq}");
    let ratio = id["min_depth_m"].as_f64().unwrap() / std["min_depth_m"].as_f64().unwrap();
    let expected = z_eq * (1.0 + z_eq) / (z * (1.0 + z));
    assert!((ratio / expected - 1.0).abs() < 5e-3, "ratio {ratio} vs ζ(1+ζ) ratio {expected}");
    // and point by point the ID envelope is above
    let (e_std, e_id) = (std["envelope"].as_array().unwrap(), id["envelope"].as_array().unwrap());
    let min_std = e_std.iter().map(|p| p["depth_m"].as_f64().unwrap()).fold(f64::INFINITY, f64::min);
    let min_id = e_id.iter().map(|p| p["depth_m"].as_f64().unwrap()).fold(f64::INFINITY, f64::min);
    assert!(min_id > 3.0 * min_std);
}

#[test]
fn safe_depth_rejects_bad_cutting_data_by_field() {
    let base = example("safe_depth_ld7_standard.json");
    let cases = [
        ("specific_cutting_force_n_m2", json!(0.0), "/cutting/specific_cutting_force_n_m2"),
        ("specific_cutting_force_n_m2", json!(-2e9), "/cutting/specific_cutting_force_n_m2"),
        ("safety_factor", json!(-1.0), "/cutting/safety_factor"),
        ("safety_factor", json!(0.5), "/cutting/safety_factor"),
        ("cutting_speed_m_min", json!(5000.0), "/cutting/spindle_speed_rpm"),
        ("bore_diameter_m", json!(-0.04), "/cutting/bore_diameter_m"),
    ];
    for (key, value, pointer) in cases {
        let mut d = base.clone();
        d["cutting"][key] = value;
        let doc: SafeDepthRequestDoc = serde_json::from_value(d).unwrap();
        let err = doc.to_job(None).expect_err(pointer);
        assert_eq!(err.pointer, pointer, "{key}: {}", err.reason);
    }
    // the good request answers
    let doc: SafeDepthRequestDoc = serde_json::from_value(base).unwrap();
    let (job, q) = doc.to_job(None).unwrap();
    let (sd, _) = jobs::stability::safe_depth(&job, &q, &NoProgress, &NeverCancel).unwrap();
    assert!(sd.safe_depth_m > 0.0 && sd.safe_depth_m <= sd.limit_depth_m / 1.5 * (1.0 + 1e-12));
    assert!(sd.safe_depth_m >= sd.min_depth_m / 1.5 * (1.0 - 1e-12));
}

/// Issue 5, Done-when 2 (partly): a textbook multi-mode case — Altintas, *Manufacturing Automation*, 2nd ed. (2012),
/// the two-DOF shaping example (p. 131): modes of 250 Hz (ζ 1.2 %, k 2.26e8 N/m) and 150 Hz (ζ 1.0 %,
/// k 2.13e8 N/m) oriented at 30° and −45° from the force/chip direction, K_f = 1000 MPa. The book's oriented FRF is
/// Φ = Σ cos²θ_j · H_j (our μ_j = cos(β − α_j) cos α_j with β = 0). Its printed critical depth and chatter frequency
/// could not be consulted offline, so the reference is the book's formula evaluated here by brute force (1 mHz scan):
/// a_lim,min = 7.185 mm at 252.98 Hz.
#[test]
fn textbook_two_mode_shaping_example_matches_the_oriented_frf_scan() {
    let p = format!("{}/examples/textbook/stability_altintas_2dof_shaping.json", env!("CARGO_MANIFEST_DIR"));
    let r = run(&serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap());
    let modes = [(250.0, 2.26e8, 0.012, 30f64), (150.0, 2.13e8, 0.010, -45f64)];
    let kf = 1.0e9;
    let (mut best, mut f_best) = (f64::INFINITY, 0.0);
    let mut f = 100.0;
    while f < 300.0 {
        let w = 2.0 * std::f64::consts::PI * f;
        let re: f64 = modes
            .iter()
            .map(|&(fnat, k, z, th): &(f64, f64, f64, f64)| {
                let wn = 2.0 * std::f64::consts::PI * fnat;
                let (a, b) = (wn * wn - w * w, 2.0 * z * wn * w);
                th.to_radians().cos().powi(2) * (wn * wn / k) * a / (a * a + b * b)
            })
            .sum();
        if re < 0.0 && -1.0 / (2.0 * kf * re) < best {
            best = -1.0 / (2.0 * kf * re);
            f_best = f;
        }
        f += 1e-3;
    }
    let min = r["min_depth_m"].as_f64().unwrap();
    let fc = r["min_depth_chatter_frequency_hz"].as_f64().unwrap();
    assert!((min / best - 1.0).abs() < 1e-3, "{min} vs {best}");
    assert!((fc / f_best - 1.0).abs() < 1e-3, "{fc} vs {f_best}");
    assert!((min - 7.185e-3).abs() < 1e-6 && (fc - 252.98).abs() < 0.01, "{min} m at {fc} Hz");
    let factors: Vec<f64> = r["directional_factors"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!((factors[0] - 0.75).abs() < 1e-12 && (factors[1] - 0.5).abs() < 1e-12, "{factors:?}");
}

/// Issue 15 item 5 through the safe-depth document: tap-test modes with standard uncertainties and a confidence
/// give a safe depth at that confidence below the nominal one, the Monte Carlo and linearised limits beside each
/// other; a confidence without uncertainty-bearing modes, and a bad uncertainty, are refused by field.
#[test]
fn safe_depth_at_a_confidence() {
    let req = json!({
        "modes": [{"natural_frequency_hz": 725.0, "stiffness_n_m": 1.2e6, "damping_ratio": 0.02,
                   "uncertainty": {"natural_frequency_hz": 1.5, "stiffness_n_m": 3.6e4, "damping_ratio": 0.001}}],
        "cutting": {"specific_cutting_force_n_m2": 2e9, "spindle_speed_rpm": 9000, "safety_factor": 1.5},
        "confidence": {"probability": 0.95, "draws": 2000, "seed": 3}
    });
    let doc: SafeDepthRequestDoc = serde_json::from_value(req.clone()).unwrap();
    let (job, q) = doc.to_job(None).unwrap();
    let c = doc.confidence().unwrap().expect("asked for");
    let (sd, _) = jobs::stability::safe_depth(&job, &q, &NoProgress, &NeverCancel).unwrap();
    let cl = jobs::stability::confident_limit(&job, q.spindle_speed_rpm, &c).unwrap();
    assert!(
        (cl.nominal_limit_m / sd.limit_depth_m - 1.0).abs() < 1e-9,
        "{} vs {}",
        cl.nominal_limit_m,
        sd.limit_depth_m
    );
    assert!(cl.limit_m < sd.limit_depth_m, "the 95 % limit lies below the nominal one");
    assert!(
        (cl.limit_m / cl.linearised_limit_m - 1.0).abs() < 0.05,
        "MC {} vs linearised {}",
        cl.limit_m,
        cl.linearised_limit_m
    );
    // the same answer again (seeded)
    assert_eq!(cl, jobs::stability::confident_limit(&job, q.spindle_speed_rpm, &c).unwrap());

    let mut bar = example("safe_depth_ld7_standard.json");
    bar["confidence"] = json!({"probability": 0.95});
    let e = serde_json::from_value::<SafeDepthRequestDoc>(bar).unwrap().confidence().unwrap_err();
    assert_eq!(e.pointer, "/confidence", "{}", e.reason);
    let mut neg = req.clone();
    neg["modes"][0]["uncertainty"]["damping_ratio"] = json!(-0.001);
    let doc: SafeDepthRequestDoc = serde_json::from_value(neg).unwrap();
    let (job, q) = doc.to_job(None).unwrap();
    let err =
        jobs::stability::confident_limit(&job, q.spindle_speed_rpm, &doc.confidence().unwrap().unwrap()).unwrap_err();
    let p = boresim::documents::job_error_pointer(&err).expect("a field error");
    assert_eq!(p.pointer, "/modes/0/uncertainty/damping_ratio", "{}", p.reason);
    let mut half = req;
    half["confidence"]["probability"] = json!(0.4);
    let doc: SafeDepthRequestDoc = serde_json::from_value(half).unwrap();
    let (job, q) = doc.to_job(None).unwrap();
    let err =
        jobs::stability::confident_limit(&job, q.spindle_speed_rpm, &doc.confidence().unwrap().unwrap()).unwrap_err();
    assert_eq!(boresim::documents::job_error_pointer(&err).unwrap().pointer, "/confidence/probability");
}

/// Issue 15 item 5 through the `stability` job over HTTP: the tap-test mode of
/// `examples/textbook/stability_band_sdof.json` (0.2 %, 3 %, 5 % standard uncertainties on f, k, ζ; 500 draws at 50
/// speeds to keep a debug run short) posted to the real server and polled; its result's `band` section spans the
/// range end to end, its 5 %, 50 % and 95 % quantiles (Monte Carlo and linearised) lie in order around the nominal
/// limit, which is never below a_lim,min (the quantiles' agreement is the job's unit test); the `lobes` plot draws
/// the band with its probabilities in the legend; the `band` CSV table holds the same numbers bit for bit. A band
/// with a bar model's modes or without any uncertainty, a bad or unsorted probability and too few draws are 422s
/// naming the field.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stability_band_over_http() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;
    let path = format!("{}/examples/textbook/stability_band_sdof.json", env!("CARGO_MANIFEST_DIR"));
    let mut doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    doc["band"]["draws"] = json!(500);
    doc["band"]["speeds"] = json!(50);
    let (status, id) = s.submit(&doc).await;
    assert_eq!(status, 202);
    let job = s.wait_finished(&id).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let r = s.get_json(&format!("/v1/jobs/{id}/result")).await;
    let b = &r["band"];
    let nums = |v: &Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
    let speeds = nums(&b["spindle_speed_rpm"]);
    assert_eq!(speeds.len(), 50);
    assert_eq!((speeds[0], speeds[49]), (4000.0, 20000.0));
    assert_eq!(nums(&b["probabilities"]), [0.05, 0.5, 0.95]);
    assert_eq!(b["draws"], 500);
    assert_eq!(b["seed"], 1);
    assert!(b["basis"].as_str().unwrap().contains("truncated"), "{}", b["basis"]);
    assert_eq!(r["modes"][0]["uncertainty"]["stiffness_n_m"], 36000.0);
    let nominal = nums(&b["nominal_depth_m"]);
    let mc: Vec<Vec<f64>> = b["monte_carlo_depth_m"].as_array().unwrap().iter().map(nums).collect();
    let lin: Vec<Vec<f64>> = b["linearised_depth_m"].as_array().unwrap().iter().map(nums).collect();
    let std = nums(&b["linearised_std_m"]);
    assert_eq!((mc.len(), lin.len()), (3, 3));
    let min = r["min_depth_m"].as_f64().unwrap();
    for i in 0..50 {
        assert!(nominal[i] >= min * (1.0 - 1e-9), "{} rpm", speeds[i]);
        assert!(mc[0][i] < nominal[i] && nominal[i] < mc[2][i], "{} rpm", speeds[i]);
        assert!(lin[0][i] < nominal[i] && nominal[i] < lin[2][i] && std[i] > 0.0, "{} rpm", speeds[i]);
    }

    // the lobes plot shows the band
    let list = s.get_json(&format!("/v1/jobs/{id}/plots")).await;
    let names: Vec<&str> = list["plots"].as_array().unwrap().iter().map(|p| p["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["lobes", "chatter_frequency"]);
    let lobes = list["plots"].as_array().unwrap().iter().find(|p| p["name"] == "lobes").unwrap();
    let svg = s.get(lobes["url"].as_str().unwrap()).await;
    assert_eq!(svg.status(), 200);
    let svg = svg.text().await.unwrap();
    let xml = roxmltree::Document::parse(&svg).expect("well-formed SVG");
    let texts: Vec<String> = xml
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.descendants().filter_map(|t| t.text()).collect::<String>())
        .collect();
    for want in
        ["limit 5 %–95 % quantiles (Monte Carlo)", "limit 50 % quantile (Monte Carlo)", "n [rpm]", "depth of cut a ["]
    {
        assert!(texts.iter().any(|t| t.contains(want)), "{want} not among {texts:?}");
    }

    // the band table as CSV: the same numbers
    let exports = s.get_json(&format!("/v1/jobs/{id}/exports")).await;
    let url = exports["exports"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["url"].as_str().unwrap().ends_with("table=band"))
        .unwrap_or_else(|| panic!("no band table among {exports}"))["url"]
        .as_str()
        .unwrap()
        .to_owned();
    let body = s.get(&url).await.bytes().await.unwrap();
    let mut rd = csv::Reader::from_reader(&body[..]);
    let header: Vec<String> = rd.headers().unwrap().iter().map(str::to_owned).collect();
    assert_eq!(
        header,
        [
            "spindle_speed_rpm",
            "nominal_depth_m",
            "monte_carlo_p0.05_depth_m",
            "monte_carlo_p0.5_depth_m",
            "monte_carlo_p0.95_depth_m",
            "linearised_p0.05_depth_m",
            "linearised_p0.5_depth_m",
            "linearised_p0.95_depth_m",
            "linearised_std_m"
        ]
    );
    let rows: Vec<Vec<f64>> =
        rd.records().map(|r| r.unwrap().iter().map(|v| v.parse::<f64>().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 50);
    for (i, row) in rows.iter().enumerate() {
        let want = [speeds[i], nominal[i], mc[0][i], mc[1][i], mc[2][i], lin[0][i], lin[1][i], lin[2][i], std[i]];
        assert_eq!(row[..], want[..], "row {i}");
    }

    // 422s naming the field
    let mut bar = example("stability_ld7_standard.json");
    bar["band"] = json!({});
    let mut zero = doc.clone();
    zero["modes"][0].as_object_mut().unwrap().remove("uncertainty");
    let mut bad_p = doc.clone();
    bad_p["band"]["probabilities"] = json!([0.05, 1.5]);
    let mut unsorted = doc.clone();
    unsorted["band"]["probabilities"] = json!([0.5, 0.05]);
    let mut few = doc.clone();
    few["band"]["draws"] = json!(10);
    let mut unknown = doc.clone();
    unknown["band"]["quantiles"] = json!([0.5]);
    for (d, pointer) in [
        (bar, "/band"),
        (zero, "/band"),
        (bad_p, "/band/probabilities/1"),
        (unsorted, "/band/probabilities/1"),
        (few, "/band/draws"),
    ] {
        let r = s.post_json("/v1/jobs", &d).await;
        assert_eq!(r.status(), 422, "{pointer}");
        let body: Value = r.json().await.unwrap();
        let pointers: Vec<&str> =
            body["errors"].as_array().unwrap().iter().filter_map(|e| e["pointer"].as_str()).collect();
        assert_eq!(pointers, [pointer], "{body}");
    }
    let r = s.post_json("/v1/jobs", &unknown).await;
    assert!(r.status() == 400 || r.status() == 422, "unknown band field: {}", r.status());
    assert!(r.text().await.unwrap().contains("quantiles"));
    s.stop().await;
}
