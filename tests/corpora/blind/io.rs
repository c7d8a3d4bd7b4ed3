//! Writing the set's files.

use std::fmt::Write as _;
use std::path::Path;

/// Exact powers of ten 1e0 … 1e22 (all representable in f64).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// The 6 significant decimal digits of |x| as an integer in [1e5, 1e6) and the decimal exponent of the first.
/// One IEEE operation with an exact power of ten, then round-half-even: correctly rounded except within an ulp
/// of a decimal tie, and the same on every IEEE machine. `None` outside 1e-16 … 1e16 (slow exact path there).
fn six_digits(x: f64) -> Option<(u32, i32)> {
    let a = x.abs();
    if !(1e-16..1e16).contains(&a) {
        return None;
    }
    // decimal exponent estimate from the binary exponent (off by at most one; corrected below)
    let b = ((a.to_bits() >> 52) & 0x7ff) as i32 - 1023;
    let mut e = (b as f64 * std::f64::consts::LOG10_2).floor() as i32;
    for _ in 0..4 {
        let k = 5 - e;
        let scaled = if k >= 0 { a * POW10[k as usize] } else { a / POW10[(-k) as usize] };
        let m = scaled.round_ties_even();
        if m >= 1e6 {
            e += 1;
        } else if m < 1e5 {
            e -= 1;
        } else {
            return Some((m as u32, e));
        }
    }
    None
}

/// Append `%.6g` of x: 6 significant digits, trailing zeros removed, C-style exponent outside 1e-4 … 1e6
/// (as C printf %.6g).
pub fn push_g6(out: &mut String, x: f64, scratch: &mut String) {
    if x == 0.0 || !x.is_finite() {
        out.push('0');
        return;
    }
    let mut digits = [0u8; 6];
    let exp = if let Some((m, e)) = six_digits(x) {
        let mut m = m;
        for d in digits.iter_mut().rev() {
            *d = b'0' + (m % 10) as u8;
            m /= 10;
        }
        e
    } else {
        scratch.clear();
        let _ = write!(scratch, "{:.5e}", x.abs());
        let (mant, exp) = scratch.split_once('e').unwrap_or((scratch.as_str(), "0"));
        for (d, c) in digits.iter_mut().zip(mant.bytes().filter(u8::is_ascii_digit)) {
            *d = c;
        }
        exp.parse().unwrap_or(0)
    };
    if x < 0.0 {
        out.push('-');
    }
    let last = digits.iter().rposition(|d| *d != b'0').unwrap_or(0);
    if (-4..6).contains(&exp) {
        if exp >= 0 {
            let e = exp as usize;
            digits[..=e].iter().for_each(|d| out.push(*d as char));
            if last > e {
                out.push('.');
                digits[e + 1..=last].iter().for_each(|d| out.push(*d as char));
            }
        } else {
            out.push_str("0.");
            (1..-exp).for_each(|_| out.push('0'));
            digits[..=last].iter().for_each(|d| out.push(*d as char));
        }
    } else {
        out.push(digits[0] as char);
        if last > 0 {
            out.push('.');
            digits[1..=last].iter().for_each(|d| out.push(*d as char));
        }
        let _ = write!(out, "e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs());
    }
}

pub fn g6(x: f64) -> String {
    let (mut s, mut t) = (String::new(), String::new());
    push_g6(&mut s, x, &mut t);
    s
}

/// CSV `time_s,force_N,accel_m_s2`; time i/fs rounded to 1 µs (half up, exact integer arithmetic) and written
/// with 6 decimals, values with 6 significant digits.
pub fn write_csv(path: &Path, fs: f64, force: &[f64], acc: &[f64]) -> Result<(), String> {
    let rate = fs.round() as u64;
    let mut s = String::with_capacity(force.len() * 32 + 32);
    let mut scratch = String::new();
    s.push_str("time_s,force_N,accel_m_s2\n");
    for (i, (f, a)) in force.iter().zip(acc).enumerate() {
        let us = (2 * 1_000_000 * i as u64 + rate) / (2 * rate);
        push_fixed6(&mut s, us);
        s.push(',');
        push_g6(&mut s, *f, &mut scratch);
        s.push(',');
        push_g6(&mut s, *a, &mut scratch);
        s.push('\n');
    }
    std::fs::write(path, s).map_err(|e| format!("{}: {e}", path.display()))
}

/// Append µs as seconds with 6 decimals.
fn push_fixed6(out: &mut String, us: u64) {
    let _ = write!(out, "{}.", us / 1_000_000);
    let mut f = us % 1_000_000;
    let mut d = [b'0'; 6];
    for c in d.iter_mut().rev() {
        *c = b'0' + (f % 10) as u8;
        f /= 10;
    }
    d.iter().for_each(|c| out.push(*c as char));
}

pub fn write_json(path: &Path, v: &serde_json::Value) -> Result<(), String> {
    let mut s = serde_json::to_string_pretty(v).map_err(|e| e.to_string())?;
    s.push('\n');
    std::fs::write(path, s).map_err(|e| format!("{}: {e}", path.display()))
}
