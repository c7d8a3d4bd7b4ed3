//! The `cutting` job over HTTP: a stable and a chattering cut of a tap-test mode on either side of the linear
//! limit, the simulated verdicts agreeing with it and the growth rate with the characteristic root, and bad cutting
//! data rejected with a 422 that names the field.

use crate::common::{Backend, TestDb, TestServer};
use serde_json::{Value, json};

fn cut(depth_of_cut_m: f64) -> Value {
    json!({
        "kind": "cutting",
        "modes": [{"natural_frequency_hz": 725.0, "stiffness_n_m": 1.2e6, "damping_ratio": 0.02}],
        "cutting": {"specific_cutting_force_n_m2": 2.0e9, "depth_of_cut_m": depth_of_cut_m,
                    "feed_m_per_rev": 1.4e-4, "spindle_speed_rpm": 12000},
        "simulation": {"duration_s": 0.5}
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cuts_either_side_of_the_limit_and_bad_cutting_data() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;
    // The linear limit at 12 000 rpm for this mode is 25.17 µm (lobe 3).
    let mut results = Vec::new();
    for depth in [22e-6, 28e-6] {
        let (status, id) = s.submit(&cut(depth)).await;
        assert_eq!(status, 202);
        let job = s.wait_finished(&id).await;
        assert_eq!(job["status"], "succeeded", "{job}");
        results.push(s.get_json(&format!("/v1/jobs/{id}/result")).await);
    }
    for (r, verdict) in results.iter().zip(["stable", "chatter"]) {
        assert_eq!(r["kind"], "cutting");
        assert_eq!(r["verdict"], verdict, "{}", r["verdict_basis"]);
        let limit = r["linear"]["limit_depth_m"].as_f64().unwrap();
        assert!((limit / 25.17e-6 - 1.0).abs() < 1e-3, "{limit}");
        let growth = r["growth"]["rate_per_s"].as_f64().unwrap();
        let root = r["linear"]["root_growth_rate_per_s"].as_f64().unwrap();
        assert!((growth / root - 1.0).abs() < 0.1, "growth {growth} vs Re s {root}");
        let f = r["chatter_frequency_hz"].as_f64().unwrap();
        assert!((f / r["linear"]["root_frequency_hz"].as_f64().unwrap() - 1.0).abs() < 0.01);
        assert_eq!(r["detail"]["normal_displacement_m"].as_array().unwrap().len(), 2048);
        assert!(r["envelope"]["time_s"].as_array().unwrap().len() <= 1000);
    }
    assert!(results[0]["rms_acceleration_m_s2"].as_f64() < results[1]["rms_acceleration_m_s2"].as_f64());

    let bad: Vec<(Value, &str)> = vec![
        (json!({"depth_of_cut_m": -1e-4}), "/cutting/depth_of_cut_m"),
        (json!({"feed_m_per_rev": 0.0}), "/cutting/feed_m_per_rev"),
        (json!({"specific_cutting_force_n_m2": 0.0}), "/cutting/specific_cutting_force_n_m2"),
        (json!({"spindle_speed_rpm": null}), "/cutting/spindle_speed_rpm"),
        (json!({"spindle_speed_rpm": -3.0}), "/cutting/spindle_speed_rpm"),
        (json!({"spindle_speed_rpm": null, "cutting_speed_m_min": 360.0}), "/cutting/bore_diameter_m"),
        (
            json!({"spindle_speed_rpm": null, "cutting_speed_m_min": 360.0, "bore_diameter_m": -0.04}),
            "/cutting/bore_diameter_m",
        ),
    ];
    for (patch, pointer) in bad {
        let mut doc = cut(1e-5);
        for (k, v) in patch.as_object().unwrap() {
            if v.is_null() {
                doc["cutting"].as_object_mut().unwrap().remove(k);
            } else {
                doc["cutting"][k] = v.clone();
            }
        }
        let r = s.post_json("/v1/jobs", &doc).await;
        assert_eq!(r.status(), 422, "{pointer}");
        let body: Value = r.json().await.unwrap();
        assert!(body.to_string().contains(pointer), "{pointer}: {body}");
    }
    for (sim, pointer) in [
        (json!({"duration_s": 0.0}), "/simulation/duration_s"),
        (json!({"duration_s": 1.0e5}), "/simulation/duration_s"),
        (json!({"steps_per_mode_period": 2}), "/simulation/steps_per_mode_period"),
        (json!({"rms_acceleration_limit_m_s2": -1.0}), "/simulation/rms_acceleration_limit_m_s2"),
    ] {
        let mut doc = cut(1e-5);
        doc["simulation"] = sim;
        let r = s.post_json("/v1/jobs", &doc).await;
        assert_eq!(r.status(), 422, "{pointer}");
        let body: Value = r.json().await.unwrap();
        assert!(body.to_string().contains(pointer), "{pointer}: {body}");
    }
    let mut doc = cut(1e-5);
    doc["modes"][0]["damping_ratio"] = json!(1.2);
    let r = s.post_json("/v1/jobs", &doc).await;
    assert_eq!(r.status(), 422);
    assert!(r.text().await.unwrap().contains("/modes/0/damping_ratio"));

    // the scan: its axes are checked by field, a damper refused (its sweep would run in every cell)
    let scan = crate::common::example("cutting_scan_ld7_tap_test");
    for (field, value, pointer) in [
        ("spindle_speed_rpm", json!({"values": [3000.0, 2000.0]}), "/spindle_speed_rpm"),
        ("spindle_speed_rpm", json!({"from": 3000.0, "to": 2000.0, "count": 4}), "/spindle_speed_rpm/to"),
        ("depth_of_cut_m", json!({"from": 1e-6, "to": 1e-5, "count": 0}), "/depth_of_cut_m/count"),
        ("depth_of_cut_m", json!({"values": [-1e-6]}), "/depth_of_cut_m"),
        ("depth_of_cut_m", json!({"from": 1e-6}), "/depth_of_cut_m"),
    ] {
        let mut doc = scan.clone();
        doc[field] = value;
        let r = s.post_json("/v1/jobs", &doc).await;
        assert_eq!(r.status(), 422, "{pointer}");
        let body: Value = r.json().await.unwrap();
        assert!(body.to_string().contains(pointer), "{pointer}: {body}");
    }
    let mut doc = scan.clone();
    doc["cutting"]["feed_m_per_rev"] = json!(-1.0);
    let r = s.post_json("/v1/jobs", &doc).await;
    assert_eq!(r.status(), 422);
    assert!(r.text().await.unwrap().contains("/cutting/feed_m_per_rev"));
    s.stop().await;
}

/// `POST /v1/overhang-limit` queues an `overhang_limit` job (202 + Location, 200 for the identical request), whose
/// result names the longest stable overhang by each route; bad cut, insert or family data is a 422 naming the field.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn overhang_limit_for_cam() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;
    let mut req = crate::common::example("overhang_limit_table12_standard");
    req.as_object_mut().unwrap().remove("kind");
    let r = s.post_json("/v1/overhang-limit", &req).await;
    assert_eq!(r.status(), 202);
    let loc = r.headers()["location"].to_str().unwrap().to_owned();
    let body: Value = r.json().await.unwrap();
    assert_eq!(body["job"]["kind"], "overhang_limit");
    let id = body["job"]["id"].as_str().unwrap().to_owned();
    assert_eq!(loc, format!("/v1/jobs/{id}"));
    let again = s.post_json("/v1/overhang-limit", &req).await;
    assert_eq!(again.status(), 200);
    let job = s.wait_finished(&id).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let result = s.get_json(&format!("/v1/jobs/{id}/result")).await;
    let cases = result["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 7);
    // K_f was set so that the standard bar's limit at this speed is the cut's 0.1 mm at L/D 4.5
    let at45 = cases.iter().find(|c| c["length_to_diameter"] == 4.5).unwrap();
    assert!((at45["linear_margin"].as_f64().unwrap() - 1.0).abs() < 1e-3, "{at45}");
    // the longest stable overhang is one of the listed ones, and the shorter of the two answers limits
    let lin = result["longest_stable_linear_m"].as_f64().unwrap();
    let sim = result["longest_stable_simulated_m"].as_f64().unwrap();
    let expect = if lin < sim {
        "linear"
    } else if sim < lin {
        "simulation"
    } else {
        "both"
    };
    assert_eq!(result["limiting"], expect);
    assert!(cases.iter().any(|c| (c["overhang_m"].as_f64().unwrap() - lin).abs() < 1e-12));
    // every case's two verdicts agree away from the margin (the chip's nonlinearity only matters at the limit)
    for c in cases {
        let m = c["linear_margin"].as_f64().unwrap();
        if (m - 1.0).abs() > 0.05 {
            assert_eq!(c["linear_stable"].as_bool().unwrap(), c["simulated_verdict"] == "stable", "{c}");
        }
    }

    for (patch, pointer) in [
        (json!({"length_to_diameter": {"from": 3.0, "to": 6.0, "count": 0}}), "/length_to_diameter/count"),
        (json!({"length_to_diameter": {"values": [5.0, 4.0]}}), "/length_to_diameter"),
        (json!({"ball_rule": {"per_length_to_diameter": 2.0, "offset": -3.0}}), "/ball_rule"),
        (json!({"insert": {"entering_angle_deg": 200.0}}), "/insert/entering_angle_deg"),
    ] {
        let mut doc = req.clone();
        for (k, v) in patch.as_object().unwrap() {
            doc[k] = v.clone();
        }
        let r = s.post_json("/v1/overhang-limit", &doc).await;
        assert_eq!(r.status(), 422, "{pointer}");
        let body: Value = r.json().await.unwrap();
        assert!(body.to_string().contains(pointer), "{pointer}: {body}");
    }
    let mut doc = req.clone();
    doc["cutting"]["depth_of_cut_m"] = json!(0.0);
    let r = s.post_json("/v1/overhang-limit", &doc).await;
    assert_eq!(r.status(), 422);
    assert!(r.text().await.unwrap().contains("/cutting/depth_of_cut_m"));
    s.stop().await;
}

/// A cut of the impact-damper bar with its balls in the bar (`damper_model` `balls`, the default with a damper):
/// the balls impact, the result says which model ran and carries the linear route (ζ_eq of a short grid sweep)
/// beside it; `zeta_eq` runs the linear kernel instead; a bad tolerance is a 422 naming the field.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_impact_damper_bar_cut_with_its_balls() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;
    let mut doc = crate::common::example("cutting_ld45_standard");
    doc["bar"]["overhang_m"] = json!(0.096);
    doc["damper"] = json!({"balls": 5, "ball_diameter_m": 0.008, "ball_mass_kg": 0.0021071,
                           "cavity_diameter_m": 0.00833, "restitution": 0.6, "friction_coefficient": 0.1});
    doc["excitation"] = json!({"force_x_n": 1.78, "force_y_n": 2.136});
    // a short three-point grid sweep: this test is about the cut, not about ζ_eq
    doc["damper_sweep"] = json!({"frequency_ratio": {"from": 0.95, "to": 1.05, "count": 3}, "ensemble": 1,
                                 "simulation": {"transient_periods": 20, "measured_periods": 40}});
    doc["cutting"]["depth_of_cut_m"] = json!(2.0e-4);
    doc["simulation"] = json!({"duration_s": 0.08});
    let mut results = Vec::new();
    for model in [None, Some("zeta_eq")] {
        let mut d = doc.clone();
        if let Some(m) = model {
            d["simulation"]["damper_model"] = json!(m);
        }
        let (status, id) = s.submit(&d).await;
        assert_eq!(status, 202);
        let job = s.wait_finished(&id).await;
        assert_eq!(job["status"], "succeeded", "{job}");
        results.push(s.get_json(&format!("/v1/jobs/{id}/result")).await);
    }
    let (balls, zeta) = (&results[0], &results[1]);
    assert_eq!(balls["damper_model"], "balls");
    assert!(balls["balls"]["impacts"].as_u64().unwrap() > 0, "{}", balls["balls"]);
    assert!(balls["balls"]["steps"].as_u64().unwrap() > 0);
    assert_eq!(zeta["damper_model"], "zeta_eq");
    assert!(zeta.get("balls").is_none());
    // both carry the same linear route (the sweep's ζ_eq in mode 1)
    assert_eq!(balls["linear"]["limit_depth_m"], zeta["linear"]["limit_depth_m"]);
    assert_eq!(balls["zeta_eq_basis"], "grid_sdof_fit");
    for r in [balls, zeta] {
        assert!(["stable", "chatter"].contains(&r["verdict"].as_str().unwrap()));
        assert!(r["detail"]["normal_displacement_m"].as_array().unwrap().len() > 100);
    }
    let mut bad = doc.clone();
    bad["simulation"]["relative_tolerance"] = json!(0.5);
    let r = s.post_json("/v1/jobs", &bad).await;
    assert_eq!(r.status(), 422);
    assert!(r.text().await.unwrap().contains("/simulation/relative_tolerance"));
    s.stop().await;
}
