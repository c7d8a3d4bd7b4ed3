//! Tidy checks on the source tree itself (issue 12): the physics layer imports nothing above it, and no module
//! import circle exists in `src/` (the six that existed when the check was written were removed by moving the
//! shared piece of each into a module below both ends).
//!
//! Written by hand (a few dozen lines of path scanning) because `cargo modules` is not installable offline here.
//! The graph is file-level: module A depends on module B when A's code names `crate::…` or `super::…` paths that
//! resolve to B (the longest module prefix of the path). A module naming its own ancestors is not an edge (a child
//! using its parent's interface is the layering, not a circle); `mod x;` declarations are not imports.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What `src/physics/` may not name.
const FORBIDDEN_IN_PHYSICS: &[&str] =
    &["crate::service", "crate::jobs", "crate::formats", "serde::", "serde_json", "tokio", "sqlx", "axum"];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("read src dir").flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// `src/a/b.rs` → `a::b`, `src/a/mod.rs` → `a`, `src/lib.rs` → `` (the crate root).
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).expect("under src");
    let mut parts: Vec<String> = rel.iter().map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string()).collect();
    if parts.last().is_some_and(|l| l == "mod" || l == "lib") {
        parts.pop();
    }
    parts.join("::")
}

/// The code of a file without comments and string literals (so that docs naming paths are not imports).
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && i + 1 < b.len() && b[i + 1] == b'/' {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i] == b'/' && i + 1 < b.len() && b[i + 1] == b'*' {
            i += 2;
            while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                i += 1;
            }
            i += 2;
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                if b[i] == b'\\' {
                    i += 1;
                }
                i += 1;
            }
            i += 1;
            out.push_str("\"\"");
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

/// Every `crate::…` / `super::…` path in `code`, resolved against module `me` (`is_dir_module`: the file is a
/// `mod.rs`/`lib.rs`, whose `super` is its parent).
fn paths(code: &str, me: &str) -> Vec<String> {
    let mut out = Vec::new();
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    let chars: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let starts = |w: &str| chars[i..].iter().take(w.len()).copied().eq(w.chars());
        let boundary = i == 0 || !ident(chars[i - 1]) && chars[i - 1] != ':';
        let (root, skip) = if boundary && starts("crate::") {
            (Vec::new(), 7)
        } else if boundary && starts("super::") {
            let mut base: Vec<&str> = if me.is_empty() { Vec::new() } else { me.split("::").collect() };
            let mut k = i;
            while chars[k..].iter().take(7).copied().eq("super::".chars()) {
                base.pop();
                k += 7;
            }
            (base.into_iter().map(str::to_string).collect(), k - i)
        } else {
            i += 1;
            continue;
        };
        let mut j = i + skip;
        let mut segs = root;
        loop {
            let s = j;
            while j < chars.len() && ident(chars[j]) {
                j += 1;
            }
            if j == s {
                break;
            }
            segs.push(chars[s..j].iter().collect());
            if chars[j..].iter().take(3).copied().eq("::{".chars()) {
                break;
            }
            if chars[j..].iter().take(2).copied().eq("::".chars()) {
                j += 2;
            } else {
                break;
            }
        }
        if chars[j..].iter().take(3).copied().eq("::{".chars()) {
            // a braced group: every item extends the path
            let open = j + 2;
            let mut depth = 0;
            let mut close = open;
            for (k, &c) in chars.iter().enumerate().skip(open) {
                depth += match c {
                    '{' => 1,
                    '}' => -1,
                    _ => 0,
                };
                if depth == 0 {
                    close = k;
                    break;
                }
            }
            let inner: String = chars[open + 1..close].iter().collect();
            let mut depth = 0;
            let mut item = String::new();
            let mut items = Vec::new();
            for c in inner.chars() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        items.push(std::mem::take(&mut item));
                        continue;
                    }
                    _ => {}
                }
                item.push(c);
            }
            items.push(item);
            let base = segs.join("::");
            for it in items {
                let it = it.trim();
                if it.is_empty() || it == "self" {
                    out.push(base.clone());
                    continue;
                }
                // the item's own path (and its groups) resolved from the base
                for sub in paths(&format!("crate::{base}::{it}"), "") {
                    out.push(sub);
                }
            }
            i = close + 1;
            continue;
        }
        out.push(segs.join("::"));
        i = j.max(i + 1);
    }
    out
}

fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.retain(|f| f.file_name().is_some_and(|n| n != "main.rs"));
    let modules: BTreeMap<String, PathBuf> = files.iter().map(|f| (module_of(&src, f), f.clone())).collect();
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (me, file) in &modules {
        let code = code_only(&std::fs::read_to_string(file).expect("read source"));
        let edges = g.entry(me.clone()).or_default();
        for p in paths(&code, me) {
            // the longest module prefix of the path
            let segs: Vec<&str> = p.split("::").collect();
            let target = (0..=segs.len()).rev().map(|n| segs[..n].join("::")).find(|m| modules.contains_key(m));
            let Some(t) = target else { continue };
            let ancestor = t.is_empty() || me == &t || me.starts_with(&format!("{t}::"));
            if !ancestor {
                edges.insert(t);
            }
        }
    }
    g
}

/// Strongly connected components with more than one member (Tarjan), each sorted.
fn circles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct T<'a> {
        g: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        next: usize,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        t.index.insert(v, t.next);
        t.low.insert(v, t.next);
        t.next += 1;
        t.stack.push(v);
        t.on.insert(v);
        let g = t.g;
        for w in g.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !t.index.contains_key(w) {
                visit(t, w);
                let lw = t.low[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if t.on.contains(w) {
                let iw = t.index[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v.as_str());
        }
    }
    t.out.sort();
    t.out
}

#[test]
fn physics_imports_nothing_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join("physics");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut bad = Vec::new();
    for f in files {
        let code = code_only(&std::fs::read_to_string(&f).unwrap());
        for w in FORBIDDEN_IN_PHYSICS {
            if code.contains(w) {
                bad.push(format!("{}: names {w}", f.display()));
            }
        }
    }
    assert!(bad.is_empty(), "the physics layer reaches up:\n{}", bad.join("\n"));
}

/// The layers of the library, lowest first: a module may name its own layer and the ones before it, never one after.
const LAYERS: &[&str] = &["physics", "formats", "jobs", "documents", "render", "service"];

#[test]
fn no_layer_names_one_above_it() {
    let layer = |m: &str| LAYERS.iter().position(|l| m == *l || m.starts_with(&format!("{l}::")));
    let mut bad = Vec::new();
    for (from, tos) in graph() {
        let Some(lf) = layer(&from) else { continue };
        for to in tos {
            if let Some(lt) = layer(&to)
                && lt > lf
            {
                bad.push(format!("{from} names {to} ({} is above {})", LAYERS[lt], LAYERS[lf]));
            }
        }
    }
    assert!(bad.is_empty(), "a layer reaches up (order: {LAYERS:?}):\n{}", bad.join("\n"));
}

#[test]
fn no_import_circles() {
    let found = circles(&graph());
    assert!(found.is_empty(), "module import circles in src/ (each as its member modules):\n{found:#?}");
}

#[test]
fn the_scanner_resolves_paths() {
    let code = code_only("use super::x::Y; // crate::service::z\nlet s = \"crate::jobs\"; crate::a::b::c();");
    assert_eq!(paths(&code, "p::q::r"), vec!["p::q::x::Y".to_string(), "a::b::c".to_string()]);
    let code = "use crate::physics::{beam::{X, roots}, signal::Y, self};";
    assert_eq!(
        paths(code, ""),
        ["physics::beam::X", "physics::beam::roots", "physics::signal::Y", "physics"].map(String::from).to_vec()
    );
    let mut g = BTreeMap::new();
    g.insert("a".to_string(), BTreeSet::from(["b".to_string()]));
    g.insert("b".to_string(), BTreeSet::from(["a".to_string(), "c".to_string()]));
    g.insert("c".to_string(), BTreeSet::new());
    assert_eq!(circles(&g), vec![vec!["a".to_string(), "b".to_string()]]);
}
