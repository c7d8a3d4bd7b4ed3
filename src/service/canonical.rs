//! Canonical form of a job document and its SHA-256: the de-duplication key and the stored input.
//!
//! The document is parsed into [`JobDocument`] and re-serialised, so formatting, key order, `7860` vs `7860.0`
//! and omitted defaults that serialise the same way do not matter; object keys are then written sorted
//! (explicitly, whatever `serde_json`'s map order features are), with no whitespace.

use serde_json::Value;
use sha2::{Digest, Sha256};

use crate::documents::JobDocument;

/// The canonical JSON text of a job document.
pub fn canonical_json(doc: &JobDocument) -> Result<String, serde_json::Error> {
    let value = serde_json::to_value(doc)?;
    let mut out = String::with_capacity(512);
    write_sorted(&value, &mut out)?;
    Ok(out)
}

/// Hex SHA-256 of a string.
pub fn sha256_hex(text: &str) -> String {
    sha256_hex_bytes(text.as_bytes())
}

/// Hex SHA-256 of bytes (upload ids).
pub fn sha256_hex_bytes(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

fn write_sorted(v: &Value, out: &mut String) -> Result<(), serde_json::Error> {
    match v {
        Value::Object(map) => {
            let mut entries: Vec<(&String, &Value)> = map.iter().collect();
            entries.sort_by(|a, b| a.0.cmp(b.0));
            out.push('{');
            for (i, (k, v)) in entries.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&serde_json::to_string(k)?);
                out.push(':');
                write_sorted(v, out)?;
            }
            out.push('}');
        }
        Value::Array(items) => {
            out.push('[');
            for (i, v) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_sorted(v, out)?;
            }
            out.push(']');
        }
        scalar => out.push_str(&serde_json::to_string(scalar)?),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc(text: &str) -> JobDocument {
        serde_json::from_str(text).unwrap()
    }

    #[test]
    fn key_order_whitespace_and_number_spelling_do_not_change_the_hash() {
        let a = doc(r#"{"kind":"modal","modes":2,"bar":{"overhang_m":0.112,"diameter_m":0.016,
            "density_kg_m3":7860,"youngs_modulus_pa":2e11,"poisson_ratio":0.33},
            "clamp":{"length_m":0.105,"winkler_modulus_n_m2":4.25e10}}"#);
        let b = doc(r#"{ "clamp": {"winkler_modulus_n_m2": 42500000000.0, "length_m": 0.105},
            "bar": {"poisson_ratio": 0.33, "youngs_modulus_pa": 200000000000, "density_kg_m3": 7860.0,
            "diameter_m": 0.016, "overhang_m": 0.112}, "modes": 2, "kind": "modal" }"#);
        let (ca, cb) = (canonical_json(&a).unwrap(), canonical_json(&b).unwrap());
        assert_eq!(ca, cb);
        assert_eq!(sha256_hex(&ca), sha256_hex(&cb));
        assert!(ca.starts_with(r#"{"bar":{"density_kg_m3":7860.0,"#), "{ca}");
        // the canonical text is itself a valid document of the same job
        assert_eq!(doc(&ca), a);
    }

    #[test]
    fn a_different_value_changes_the_hash() {
        let a = canonical_json(&doc(r#"{"kind":"modal","modes":2,"bar":{"overhang_m":0.112,"diameter_m":0.016,
            "density_kg_m3":7860,"youngs_modulus_pa":2e11,"poisson_ratio":0.33},
            "clamp":{"length_m":0.105,"winkler_modulus_n_m2":4.25e10}}"#))
        .unwrap();
        let b = a.replace("\"modes\":2", "\"modes\":3");
        assert_ne!(sha256_hex(&a), sha256_hex(&b));
        assert_eq!(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }
}
