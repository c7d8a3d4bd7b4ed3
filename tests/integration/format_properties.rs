//! Property tests of the writers/readers: whatever finite values go in come back out
//! (bit-exact for `.frf`, `.npy` and 58b; to the printed 12 digits for ASCII UFF 58).

use boresim::formats::Limits;
use boresim::formats::cutpro_frf::{read_cutpro_frf, write_cutpro_frf};
use boresim::formats::npy::{parse_npy, write_npy_f64};
use boresim::formats::uff::{Uff58, UffValues, read_uff58};
use boresim::formats::uff_write::{write_uff58_ascii, write_uff58_binary};
use boresim::physics::signal::{Frf, FrfKind, Quantity};
use proptest::prelude::*;
use rustfft::num_complex::Complex64;

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![-1e12f64..1e12, -1e-3f64..1e-3, Just(0.0)]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn frf_round_trip(vals in prop::collection::vec((finite(), finite()), 1..60)) {
        let frf = Frf {
            frequency_hz: (0..vals.len()).map(|k| 1.0 + k as f64 * 0.37).collect(),
            values: vals.iter().map(|(a, b)| Complex64::new(*a, *b)).collect(),
            kind: FrfKind::Receptance,
        };
        let back = read_cutpro_frf(&write_cutpro_frf(&frf, "p").unwrap(), &Limits::default()).unwrap();
        prop_assert_eq!(back, frf);
    }

    #[test]
    fn npy_round_trip(vals in prop::collection::vec(finite(), 2..200)) {
        let n = vals.len() / 2;
        let data = &vals[..2 * n];
        let a = parse_npy(&write_npy_f64(&[2, n], data).unwrap(), &Limits::default()).unwrap();
        prop_assert_eq!(a.shape, vec![2, n]);
        prop_assert_eq!(&a.data[..], data);
    }

    #[test]
    fn uff_round_trip(vals in prop::collection::vec(finite(), 1..50)) {
        let d = Uff58::time_response("p", 0.0, 7.8125e-5, Quantity::Acceleration, vals.clone());
        let back = read_uff58(write_uff58_ascii(&d).unwrap().as_bytes(), &Limits::default()).unwrap();
        let UffValues::Real(r) = &back[0].values else { panic!() };
        for (a, b) in vals.iter().zip(r) {
            prop_assert!((a - b).abs() <= 5e-12 * a.abs());
        }
        let back = read_uff58(&write_uff58_binary(&d).unwrap(), &Limits::default()).unwrap();
        prop_assert_eq!(&back[0].values, &UffValues::Real(vals));
    }
}
