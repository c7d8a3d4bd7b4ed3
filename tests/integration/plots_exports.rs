//! Plots and exports of every result kind over HTTP (issue 13): each plot a result lists is well-formed SVG with
//! axis titles that carry a unit, the CLI's `--plots-dir` writes the same files, every export downloads with its
//! file name, CSV tables parse, and the `.frf` and UFF 58 of the modal receptance and of a sweep's first-harmonic
//! receptance read back by boresim's own readers equal the result document to 1e-12.

use std::collections::BTreeMap;
use std::process::Command;

use serde_json::{Value, json};

use crate::common::{Backend, TestDb, TestServer, example, local_result, upload_file};

const MANIFEST: &str = env!("CARGO_MANIFEST_DIR");

fn short_sim() -> Value {
    json!({"transient_periods": 20, "measured_periods": 30})
}

fn modal_doc() -> Value {
    let mut d = example("modal_table4_ld7");
    d["frf"] = json!({"damping_ratios": [0.01], "frequency_hz": {"from": 100.0, "to": 6000.0, "count": 400}});
    d
}

fn sweep_doc() -> Value {
    let mut d = example("frf_sweep_table9_ld7");
    d["frequency_ratio"] = json!({"from": 0.92, "to": 1.04, "count": 4});
    d["ensemble"] = json!(2);
    d["simulation"] = short_sim();
    d
}

fn forced_doc() -> Value {
    let mut d = example("forced_response_ld7_id_ratio098");
    d["simulation"] = short_sim();
    d
}

fn map_doc() -> Value {
    let mut d = example("parametric_map_ld7_gap_force");
    d["axes"] = json!([
        {"parameter": "gap_multiplier", "values": [0.5, 1.0]},
        {"parameter": "force_multiplier", "values": [0.5, 1.0]}
    ]);
    d["ensemble"] = json!(1);
    d["search"] = json!({"coarse_points": 3, "refine_steps": 1});
    d["simulation"] = short_sim();
    d
}

fn reconcile_doc() -> Value {
    let path = format!("{MANIFEST}/examples/reconcile/steel_cantilever.json");
    let mut d: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    d["candidates"] = json!(["timoshenko"]);
    d
}

/// A plot's SVG: well-formed XML with an `<svg>` root, and at least two text elements naming a quantity with its
/// unit in brackets (the axis titles).
fn check_svg(what: &str, svg: &str) {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("{what}: not well-formed XML: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "svg", "{what}");
    let texts: Vec<String> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.descendants().filter_map(|t| t.text()).collect::<String>())
        .collect();
    let axis_titles: Vec<&String> = texts
        .iter()
        .filter(|t| {
            let t = t.trim();
            t.ends_with(']') && t.find('[').is_some_and(|i| i > 0 && i + 2 < t.len())
        })
        .collect();
    assert!(
        axis_titles.len() >= 2,
        "{what}: axis titles with units, found {axis_titles:?} among {} texts",
        texts.len()
    );
}

async fn plots_of(s: &TestServer, id: &str) -> BTreeMap<String, String> {
    let list = s.get_json(&format!("/v1/jobs/{id}/plots")).await;
    let mut out = BTreeMap::new();
    for p in list["plots"].as_array().expect("plots") {
        let name = p["name"].as_str().unwrap().to_owned();
        assert!(!p["title"].as_str().unwrap().is_empty());
        let r = s.get(p["url"].as_str().unwrap()).await;
        assert_eq!(r.status(), 200, "{id} {name}");
        assert_eq!(r.headers()["content-type"], "image/svg+xml");
        out.insert(name, r.text().await.unwrap());
    }
    out
}

/// `boresim run DOC --plots-dir DIR`: the files it writes, by plot name.
fn cli_plots(doc: &Value, dir_of_doc: &std::path::Path) -> BTreeMap<String, String> {
    let tmp = tempfile::tempdir().unwrap();
    let job = dir_of_doc.join(format!("plots-exports-{}.json", std::process::id()));
    std::fs::write(&job, doc.to_string()).unwrap();
    let plots = tmp.path().join("plots");
    let out = Command::new(env!("CARGO_BIN_EXE_boresim"))
        .args(["run", job.to_str().unwrap(), "--quiet", "--out", tmp.path().join("r.json").to_str().unwrap()])
        .args(["--plots-dir", plots.to_str().unwrap()])
        .output()
        .unwrap();
    std::fs::remove_file(&job).ok();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::read_dir(&plots)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (p.file_stem().unwrap().to_string_lossy().into_owned(), std::fs::read_to_string(&p).unwrap())
        })
        .collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn every_kind_has_plots_and_exports() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;

    // the recordings go up as uploads
    let hit = std::fs::read(format!("{MANIFEST}/tests/data/hammer-ld3-9-control/LD4_hit1.csv")).unwrap();
    let (status, up) = upload_file(&s, "LD4_hit1.csv", &hit).await;
    assert!(status == 201 || status == 200, "{up}");
    let manifest: Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{MANIFEST}/tests/data/hammer-ld3-9-control/analysis.json")).unwrap(),
    )
    .unwrap();
    let mut rec = manifest["recordings"][1].clone();
    assert_eq!(rec["file"], "LD4_hit1.csv");
    rec["file"] = up["ref"].clone();
    let mut analysis = json!({"kind": "recording_analysis", "bar": {}, "clamp": {}, "recordings": [rec]});
    if let Some(o) = manifest.get("options") {
        analysis["options"] = o.clone();
    }
    let lvm =
        std::fs::read(format!("{MANIFEST}/tests/data/real/steel-cantilever-impulse/timeseries_data.lvm")).unwrap();
    let (status, up) = upload_file(&s, "timeseries_data.lvm", &lvm).await;
    assert!(status == 201 || status == 200, "{up}");
    let mut reconcile = reconcile_doc();
    reconcile["records"][0]["recording"]["file"] = up["ref"].clone();

    let docs: Vec<(&str, Value)> = vec![
        ("modal", modal_doc()),
        ("stability", example("stability_ld7_standard")),
        ("cutting", example("cutting_ld45_standard")),
        ("cutting_scan", example("cutting_scan_ld7_tap_test")),
        ("overhang_limit", example("overhang_limit_table12_standard")),
        ("frf_sweep", sweep_doc()),
        ("forced_response", forced_doc()),
        ("parametric_map", map_doc()),
        ("recording_analysis", analysis),
        ("reconcile", reconcile),
    ];
    let mut ids = Vec::new();
    for (kind, doc) in &docs {
        let (status, id) = s.submit(doc).await;
        assert_eq!(status, 202, "{kind}");
        ids.push(id);
    }
    let mut by_kind: BTreeMap<&str, (String, BTreeMap<String, String>)> = BTreeMap::new();
    for ((kind, _), id) in docs.iter().zip(&ids) {
        let job = s.wait_finished(id).await;
        assert_eq!(job["status"], "succeeded", "{kind}: {job}");
        let plots = plots_of(&s, id).await;
        assert!(!plots.is_empty(), "{kind} has no plots");
        for (name, svg) in &plots {
            check_svg(&format!("{kind}/{name}"), svg);
        }
        by_kind.insert(kind, (id.clone(), plots));
    }
    // the kinds' plots, by name
    let names = |k: &str| by_kind[k].1.keys().cloned().collect::<Vec<_>>();
    assert_eq!(names("modal"), ["mode_shapes", "receptance"]);
    assert_eq!(names("stability"), ["chatter_frequency", "lobes"]);
    assert_eq!(names("cutting"), ["acceleration", "detail", "vibration"]);
    assert_eq!(names("cutting_scan"), ["stability_map"]);
    assert_eq!(names("overhang_limit"), ["margins"]);
    assert_eq!(names("frf_sweep"), ["ensemble_spread", "frf"]);
    assert_eq!(names("forced_response"), ["ball_classes", "ball_trajectories", "time_series", "tip_orbit"]);
    assert_eq!(names("parametric_map"), ["peak_rms", "zeta_eq"]);
    assert!(names("recording_analysis").iter().any(|n| n == "spectrum_1"), "{:?}", names("recording_analysis"));
    assert!(names("recording_analysis").iter().any(|n| n == "coherence_1"));
    assert!(names("recording_analysis").iter().any(|n| n.starts_with("decay_1_")));
    assert!(names("reconcile").len() >= 2);

    // the CLI writes the same files (documents whose files are paths: the examples' directory)
    let scratch = tempfile::tempdir().unwrap();
    for (kind, doc) in docs.iter().take(8) {
        assert_eq!(cli_plots(doc, scratch.path()), by_kind[kind].1, "{kind}: CLI and HTTP plots differ");
    }
    let reconcile_dir = std::path::Path::new(MANIFEST).join("examples/reconcile");
    assert_eq!(cli_plots(&reconcile_doc(), &reconcile_dir), by_kind["reconcile"].1);

    // every export downloads with its file name; CSV tables parse with a header row and equal-length rows
    for (kind, (id, _)) in &by_kind {
        let list = s.get_json(&format!("/v1/jobs/{id}/exports")).await;
        let exports = list["exports"].as_array().unwrap();
        assert!(exports.iter().any(|e| e["format"] == "csv"), "{kind}: no CSV");
        for e in exports {
            let r = s.get(e["url"].as_str().unwrap()).await;
            assert_eq!(r.status(), 200, "{kind} {e}");
            let cd = r.headers()["content-disposition"].to_str().unwrap().to_owned();
            assert_eq!(cd, format!("attachment; filename=\"{}\"", e["filename"].as_str().unwrap()));
            assert!(e["filename"].as_str().unwrap().starts_with(&format!("boresim-{kind}-{id}.")));
            let body = r.bytes().await.unwrap();
            if e["format"] == "csv" {
                let mut rd = csv::Reader::from_reader(&body[..]);
                let width = rd.headers().unwrap().len();
                assert!(width >= 2, "{kind} {e}");
                let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
                assert!(!rows.is_empty(), "{kind} {e}: no rows");
                assert!(rows.iter().all(|r| r.len() == width));
            }
        }
    }

    // modal receptance: .frf and UFF 58 read back equal the result document
    use boresim::formats::Limits;
    let (modal_id, _) = &by_kind["modal"];
    let result = s.get_json(&format!("/v1/jobs/{modal_id}/result")).await;
    let frf = &result["frf"];
    let f: Vec<f64> = serde_json::from_value(frf["frequency_hz"].clone()).unwrap();
    let re: Vec<f64> = serde_json::from_value(frf["real_m_n"].clone()).unwrap();
    let im: Vec<f64> = serde_json::from_value(frf["imag_m_n"].clone()).unwrap();
    let text = s.get(&format!("/v1/jobs/{modal_id}/result?format=frf")).await.text().await.unwrap();
    let back = boresim::formats::cutpro_frf::read_cutpro_frf(&text, &Limits::default()).unwrap();
    assert_eq!(back.frequency_hz.len(), f.len());
    for i in 0..f.len() {
        assert!(
            close(back.frequency_hz[i], f[i]) && close(back.values[i].re, re[i]) && close(back.values[i].im, im[i])
        );
    }
    let uff = s.get(&format!("/v1/jobs/{modal_id}/result?format=uff58")).await.bytes().await.unwrap();
    let sets = boresim::formats::uff::read_uff58(&uff, &Limits::default()).unwrap();
    let back = sets[0].to_frf().unwrap();
    for i in 0..f.len() {
        assert!(
            close(back.frequency_hz[i], f[i]) && close(back.values[i].re, re[i]) && close(back.values[i].im, im[i])
        );
    }
    // the sweep: its first-harmonic receptance (damped bar, ensemble mean) as .frf and UFF 58
    let (sweep_id, _) = &by_kind["frf_sweep"];
    let result = s.get_json(&format!("/v1/jobs/{sweep_id}/result")).await;
    let points = result["points"].as_array().unwrap();
    let num = |p: &Value, k: &str| p[k].as_f64().unwrap_or_else(|| panic!("{k} in {p}"));
    let text = s.get(&format!("/v1/jobs/{sweep_id}/result?format=frf")).await.text().await.unwrap();
    let from_frf = boresim::formats::cutpro_frf::read_cutpro_frf(&text, &Limits::default()).unwrap();
    let uff = s.get(&format!("/v1/jobs/{sweep_id}/result?format=uff58")).await.bytes().await.unwrap();
    let from_uff = boresim::formats::uff::read_uff58(&uff, &Limits::default()).unwrap()[0].to_frf().unwrap();
    for back in [from_frf, from_uff] {
        assert_eq!(back.frequency_hz.len(), points.len());
        for (i, p) in points.iter().enumerate() {
            assert!(close(back.frequency_hz[i], num(p, "frequency_hz")));
            assert!(close(back.values[i].re, num(p, "receptance_real_m_n")));
            assert!(close(back.values[i].im, num(p, "receptance_imag_m_n")));
            // the first harmonic's magnitude is the RMS gain's up to the higher harmonics impacts add: within 15 %
            let force_n = sweep_doc()["excitation"]["force_x_n"].as_f64().unwrap();
            let static_m_per_n = num(&result["model"], "static_mode1_deflection_m").abs() / force_n;
            let g = back.values[i].norm() / static_m_per_n;
            let rms_gain = num(&p["gain"], "mean");
            assert!((g / rms_gain - 1.0).abs() < 0.15, "point {i}: |G|/static {g} vs RMS gain {rms_gain}");
        }
    }
    // bad parameters are problems naming them
    for (q, what) in [("format=xls", "format"), ("format=csv&table=nope", "nope"), ("table=modes", "table")] {
        let r = s.get(&format!("/v1/jobs/{modal_id}/result?{q}")).await;
        assert!(r.status() == 400 || r.status() == 404, "{q}: {}", r.status());
        assert!(r.text().await.unwrap().contains(what), "{q}");
    }
    // the local result equals the served one (so the CLI's export is the service's)
    assert_eq!(local_result(&modal_doc()), s.get_json(&format!("/v1/jobs/{modal_id}/result")).await);
    s.stop().await;
}

/// `POST /v1/safe-depth?plots=true` carries the envelope and the `lobes` plot; without it, neither.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn safe_depth_plot_on_request() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;
    let req = example("safe_depth_ld7_standard");
    let plain: Value = s.post_json("/v1/safe-depth", &req).await.json().await.unwrap();
    assert!(plain.get("plots").is_none() && plain.get("envelope").is_none(), "{plain}");
    let r = s.post_json("/v1/safe-depth?plots=true", &req).await;
    assert_eq!(r.status(), 200);
    let with: Value = r.json().await.unwrap();
    assert_eq!(with["safe_depth_m"], plain["safe_depth_m"]);
    assert!(with["envelope"].as_array().unwrap().len() > 10);
    check_svg("safe_depth/lobes", with["plots"]["lobes"].as_str().unwrap());
    let r = s.post_json("/v1/safe-depth?plots=maybe", &req).await;
    assert_eq!(r.status(), 400);
    s.stop().await;
}

/// `GET /` is the page; every script and style sheet it names is served embedded with its content type and a
/// content-security policy; a name that is not an asset is a 404 problem (no path reaches the file system).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_and_its_assets_are_served() {
    let db = TestDb::new(Backend::Sqlite).await;
    let s = TestServer::start(&db, &[]).await;
    let r = s.get("/").await;
    assert_eq!(r.status(), 200);
    assert!(r.headers()["content-type"].to_str().unwrap().starts_with("text/html"));
    let html = r.text().await.unwrap();
    let mut assets = Vec::new();
    for attr in ["src=\"/assets/", "href=\"/assets/"] {
        for (i, _) in html.match_indices(attr) {
            let rest = &html[i + attr.len() - "/assets/".len()..];
            assets.push(rest[..rest.find('"').unwrap()].to_string());
        }
    }
    assert!(assets.iter().filter(|a| a.ends_with(".js")).count() >= 2, "{assets:?}");
    assert!(assets.iter().any(|a| a.ends_with(".css")), "{assets:?}");
    for a in &assets {
        let r = s.get(a).await;
        assert_eq!(r.status(), 200, "{a}");
        let ct = r.headers()["content-type"].to_str().unwrap().to_string();
        let want = if a.ends_with(".js") { "text/javascript" } else { "text/css" };
        assert!(ct.starts_with(want), "{a}: {ct}");
        assert!(r.headers().contains_key("content-security-policy"), "{a}");
        assert!(!r.text().await.unwrap().is_empty(), "{a}");
    }
    for bad in ["/assets/nope.js", "/assets/..%2FCargo.toml", "/assets/index.html"] {
        let r = s.get(bad).await;
        assert_eq!(r.status(), 404, "{bad}");
        assert!(r.headers()["content-type"].to_str().unwrap().starts_with("application/problem+json"), "{bad}");
    }
    s.stop().await;
}
