//! Writers of UFF dataset 58 (ASCII, double precision) and 58b (binary, little-endian
//! doubles), reproducing pyuff's fixed-width layout so files written here are read by pyuff
//! and by the reader in `uff.rs` (checked byte for byte against pyuff's own files in
//! `tests/integration/uff_pyuff.rs`). Hand-written for the same reason as the reader.

use super::FormatError;
use super::uff::{Uff58, UffValues};

const FORMAT: &str = "uff";

/// C-style `%W.Pe`: mantissa with P decimals, exponent with sign and ≥ 2 digits, right-aligned.
pub(crate) fn c_exp(v: f64, width: usize, precision: usize) -> String {
    let s = format!("{v:.precision$e}");
    let (mant, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let (sign, digits) = match exp.strip_prefix('-') {
        Some(d) => ('-', d),
        None => ('+', exp),
    };
    format!("{:>width$}", format!("{mant}e{sign}{digits:0>2}"))
}

fn check_writable(d: &Uff58) -> Result<usize, FormatError> {
    let n = d.values.len();
    if n == 0 || d.abscissa_values.len() != n {
        return Err(FormatError::Invalid {
            format: FORMAT,
            reason: format!("{} values and {} abscissa values", n, d.abscissa_values.len()),
        });
    }
    let finite = match &d.values {
        UffValues::Real(v) => v.iter().all(|x| x.is_finite()),
        UffValues::Complex(v) => v.iter().all(|x| x.re.is_finite() && x.im.is_finite()),
    };
    if !finite || !d.abscissa_values.iter().all(|x| x.is_finite()) {
        return Err(FormatError::Invalid { format: FORMAT, reason: "values must be finite to be written".into() });
    }
    Ok(n)
}

fn header_records(d: &Uff58, ord_type: i32, n: usize, out: &mut String) {
    for id in &d.id_lines {
        let id = if id.trim().is_empty() { "NONE" } else { id.as_str() };
        out.push_str(&format!("{id:<80}\n"));
    }
    out.push_str(&format!(
        "{:5}{:10}{:5}{:10} {:>10}{:10}{:4} {:>10}{:10}{:4}\n",
        d.function_type,
        d.function_id,
        d.version_number,
        d.load_case_id,
        d.response_entity,
        d.response_node,
        d.response_direction,
        d.reference_entity,
        d.reference_node,
        d.reference_direction
    ));
    let even = i32::from(d.abscissa_even);
    out.push_str(&format!(
        "{:10}{:10}{:10}{}{}{}\n",
        ord_type,
        n,
        even,
        c_exp(if d.abscissa_even { d.abscissa_min } else { 0.0 }, 13, 5),
        c_exp(if d.abscissa_even { d.abscissa_increment } else { 0.0 }, 13, 5),
        c_exp(d.z_axis_value, 13, 5)
    ));
    for a in [&d.abscissa, &d.ordinate, &d.ordinate_denominator, &d.z_axis] {
        let label = if a.label.is_empty() { "NONE" } else { &a.label };
        let units = if a.units_label.is_empty() { "NONE" } else { &a.units_label };
        out.push_str(&format!(
            "{:10}{:5}{:5}{:5} {:<20} {:<20}\n",
            a.specific_data_type, a.length_exp, a.force_exp, a.temperature_exp, label, units
        ));
    }
}

fn flat_values(d: &Uff58) -> Vec<f64> {
    let mut out = Vec::new();
    for i in 0..d.values.len() {
        if !d.abscissa_even {
            out.push(d.abscissa_values[i]);
        }
        match &d.values {
            UffValues::Real(v) => out.push(v[i]),
            UffValues::Complex(v) => {
                out.push(v[i].re);
                out.push(v[i].im);
            }
        }
    }
    out
}

/// Writes ASCII dataset 58 in double precision (pyuff's layout). For even spacing the
/// abscissa minimum and increment are printed `%13.5e` (6 significant digits), as the format
/// defines: choose a representable increment (e.g. 1/12800 s = 7.8125e-05) to keep it exact.
pub fn write_uff58_ascii(d: &Uff58) -> Result<String, FormatError> {
    let n = check_writable(d)?;
    let complex = matches!(d.values, UffValues::Complex(_));
    let ord_type = if complex { 6 } else { 4 };
    let mut out = String::new();
    out.push_str(&format!("{:6}\n{:6}{:74}\n", -1, 58, ""));
    header_records(d, ord_type, n, &mut out);
    let vals = flat_values(d);
    let pattern: Vec<(usize, usize)> = match (complex, d.abscissa_even) {
        (_, true) => vec![(20, 11); 4],
        (false, false) => vec![(13, 5), (20, 11), (13, 5), (20, 11)],
        (true, false) => vec![(13, 5), (20, 11), (20, 11)],
    };
    for chunk in vals.chunks(pattern.len()) {
        for (v, (w, p)) in chunk.iter().zip(&pattern) {
            out.push_str(&c_exp(*v, *w, *p));
        }
        out.push('\n');
    }
    out.push_str(&format!("{:6}\n", -1));
    Ok(out)
}

/// Writes binary dataset 58b (little-endian doubles) in pyuff's layout, except that the
/// header's byte count is the true block size (pyuff writes num_pts × 8 for complex data).
pub fn write_uff58_binary(d: &Uff58) -> Result<Vec<u8>, FormatError> {
    let n = check_writable(d)?;
    let complex = matches!(d.values, UffValues::Complex(_));
    let ord_type = if complex { 6 } else { 4 };
    let vals = flat_values(d);
    let n_bytes = vals.len() * 8;
    let mut head = String::new();
    head.push_str(&format!("{:6}\n{:6}b{:6}{:6}{:12}{:12}{:6}{:6}{:12}{:12}\n", -1, 58, 1, 2, 11, n_bytes, 0, 0, 0, 0));
    header_records(d, ord_type, n, &mut head);
    let mut out = head.into_bytes();
    for v in vals {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(format!("{:6}\n", -1).as_bytes());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::Limits;
    use crate::formats::uff::read_uff58;
    use crate::physics::signal::Quantity;

    #[test]
    fn c_style_exponent() {
        assert_eq!(c_exp(7.8125e-5, 13, 5), "  7.81250e-05");
        assert_eq!(c_exp(-1.5, 20, 11), "  -1.50000000000e+00");
        assert_eq!(c_exp(0.0, 13, 5), "  0.00000e+00");
        assert_eq!(c_exp(1e-100, 13, 5), " 1.00000e-100");
    }

    #[test]
    fn ascii_and_binary_round_trip() {
        let v: Vec<f64> = (0..7).map(|i| (i as f64 * 0.7).sin() * 1e3).collect();
        let d = Uff58::time_response("accel", 0.0, 7.8125e-5, Quantity::Acceleration, v.clone());
        let text = write_uff58_ascii(&d).unwrap();
        let back = read_uff58(text.as_bytes(), &Limits::default()).unwrap();
        let UffValues::Real(r) = &back[0].values else { panic!() };
        for (a, b) in v.iter().zip(r) {
            assert!((a - b).abs() <= 5e-12 * a.abs().max(1e-300));
        }
        assert_eq!(back[0].abscissa_increment, 7.8125e-5);
        let bin = write_uff58_binary(&d).unwrap();
        let back = read_uff58(&bin, &Limits::default()).unwrap();
        assert_eq!(back[0].values, UffValues::Real(v));
        assert!(back[0].binary);
    }
}
