//! Where in a document a serde shape error is, when serde itself cannot say.
//!
//! Job documents are internally tagged by `kind`; serde buffers such a document before picking the variant, so
//! errors inside it ("unknown field `x`", "invalid type: string \"a\", expected f64", "missing field `modes`")
//! carry no path. [`locate`] finds the JSON pointer from the message and the document: the unique object with
//! the unknown key, the unique value shown as unexpected, or the unique object that lacks a field which the
//! OpenAPI schema of some document type requires and whose other keys fit that type. When the answer is not
//! unique, it gives up (the error then points at the whole document) rather than guess.

use std::sync::OnceLock;

use serde_json::Value;
use utoipa::{PartialSchema, ToSchema};

use crate::documents::JobDocument;
use crate::documents::api::ModalRequestDoc;
use crate::documents::stability::SafeDepthRequestDoc;

/// The pointer of the field a serde data error (`reason`) is about, if it can be found unambiguously.
pub fn locate(doc: &Value, reason: &str) -> Option<String> {
    if let Some(field) = between(reason, "unknown field `", "`") {
        return unique(nodes(doc).filter(|(_, v)| v.as_object().is_some_and(|o| o.contains_key(field))))
            .map(|p| format!("{p}/{}", escape(field)));
    }
    if let Some(field) = between(reason, "missing field `", "`") {
        if field == "kind" && doc.get("kind").is_none() {
            return Some("/kind".into()); // the tag of every job document
        }
        let schemas = object_schemas();
        let fits = |o: &serde_json::Map<String, Value>| {
            schemas.iter().any(|(required, props)| {
                required.iter().any(|r| r == field) && o.keys().all(|k| props.iter().any(|p| p == k))
            })
        };
        return unique(nodes(doc).filter(|(_, v)| v.as_object().is_some_and(|o| !o.contains_key(field) && fits(o))))
            .map(|p| format!("{p}/{}", escape(field)));
    }
    if let Some(variant) = between(reason, "unknown variant `", "`") {
        return unique(nodes(doc).filter(|(_, v)| v.as_str() == Some(variant)));
    }
    let unexpected = reason.strip_prefix("invalid type: ").or_else(|| reason.strip_prefix("invalid value: "))?;
    let unexpected = unexpected.split(", expected").next()?;
    let matches: Box<dyn Fn(&Value) -> bool> = if let Some(s) = between(unexpected, "string \"", "\"") {
        let s = s.to_owned();
        Box::new(move |v| v.as_str() == Some(s.as_str()))
    } else if let Some(n) = between(unexpected, "integer `", "`").and_then(|n| n.parse::<f64>().ok()) {
        Box::new(move |v| v.as_f64() == Some(n) && (v.is_i64() || v.is_u64()))
    } else if let Some(x) = between(unexpected, "floating point `", "`").and_then(|n| n.parse::<f64>().ok()) {
        Box::new(move |v| v.is_f64() && v.as_f64() == Some(x))
    } else if let Some(b) = between(unexpected, "boolean `", "`") {
        let b = b == "true";
        Box::new(move |v| v.as_bool() == Some(b))
    } else {
        match unexpected {
            "null" => Box::new(Value::is_null),
            "map" => Box::new(Value::is_object),
            "sequence" => Box::new(Value::is_array),
            _ => return None,
        }
    };
    unique(nodes(doc).filter(|(p, v)| !p.is_empty() && matches(v)))
}

fn between<'a>(s: &'a str, start: &str, end: &str) -> Option<&'a str> {
    let i = s.find(start)? + start.len();
    let j = s[i..].find(end)? + i;
    Some(&s[i..j])
}

fn escape(key: &str) -> String {
    key.replace('~', "~0").replace('/', "~1")
}

fn unique(mut it: impl Iterator<Item = (String, Value)>) -> Option<String> {
    let (first, _) = it.next()?;
    if it.next().is_some() { None } else { Some(first) }
}

/// Every node of the document with its pointer (depth first).
fn nodes(doc: &Value) -> impl Iterator<Item = (String, Value)> {
    let mut out = Vec::new();
    let mut stack = vec![(String::new(), doc)];
    while let Some((p, v)) = stack.pop() {
        match v {
            Value::Object(o) => {
                for (k, c) in o {
                    stack.push((format!("{p}/{}", escape(k)), c));
                }
            }
            Value::Array(a) => {
                for (i, c) in a.iter().enumerate() {
                    stack.push((format!("{p}/{i}"), c));
                }
            }
            _ => {}
        }
        out.push((p, v.clone()));
    }
    out.into_iter()
}

/// (required, properties) of every object schema of the request bodies, plus the `kind` tag.
fn object_schemas() -> &'static Vec<(Vec<String>, Vec<String>)> {
    static SCHEMAS: OnceLock<Vec<(Vec<String>, Vec<String>)>> = OnceLock::new();
    SCHEMAS.get_or_init(|| {
        // the request bodies read through `extract::parse_json`, with every schema they reference (utoipa collects
        // them recursively): the same schemas the OpenAPI document lists, without depending on the document (which
        // is assembled from the routes that use this)
        let mut schemas = vec![JobDocument::schema(), ModalRequestDoc::schema(), SafeDepthRequestDoc::schema()];
        let mut named = Vec::new();
        JobDocument::schemas(&mut named);
        ModalRequestDoc::schemas(&mut named);
        SafeDepthRequestDoc::schemas(&mut named);
        schemas.extend(named.into_iter().map(|(_, s)| s));
        let mut out = Vec::new();
        for s in schemas {
            collect(&serde_json::to_value(s).unwrap_or(Value::Null), &mut out);
        }
        out
    })
}

fn collect(s: &Value, out: &mut Vec<(Vec<String>, Vec<String>)>) {
    let strings = |v: Option<&Value>| -> Vec<String> {
        match v {
            Some(Value::Array(a)) => a.iter().filter_map(|x| x.as_str().map(str::to_owned)).collect(),
            Some(Value::Object(o)) => o.keys().cloned().collect(),
            _ => vec![],
        }
    };
    if s.get("properties").is_some() {
        let mut props = strings(s.get("properties"));
        props.push("kind".into());
        out.push((strings(s.get("required")), props));
    }
    for key in ["oneOf", "allOf", "anyOf"] {
        if let Some(Value::Array(items)) = s.get(key) {
            for i in items {
                collect(i, out);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn finds_the_field_of_shape_errors() {
        let doc = json!({"kind": "modal", "modes": "a", "bar": {"overhang_m": 0.1, "x": 1, "diameter_m": true},
            "clamp": {"segments": [{"length_m": 0.1, "winkler_modulus_n_m2": "k"}]}});
        assert_eq!(locate(&doc, "unknown field `x`, expected one of …").as_deref(), Some("/bar/x"));
        assert_eq!(locate(&doc, "invalid type: string \"a\", expected usize").as_deref(), Some("/modes"));
        assert_eq!(
            locate(&doc, "invalid type: string \"k\", expected f64").as_deref(),
            Some("/clamp/segments/0/winkler_modulus_n_m2")
        );
        assert_eq!(locate(&doc, "invalid type: boolean `true`, expected f64").as_deref(), Some("/bar/diameter_m"));
        assert_eq!(
            locate(&json!({"kind": "nope"}), "unknown variant `nope`, expected `modal`").as_deref(),
            Some("/kind")
        );
        assert_eq!(locate(&json!({"modes": 2}), "missing field `kind`").as_deref(), Some("/kind"));
        let no_modes = json!({"kind": "modal", "bar": {"overhang_m": 0.1}, "clamp": {"length_m": 0.1}});
        assert_eq!(locate(&no_modes, "missing field `modes`").as_deref(), Some("/modes"));
        let no_d = json!({"kind": "modal", "modes": 1, "bar": {"overhang_m": 0.1}, "clamp": {"length_m": 0.1}});
        assert_eq!(locate(&no_d, "missing field `diameter_m`").as_deref(), Some("/bar/diameter_m"));
        // ambiguous: two equal values
        assert_eq!(locate(&json!({"a": "z", "b": "z"}), "invalid type: string \"z\", expected f64"), None);
    }
}
