//! UFF 58 / 58b against pyuff, and the CutPro `.frf` round trip.
//!
//! `tests/data/uff/` holds small fixtures written by pyuff (regenerate with
//! `tests/uff/run.sh --update`) and `values.json` with the exact float64 values pyuff was given
//! (`written`) and what pyuff itself reads back (`read_back`). Checks:
//! * ASCII 58: every value equals pyuff's own reading bit for bit (both parse the same
//!   printed decimal) and the written value to the printed precision (`%20.11e`: 12
//!   significant digits, |error| ≤ 5e-12 relative; subnormals to 1e-310 absolute);
//! * binary 58b: bit for bit equal to the written values;
//! * our writers reproduce pyuff's files byte for byte from the parsed datasets.
//!
//! `BORESIM_UFF_FIXTURES=<dir>` (set by `tests/uff/run.sh`) repeats the checks on freshly
//! generated fixtures; without it that test only reports that it checked the committed set.

use boresim::formats::Limits;
use boresim::formats::cutpro_frf::{read_cutpro_frf, write_cutpro_frf};
use boresim::formats::uff::{Uff58, UffValues, read_uff58};
use boresim::formats::uff_write::{write_uff58_ascii, write_uff58_binary};
use boresim::physics::signal::{Frf, FrfKind};
use rustfft::num_complex::Complex64;
use serde_json::Value;
use std::path::Path;

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn parsed_values(d: &Uff58) -> (Vec<f64>, Vec<f64>, Option<Vec<f64>>) {
    match &d.values {
        UffValues::Real(v) => (d.abscissa_values.clone(), v.clone(), None),
        UffValues::Complex(v) => {
            (d.abscissa_values.clone(), v.iter().map(|c| c.re).collect(), Some(v.iter().map(|c| c.im).collect()))
        }
    }
}

fn close_to_print_precision(ours: f64, written: f64) -> bool {
    (ours - written).abs() <= 5e-12 * written.abs() || (ours - written).abs() <= 1e-310
}

fn check_dir(dir: &Path) -> usize {
    let json: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("values.json")).unwrap()).unwrap();
    println!("fixtures from pyuff {} in {}", json["pyuff_version"], dir.display());
    let mut checked = 0;
    for (file, written_sets) in json["written"].as_object().unwrap() {
        let bytes = std::fs::read(dir.join(file)).unwrap();
        let sets = read_uff58(&bytes, &Limits::default()).unwrap();
        let back_sets = json["read_back"][file].as_array().unwrap();
        let written_sets = written_sets.as_array().unwrap();
        assert_eq!(sets.len(), written_sets.len(), "{file}");
        for (k, d) in sets.iter().enumerate() {
            let (x, re, im) = parsed_values(d);
            let w = &written_sets[k];
            let b = &back_sets[k];
            let (w_re, b_re) = if im.is_some() {
                (floats(&w["re"]), floats(&b["re"]))
            } else {
                (floats(&w["data"]), floats(&b["data"]))
            };
            let mut ours = re.clone();
            let mut theirs_written = w_re;
            let mut theirs_back = b_re;
            if let Some(im) = &im {
                ours.extend(im);
                theirs_written.extend(floats(&w["im"]));
                theirs_back.extend(floats(&b["im"]));
            }
            // Abscissa: pyuff rebuilds even abscissae as min + i * inc, as we do.
            assert_eq!(x.len(), floats(&b["x"]).len());
            for (a, bb) in x.iter().zip(floats(&b["x"])) {
                assert_eq!(a.to_bits(), bb.to_bits(), "{file}[{k}] x");
            }
            for (i, ((o, wv), bv)) in ours.iter().zip(&theirs_written).zip(&theirs_back).enumerate() {
                if d.binary {
                    assert_eq!(o.to_bits(), wv.to_bits(), "{file}[{k}] value {i}: binary must be bit-exact");
                } else {
                    assert_eq!(o.to_bits(), bv.to_bits(), "{file}[{k}] value {i}: differs from pyuff's reading");
                    assert!(close_to_print_precision(*o, *wv), "{file}[{k}] value {i}: {o} vs {wv}");
                }
                checked += 1;
            }
        }
        // Our writers reproduce pyuff's bytes from the parsed datasets.
        let mut rewritten = Vec::new();
        for d in &sets {
            if d.binary {
                rewritten.extend(write_uff58_binary(d).unwrap());
            } else {
                rewritten.extend(write_uff58_ascii(d).unwrap().into_bytes());
            }
        }
        if sets.iter().any(|d| d.binary) {
            // pyuff declares num_pts*8 bytes for complex 58b blocks (twice too few); our
            // writer declares the true size, so compare what the bytes mean, not the bytes.
            assert_eq!(rewritten.len(), bytes.len(), "{file}");
            let again = read_uff58(&rewritten, &Limits::default()).unwrap();
            assert_eq!(again, sets, "{file}: rewritten 58b reads differently");
            println!("  {file}: {} datasets, values identical, rewrite reads back identically", sets.len());
        } else {
            assert!(rewritten == bytes, "{file}: writer output differs from pyuff's file");
            println!("  {file}: {} datasets, values and bytes identical", sets.len());
        }
    }
    checked
}

#[test]
fn committed_pyuff_fixtures_read_back_identically() {
    let n = check_dir(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/uff")));
    println!("checked {n} values");
    assert!(n > 300);
}

#[test]
fn regenerated_pyuff_fixtures_read_back_identically() {
    match std::env::var("BORESIM_UFF_FIXTURES") {
        Ok(dir) => {
            let n = check_dir(Path::new(&dir));
            println!("checked {n} freshly generated values");
        }
        Err(_) => {
            println!("BORESIM_UFF_FIXTURES not set: run tests/uff/run.sh to regenerate with pyuff")
        }
    }
}

#[test]
fn uff_time_series_and_frf_convert_to_domain_types() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/uff"));
    let sets = read_uff58(&std::fs::read(dir.join("ts_ascii.uff")).unwrap(), &Limits::default()).unwrap();
    let boresim::formats::SampledData::Uniform(ts) = sets[1].to_sampled().unwrap() else { panic!() };
    assert!((ts.sample_rate_hz - 12_800.0).abs() < 1e-6);
    assert_eq!(ts.channels[0].quantity, boresim::physics::signal::Quantity::Acceleration);
    let sets = read_uff58(&std::fs::read(dir.join("frf_ascii.uff")).unwrap(), &Limits::default()).unwrap();
    let frf = sets[1].to_frf().unwrap();
    assert_eq!(frf.kind, FrfKind::Accelerance);
    assert_eq!(frf.frequency_hz.len(), 23);
}

#[test]
fn cutpro_frf_write_then_read_is_bit_exact() {
    let f: Vec<f64> = (1..=500).map(|k| k as f64 * 0.8125).collect();
    let values: Vec<Complex64> = f
        .iter()
        .map(|fi| {
            let r = fi / 210.0;
            Complex64::new(1.0, 0.0) / Complex64::new(3.1e6 * (1.0 - r * r), 3.1e6 * 2.0 * 0.0123 * r)
        })
        .collect();
    let frf = Frf { frequency_hz: f, values, kind: FrfKind::Receptance };
    let text = write_cutpro_frf(&frf, "boring bar tip, overhang 0.3 m").unwrap();
    let back = read_cutpro_frf(&text, &Limits::default()).unwrap();
    assert_eq!(back.frequency_hz.len(), 500);
    for (a, b) in frf.values.iter().zip(&back.values) {
        assert_eq!(a.re.to_bits(), b.re.to_bits());
        assert_eq!(a.im.to_bits(), b.im.to_bits());
    }
    assert_eq!(back, frf);
}
