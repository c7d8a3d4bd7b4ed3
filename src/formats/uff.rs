//! Universal File Format dataset 58 ("function at nodal DOF"): ASCII 58 and the binary
//! variant 58b, time responses and (complex) FRFs: types and reader (writers in `uff_write.rs`). Hand-written: no
//! allowed crate reads UFF.
//!
//! A dataset is delimited by lines holding `-1` (right-aligned in 6 columns). The line after
//! the opening delimiter holds the dataset number (`    58`, or `    58b` followed by byte
//! order, float format, ASCII line count and byte count of the binary block). Then 11 fixed-
//! width records: 5 ID lines (80A1); record 6 DOF identification `2(I5,I10),2(1X,10A1,I10,I4)`;
//! record 7 data form `3I10,3E13.5` (ordinate type 2/4 real single/double, 5/6 complex
//! single/double; number of points; even spacing flag; abscissa min and increment; z value);
//! records 8–11 axis characteristics `I10,3I5,2(1X,20A1)` (specific data type: 8 displacement,
//! 11 velocity, 12 acceleration, 13 excitation force, 17 time, 18 frequency). Record 12 is the
//! data: double precision `4E20.12` (even) / `2(E13.5,E20.12)` (uneven real) /
//! `E13.5,2E20.12` (uneven complex), single precision `6E13.5`; 58b stores the same values as
//! raw IEEE numbers of the declared byte order. Fields are cut by their fixed widths (values
//! like `-1.23456e-100` fill a field completely, so whitespace splitting is not safe), and
//! Fortran `D` exponents are accepted.
//!
//! Units: dataset 58 does not carry a unit system (dataset 164 does); SI is assumed.
//! The reader is checked against files written by pyuff (`tests/data/uff/`,
//! `tests/integration/uff_pyuff.rs`). The header's byte count of 58b is not trusted (see the reader).

use rustfft::num_complex::Complex64;

use super::{FormatError, Limits, SampledData, from_time_column};
use crate::physics::signal::{Channel, Frf, FrfKind, Quantity, TimeSeries};

const FORMAT: &str = "uff";

/// Axis characteristics (records 8–11).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AxisInfo {
    pub specific_data_type: i32,
    pub length_exp: i32,
    pub force_exp: i32,
    pub temperature_exp: i32,
    pub label: String,
    pub units_label: String,
}

/// Ordinate values.
#[derive(Debug, Clone, PartialEq)]
pub enum UffValues {
    Real(Vec<f64>),
    Complex(Vec<Complex64>),
}

impl UffValues {
    pub fn len(&self) -> usize {
        match self {
            UffValues::Real(v) => v.len(),
            UffValues::Complex(v) => v.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One dataset 58.
#[derive(Debug, Clone, PartialEq)]
pub struct Uff58 {
    pub id_lines: [String; 5],
    /// 1 time response, 4 FRF, ... (record 6 field 1).
    pub function_type: i32,
    pub function_id: i64,
    pub version_number: i64,
    pub load_case_id: i64,
    pub response_entity: String,
    pub response_node: i64,
    pub response_direction: i32,
    pub reference_entity: String,
    pub reference_node: i64,
    pub reference_direction: i32,
    /// 2/4 real single/double, 5/6 complex single/double.
    pub ordinate_data_type: i32,
    pub abscissa_even: bool,
    pub abscissa_min: f64,
    pub abscissa_increment: f64,
    pub z_axis_value: f64,
    pub abscissa: AxisInfo,
    pub ordinate: AxisInfo,
    pub ordinate_denominator: AxisInfo,
    pub z_axis: AxisInfo,
    /// Abscissa per point (even spacing: `min + i · increment`).
    pub abscissa_values: Vec<f64>,
    pub values: UffValues,
    /// Read from / to be written as 58b.
    pub binary: bool,
}

impl Uff58 {
    /// A time response (function type 1) with even spacing.
    pub fn time_response(name: &str, start_s: f64, dt_s: f64, quantity: Quantity, values: Vec<f64>) -> Self {
        let n = values.len();
        Self {
            id_lines: [name.to_string(), "NONE".into(), "NONE".into(), "NONE".into(), "NONE".into()],
            function_type: 1,
            function_id: 0,
            version_number: 0,
            load_case_id: 0,
            response_entity: "NONE".into(),
            response_node: 1,
            response_direction: 3,
            reference_entity: "NONE".into(),
            reference_node: 1,
            reference_direction: 3,
            ordinate_data_type: 4,
            abscissa_even: true,
            abscissa_min: start_s,
            abscissa_increment: dt_s,
            z_axis_value: 0.0,
            abscissa: AxisInfo {
                specific_data_type: 17,
                label: "Time".into(),
                units_label: "s".into(),
                ..AxisInfo::default()
            },
            ordinate: AxisInfo {
                specific_data_type: spec_type_of(quantity),
                label: quantity.name().into(),
                units_label: quantity.si_unit().into(),
                ..AxisInfo::default()
            },
            ordinate_denominator: AxisInfo::default(),
            z_axis: AxisInfo::default(),
            abscissa_values: (0..n).map(|i| start_s + i as f64 * dt_s).collect(),
            values: UffValues::Real(values),
            binary: false,
        }
    }

    /// An FRF (function type 4) over force, complex double, uneven abscissa.
    pub fn frf(name: &str, frf: &Frf) -> Self {
        let numerator = match frf.kind {
            FrfKind::Receptance => Quantity::Displacement,
            FrfKind::Mobility => Quantity::Velocity,
            FrfKind::Accelerance => Quantity::Acceleration,
        };
        let mut d = Self::time_response(name, 0.0, 0.0, numerator, Vec::new());
        d.function_type = 4;
        d.ordinate_data_type = 6;
        d.abscissa_even = false;
        d.abscissa_min = 0.0;
        d.abscissa.specific_data_type = 18;
        d.abscissa.label = "Frequency".into();
        d.abscissa.units_label = "Hz".into();
        d.ordinate_denominator =
            AxisInfo { specific_data_type: 13, label: "force".into(), units_label: "N".into(), ..AxisInfo::default() };
        d.abscissa_values = frf.frequency_hz.clone();
        d.values = UffValues::Complex(frf.values.clone());
        d
    }

    /// Converts a time response to samples (quantity from the ordinate type, SI assumed).
    pub fn to_sampled(&self) -> Result<SampledData, FormatError> {
        let UffValues::Real(v) = &self.values else {
            return Err(uff_err(0, 0, "complex ordinate is not a time response".into()));
        };
        let quantity = quantity_of(self.ordinate.specific_data_type).ok_or_else(|| {
            uff_err(
                0,
                0,
                format!(
                    "ordinate specific data type {} is not displacement/velocity/acceleration/force",
                    self.ordinate.specific_data_type
                ),
            )
        })?;
        let ch = Channel::new(self.id_lines[0].trim(), quantity, 1.0, v.clone());
        if self.abscissa_even {
            if !crate::physics::signal::error::positive(self.abscissa_increment) {
                return Err(FormatError::BadSampleRate {
                    format: FORMAT,
                    sample_rate_hz: 1.0 / self.abscissa_increment,
                });
            }
            let ts = TimeSeries::new(1.0 / self.abscissa_increment, self.abscissa_min, vec![ch])
                .map_err(|source| FormatError::Signal { format: FORMAT, source })?;
            Ok(SampledData::Uniform(ts))
        } else {
            from_time_column(FORMAT, self.abscissa_values.clone(), vec![ch], |i| i)
        }
    }

    /// Converts an FRF dataset (complex, over force) to an [`Frf`].
    pub fn to_frf(&self) -> Result<Frf, FormatError> {
        let UffValues::Complex(v) = &self.values else {
            return Err(uff_err(0, 0, "real ordinate is not an FRF".into()));
        };
        let kind = match quantity_of(self.ordinate.specific_data_type) {
            Some(Quantity::Displacement) => FrfKind::Receptance,
            Some(Quantity::Velocity) => FrfKind::Mobility,
            Some(Quantity::Acceleration) => FrfKind::Accelerance,
            _ => {
                return Err(uff_err(
                    0,
                    0,
                    format!(
                        "FRF numerator specific data type {} is not displacement/velocity/acceleration",
                        self.ordinate.specific_data_type
                    ),
                ));
            }
        };
        let frf = Frf { frequency_hz: self.abscissa_values.clone(), values: v.clone(), kind };
        frf.validate().map_err(|source| FormatError::Signal { format: FORMAT, source })?;
        Ok(frf)
    }
}

fn spec_type_of(q: Quantity) -> i32 {
    match q {
        Quantity::Displacement => 8,
        Quantity::Velocity => 11,
        Quantity::Acceleration => 12,
        Quantity::Force => 13,
    }
}

fn quantity_of(t: i32) -> Option<Quantity> {
    match t {
        8 => Some(Quantity::Displacement),
        11 => Some(Quantity::Velocity),
        12 => Some(Quantity::Acceleration),
        9 | 13 => Some(Quantity::Force),
        _ => None,
    }
}

fn uff_err(index: usize, line: usize, reason: String) -> FormatError {
    FormatError::Uff { index, line, reason }
}

/// Byte cursor yielding lines (without `\r\n`) and raw blocks, tracking line numbers.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Cursor<'a> {
    fn next_line(&mut self) -> Option<&'a [u8]> {
        if self.pos >= self.bytes.len() {
            return None;
        }
        let rest = &self.bytes[self.pos..];
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        self.pos += (end + 1).min(rest.len());
        self.line += 1;
        let mut l = &rest[..end];
        if l.last() == Some(&b'\r') {
            l = &l[..l.len() - 1];
        }
        Some(l)
    }
}

fn text(l: &[u8]) -> String {
    String::from_utf8_lossy(l).into_owned()
}

/// Cuts `line` into fields of the given widths (short lines give empty trailing fields).
fn cut(line: &str, widths: &[usize]) -> Vec<String> {
    let chars: Vec<char> = line.chars().collect();
    let mut out = Vec::with_capacity(widths.len());
    let mut p = 0;
    for &w in widths {
        let end = (p + w).min(chars.len());
        out.push(chars[p.min(chars.len())..end].iter().collect::<String>());
        p += w;
    }
    out
}

fn int_field(s: &str, idx: usize, line: usize, what: &str) -> Result<i64, FormatError> {
    let t = s.trim();
    if t.is_empty() {
        return Ok(0);
    }
    t.parse().map_err(|_| uff_err(idx, line, format!("{what}: '{t}' is not an integer")))
}

fn float_field(s: &str, idx: usize, line: usize, what: &str) -> Result<f64, FormatError> {
    let t = s.trim().replace(['D', 'd'], "e");
    if t.is_empty() {
        return Ok(0.0);
    }
    let v: f64 = t.parse().map_err(|_| uff_err(idx, line, format!("{what}: '{}' is not a number", s.trim())))?;
    if !v.is_finite() {
        return Err(uff_err(idx, line, format!("{what}: value is NaN or infinite")));
    }
    Ok(v)
}

fn axis(line: &str, idx: usize, ln: usize) -> Result<AxisInfo, FormatError> {
    let f = cut(line, &[10, 5, 5, 5, 21, 21]);
    Ok(AxisInfo {
        specific_data_type: int_field(&f[0], idx, ln, "specific data type")? as i32,
        length_exp: int_field(&f[1], idx, ln, "length exponent")? as i32,
        force_exp: int_field(&f[2], idx, ln, "force exponent")? as i32,
        temperature_exp: int_field(&f[3], idx, ln, "temperature exponent")? as i32,
        label: f[4].trim().to_string(),
        units_label: f[5].trim().to_string(),
    })
}

fn is_delimiter(l: &[u8]) -> bool {
    text(l).trim() == "-1"
}

/// Reads every dataset 58/58b of a universal file; other datasets are skipped, and a file
/// with none is an error listing the dataset numbers it holds.
pub fn read_uff58(bytes: &[u8], limits: &Limits) -> Result<Vec<Uff58>, FormatError> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(FormatError::Empty { format: FORMAT });
    }
    let mut c = Cursor { bytes, pos: 0, line: 0 };
    let mut out = Vec::new();
    let mut others = Vec::new();
    while let Some(l) = c.next_line() {
        if text(l).trim().is_empty() {
            continue;
        }
        if !is_delimiter(l) {
            return Err(FormatError::Invalid {
                format: FORMAT,
                reason: format!("line {}: expected the dataset delimiter '-1', found '{}'", c.line, text(l).trim()),
            });
        }
        let Some(num_line) = c.next_line() else { break };
        let num_text = text(num_line);
        let head: String = num_text.chars().take(6).collect();
        let binary = num_text.chars().nth(6).is_some_and(|ch| ch == 'b' || ch == 'B');
        let number: i64 = head.trim().trim_end_matches(['b', 'B']).parse().map_err(|_| FormatError::Invalid {
            format: FORMAT,
            reason: format!("line {}: '{}' is not a dataset number", c.line, num_text.trim()),
        })?;
        if number != 58 {
            others.push(number.to_string());
            // Skip to the closing delimiter.
            while let Some(l) = c.next_line() {
                if is_delimiter(l) {
                    break;
                }
            }
            continue;
        }
        let index = out.len();
        let header_line = c.line;
        let (byte_order_big, n_bytes) = if binary {
            let f = cut(&num_text, &[6, 1, 6, 6, 12, 12, 6, 6, 12, 12]);
            let bo = int_field(&f[2], index, header_line, "byte ordering")?;
            let nb = int_field(&f[5], index, header_line, "number of bytes")?;
            (bo == 2, nb.max(0) as u64)
        } else {
            (false, 0)
        };
        let mut rec = Vec::with_capacity(11);
        for k in 0..11 {
            let l = c
                .next_line()
                .ok_or_else(|| uff_err(index, c.line, format!("file ends inside header record {}", k + 1)))?;
            if is_delimiter(l) {
                return Err(uff_err(index, c.line, format!("dataset closed after {k} of 11 header records")));
            }
            rec.push(text(l));
        }
        let ln = header_line;
        let r6 = cut(&rec[5], &[5, 10, 5, 10, 11, 10, 4, 11, 10, 4]);
        let r7 = cut(&rec[6], &[10, 10, 10, 13, 13, 13]);
        let ord_type = int_field(&r7[0], index, ln + 7, "ordinate data type")? as i32;
        let num_pts = int_field(&r7[1], index, ln + 7, "number of points")?;
        let even = int_field(&r7[2], index, ln + 7, "abscissa spacing")? == 1;
        if !matches!(ord_type, 2 | 4 | 5 | 6) {
            return Err(uff_err(index, ln + 7, format!("ordinate data type {ord_type} (expected 2, 4, 5 or 6)")));
        }
        if num_pts <= 0 {
            return Err(uff_err(index, ln + 7, format!("number of points {num_pts} must be > 0")));
        }
        limits.check(FORMAT, "dataset 58", num_pts as u64)?;
        let n = num_pts as usize;
        let complex = ord_type >= 5;
        let double = ord_type == 4 || ord_type == 6;
        let per_point = if complex { 2 } else { 1 } + usize::from(!even);
        let expected = n * per_point;
        let mut raw: Vec<f64> = Vec::with_capacity(expected);
        if binary {
            let size = if double { 8 } else { 4 };
            // The block size follows from the point count and type. The header's byte count
            // is not trusted: pyuff (2.5) writes num_pts × 8 even for complex data, whose block
            // is twice that, and readers in the wild ignore the field too.
            let need = (expected * size) as u64;
            let _declared = n_bytes;
            let have = (bytes.len() - c.pos.min(bytes.len())) as u64;
            if have < need {
                return Err(FormatError::Truncated {
                    format: FORMAT,
                    what: format!("58b dataset #{index} binary block"),
                    expected: need,
                    found: have,
                });
            }
            let block = &bytes[c.pos..c.pos + need as usize];
            c.pos += need as usize;
            for ch in block.chunks_exact(size) {
                let v = match (double, byte_order_big) {
                    (true, false) => f64::from_le_bytes(ch.try_into().unwrap_or([0; 8])),
                    (true, true) => f64::from_be_bytes(ch.try_into().unwrap_or([0; 8])),
                    (false, false) => f64::from(f32::from_le_bytes(ch.try_into().unwrap_or([0; 4]))),
                    (false, true) => f64::from(f32::from_be_bytes(ch.try_into().unwrap_or([0; 4]))),
                };
                raw.push(v);
            }
            // The closing delimiter follows the block (possibly after a newline).
            loop {
                let Some(l) = c.next_line() else {
                    return Err(uff_err(index, c.line, "missing closing '-1' after the binary block".into()));
                };
                if is_delimiter(l) {
                    break;
                }
                if !text(l).trim().is_empty() {
                    return Err(uff_err(
                        index,
                        c.line,
                        format!("unexpected '{}' after the binary block", text(l).trim()),
                    ));
                }
            }
        } else {
            loop {
                let Some(l) = c.next_line() else {
                    return Err(uff_err(index, c.line, "file ends before the closing '-1'".into()));
                };
                if is_delimiter(l) {
                    break;
                }
                let t = text(l);
                if t.trim().is_empty() {
                    continue;
                }
                let widths: Vec<usize> = match (double, complex, even) {
                    (false, _, _) => vec![13; 6],
                    (true, _, true) => vec![20; 4],
                    (true, false, false) => vec![13, 20, 13, 20],
                    (true, true, false) => vec![13, 20, 20],
                };
                for f in cut(&t, &widths) {
                    if f.trim().is_empty() {
                        continue;
                    }
                    raw.push(float_field(&f, index, c.line, "data value")?);
                }
            }
        }
        if raw.len() < expected {
            return Err(uff_err(
                index,
                c.line,
                format!("{} data values, {expected} expected for {n} points", raw.len()),
            ));
        }
        raw.truncate(expected);
        if let Some(i) = raw.iter().position(|v| !v.is_finite()) {
            return Err(uff_err(index, c.line, format!("data value {i} is NaN or infinite")));
        }
        let abscissa_min = float_field(&r7[3], index, ln + 7, "abscissa minimum")?;
        let abscissa_increment = float_field(&r7[4], index, ln + 7, "abscissa increment")?;
        let (abscissa_values, values) = if even {
            let x = (0..n).map(|i| abscissa_min + i as f64 * abscissa_increment).collect();
            let v = if complex {
                UffValues::Complex(raw.chunks_exact(2).map(|p| Complex64::new(p[0], p[1])).collect())
            } else {
                UffValues::Real(raw)
            };
            (x, v)
        } else if complex {
            (
                raw.chunks_exact(3).map(|p| p[0]).collect(),
                UffValues::Complex(raw.chunks_exact(3).map(|p| Complex64::new(p[1], p[2])).collect()),
            )
        } else {
            (raw.chunks_exact(2).map(|p| p[0]).collect(), UffValues::Real(raw.chunks_exact(2).map(|p| p[1]).collect()))
        };
        out.push(Uff58 {
            id_lines: [
                rec[0].trim_end().to_string(),
                rec[1].trim_end().to_string(),
                rec[2].trim_end().to_string(),
                rec[3].trim_end().to_string(),
                rec[4].trim_end().to_string(),
            ],
            function_type: int_field(&r6[0], index, ln + 6, "function type")? as i32,
            function_id: int_field(&r6[1], index, ln + 6, "function id")?,
            version_number: int_field(&r6[2], index, ln + 6, "version number")?,
            load_case_id: int_field(&r6[3], index, ln + 6, "load case")?,
            response_entity: r6[4].trim().to_string(),
            response_node: int_field(&r6[5], index, ln + 6, "response node")?,
            response_direction: int_field(&r6[6], index, ln + 6, "response direction")? as i32,
            reference_entity: r6[7].trim().to_string(),
            reference_node: int_field(&r6[8], index, ln + 6, "reference node")?,
            reference_direction: int_field(&r6[9], index, ln + 6, "reference direction")? as i32,
            ordinate_data_type: ord_type,
            abscissa_even: even,
            abscissa_min,
            abscissa_increment,
            z_axis_value: float_field(&r7[5], index, ln + 7, "z axis value")?,
            abscissa: axis(&rec[7], index, ln + 8)?,
            ordinate: axis(&rec[8], index, ln + 9)?,
            ordinate_denominator: axis(&rec[9], index, ln + 10)?,
            z_axis: axis(&rec[10], index, ln + 11)?,
            abscissa_values,
            values,
            binary,
        });
    }
    if out.is_empty() {
        return Err(FormatError::UffNo58 { found: if others.is_empty() { "none".into() } else { others.join(", ") } });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrong_dataset_number() {
        let text = "    -1\n    55\nsome\n    -1\n";
        let e = read_uff58(text.as_bytes(), &Limits::default()).unwrap_err();
        assert!(e.to_string().contains("no dataset 58") && e.to_string().contains("55"), "{e}");
    }
}
