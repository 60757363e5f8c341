//! The one-way rule of `src/lib.rs`, checked on the source: every module's
//! paths into the crate (`use` trees and inline `crate::`, `super::`,
//! `self::` and child-module paths, tests included) are drawn as a graph of
//! file modules, and
//!
//! * a top-level module names only modules of a lower layer ([`LAYERS`],
//!   the order of `src/lib.rs`);
//! * within every folder, its files (and sub-folders) import one another
//!   without a circle, directly or through others; a folder's `mod.rs` is
//!   its shared vocabulary, which its children may use and which may use
//!   them, so edges to and from it are not part of its children's graph;
//! * no command imports another command.
//!
//! The checker is tested on small hand-written trees with and without a
//! circle, so a graph that stopped seeing imports would fail here too.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The layers of `src/lib.rs`, lowest first; a module may import modules of
/// lower layers only. Modules in one row are peers that must not import
/// each other.
const LAYERS: &[&[&str]] = &[
    &["noise", "trigger"],
    &["stats", "tracers"],
    &["scene"],
    &["dynamics"],
    &["cycling"],
    &["io"],
    &["observe"],
    &["simulation"],
    &["runner"],
    &["commands"],
];

type Module = Vec<String>;

/// Source text with comments, string and character literals blanked.
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                    i += 1;
                }
                i += 2;
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
                out.push_str("\"\"");
            }
            b'\'' if b.get(i + 2) == Some(&b'\'') || b.get(i + 1) == Some(&b'\\') => {
                // A character literal ('"', '\n', '\''); a lifetime has no
                // closing quote two bytes on.
                i += 1;
                while i < b.len() && b[i] != b'\'' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
            }
            _ => {
                let c = text[i..].chars().next().unwrap();
                out.push(c);
                i += c.len_utf8();
            }
        }
    }
    out
}

/// The paths of a `use` tree (`a::{b, c::d}` -> `a::b`, `a::c::d`).
fn expand_tree(prefix: &[String], tree: &str, out: &mut Vec<Vec<String>>) {
    let tree = tree.trim();
    if let Some(inner) = tree.strip_prefix('{').and_then(|t| t.strip_suffix('}')) {
        let (mut depth, mut start) = (0, 0);
        for (k, c) in inner.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand_tree(prefix, &inner[start..k], out);
                    start = k + 1;
                }
                _ => {}
            }
        }
        expand_tree(prefix, &inner[start..], out);
        return;
    }
    match tree.split_once("::") {
        Some((head, rest)) => {
            let mut p = prefix.to_vec();
            p.push(head.trim().to_string());
            expand_tree(&p, rest, out);
        }
        None => {
            let name = tree.split_whitespace().next().unwrap_or("");
            let mut p = prefix.to_vec();
            if !name.is_empty() && name != "*" && name != "self" {
                p.push(name.to_string());
            }
            out.push(p);
        }
    }
}

/// Every path in `code` that may name a module of the crate, as written.
fn paths(code: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(k) = rest.find("use ") {
        let before = rest[..k].chars().next_back();
        let after = &rest[k + 4..];
        if before.is_none_or(|c| !c.is_alphanumeric() && c != '_') {
            if let Some(end) = after.find(';') {
                expand_tree(&[], &after[..end], &mut out);
            }
        }
        rest = after;
    }
    // Inline paths: runs of `ident::ident::...` not preceded by `::`.
    let b = code.as_bytes();
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut i = 0;
    while i < b.len() {
        if ident(b[i]) && (i == 0 || !ident(b[i - 1])) && !(i >= 2 && &b[i - 2..i] == b"::") {
            let mut j = i;
            let mut segs = Vec::new();
            loop {
                let s = j;
                while j < b.len() && ident(b[j]) {
                    j += 1;
                }
                segs.push(code[s..j].to_string());
                if b.get(j..j + 2) == Some(b"::") && b.get(j + 2).is_some_and(|&c| ident(c)) {
                    j += 2;
                } else {
                    break;
                }
            }
            if segs.len() > 1 {
                out.push(segs);
            }
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    out
}

/// The module a written path in `from` names: the longest prefix of its
/// absolute form that is a module of the tree.
fn resolve(from: &Module, path: &[String], modules: &BTreeSet<Module>) -> Option<Module> {
    let mut abs: Vec<String> = match path.first()?.as_str() {
        "crate" => Vec::new(),
        "self" => from.clone(),
        "super" => {
            let mut m = from.clone();
            let mut k = 0;
            while path.get(k).map(String::as_str) == Some("super") {
                m.pop()?;
                k += 1;
            }
            m.extend(path[k..].iter().cloned());
            return longest(m, modules);
        }
        first => {
            // A child module named without `self::`.
            let mut child = from.clone();
            child.push(first.to_string());
            if !modules.contains(&child) {
                return None;
            }
            from.clone()
        }
    };
    let skip = usize::from(matches!(path[0].as_str(), "crate" | "self"));
    abs.extend(path[skip..].iter().cloned());
    longest(abs, modules)
}

fn longest(mut m: Module, modules: &BTreeSet<Module>) -> Option<Module> {
    while !m.is_empty() {
        if modules.contains(&m) {
            return Some(m);
        }
        m.pop();
    }
    None
}

/// The crate's modules (path -> source) from `(file path, text)` pairs
/// relative to `src/`.
fn modules_of(files: &[(String, String)]) -> BTreeMap<Module, String> {
    files
        .iter()
        .filter(|(p, _)| p.ends_with(".rs") && p != "main.rs")
        .map(|(p, text)| {
            let mut m: Module = p
                .trim_end_matches(".rs")
                .split('/')
                .map(String::from)
                .collect();
            if matches!(m.last().map(String::as_str), Some("mod" | "lib")) {
                m.pop();
            }
            (m, text.clone())
        })
        .collect()
}

/// Every edge `(from, to)` between distinct modules.
fn edges(modules: &BTreeMap<Module, String>) -> BTreeSet<(Module, Module)> {
    let names: BTreeSet<Module> = modules.keys().cloned().collect();
    let mut e = BTreeSet::new();
    for (m, text) in modules {
        for p in paths(&code_only(text)) {
            if let Some(t) = resolve(m, &p, &names) {
                if &t != m {
                    e.insert((m.clone(), t));
                }
            }
        }
    }
    e
}

/// What breaks the rules, one line each (empty: none).
fn violations(files: &[(String, String)], layers: &[&[&str]]) -> Vec<String> {
    let modules = modules_of(files);
    let rank = |m: &Module| -> Option<usize> {
        let top = m.first()?;
        layers.iter().position(|row| row.contains(&top.as_str()))
    };
    let name = |m: &Module| {
        if m.is_empty() {
            "lib".to_string()
        } else {
            m.join("::")
        }
    };
    let mut bad = Vec::new();
    for m in modules.keys().filter(|m| m.len() == 1) {
        if rank(m).is_none() {
            bad.push(format!(
                "top-level module {} has no layer in LAYERS",
                name(m)
            ));
        }
    }
    // Sibling graphs: folder -> child -> children it imports.
    let mut siblings: BTreeMap<Module, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for (a, b) in edges(&modules) {
        let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
        if common == a.len() || common == b.len() {
            continue; // an ancestor and its descendant
        }
        let folder: Module = a[..common].to_vec();
        if folder.is_empty() {
            match (rank(&a), rank(&b)) {
                (Some(ra), Some(rb)) if ra <= rb => bad.push(format!(
                    "{} imports {}: layer {} may import only lower layers",
                    name(&a),
                    name(&b),
                    a[0]
                )),
                _ => {}
            }
        }
        if folder == ["commands"] {
            bad.push(format!(
                "{} imports {}: a command never imports another",
                name(&a),
                name(&b)
            ));
        }
        siblings
            .entry(folder)
            .or_default()
            .entry(a[common].clone())
            .or_default()
            .insert(b[common].clone());
    }
    for (folder, graph) in &siblings {
        if let Some(cycle) = find_cycle(graph) {
            let at = if folder.is_empty() {
                "src".to_string()
            } else {
                format!("src/{}", folder.join("/"))
            };
            bad.push(format!(
                "a circle of imports in {at}: {}",
                cycle.join(" -> ")
            ));
        }
    }
    bad
}

/// A circle of the graph, as the names along it (first repeated last).
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for m in graph.get(n).into_iter().flatten() {
            match state.get(m.as_str()) {
                Some(1) => {
                    let k = stack.iter().position(|s| s == m).unwrap();
                    let mut c = stack[k..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(m, graph, state, stack) {
                        return Some(c);
                    }
                }
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if !state.contains_key(n.as_str()) {
            let mut stack = Vec::new();
            if let Some(c) = visit(n, graph, &mut state, &mut stack) {
                return Some(c);
            }
        }
    }
    None
}

fn read_tree(root: &Path, dir: &Path, out: &mut Vec<(String, String)>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        // `src/python` is a crate of its own (the Python module), above
        // the whole of this one; it imports `tissue` as any user does.
        if path == root.join("python") {
            continue;
        }
        if path.is_dir() {
            read_tree(root, &path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let rel = path
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            out.push((rel, std::fs::read_to_string(&path).unwrap()));
        }
    }
}

#[test]
fn the_crate_imports_one_way() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    read_tree(&root, &root, &mut files);
    let modules = modules_of(&files);
    assert!(modules.len() > 50, "only {} modules read", modules.len());
    // The graph sees the imports it must: the simulation uses the cycling
    // protocol, and the scene names no higher layer.
    let e = edges(&modules);
    let m = |s: &str| -> Module { s.split("::").map(String::from).collect() };
    assert!(e.contains(&(m("simulation"), m("cycling"))));
    assert!(e.contains(&(m("io::snapshot"), m("io::frames"))));
    let bad = violations(&files, LAYERS);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

fn tree(files: &[(&str, &str)]) -> Vec<(String, String)> {
    files
        .iter()
        .map(|(p, t)| (p.to_string(), t.to_string()))
        .collect()
}

const TOY_LAYERS: &[&[&str]] = &[&["low"], &["high"], &["commands"]];

#[test]
fn the_checker_passes_a_one_way_tree() {
    let files = tree(&[
        ("lib.rs", "pub mod low; pub mod high; pub mod commands;"),
        (
            "low/mod.rs",
            "pub mod a; pub mod b; pub use a::A; pub struct S;",
        ),
        (
            "low/a.rs",
            "use super::b::B; use super::S; pub struct A(B);",
        ),
        (
            "low/b.rs",
            "// use super::a::A; (a comment)\npub struct B; const T: &str = \"super::a\";",
        ),
        (
            "high.rs",
            "use crate::low::{a::A, b::B}; fn f() { let _ = crate::low::S; }",
        ),
        (
            "commands/mod.rs",
            "pub mod run; pub mod check; use crate::high;",
        ),
        (
            "commands/run.rs",
            "use super::super::high; use crate::low::a;",
        ),
        ("commands/check.rs", "fn f<'a>(x: &'a str) -> char { '\"' }"),
    ]);
    assert_eq!(violations(&files, TOY_LAYERS), Vec::<String>::new());
}

#[test]
fn the_checker_finds_an_upward_import_a_circle_and_a_command_importing_another() {
    let files = tree(&[
        ("lib.rs", "pub mod low; pub mod high; pub mod commands;"),
        ("low/mod.rs", "pub mod a; pub mod b; pub mod c;"),
        ("low/a.rs", "use super::b::B; pub struct A;"),
        ("low/b.rs", "pub struct B; fn f() { let _ = super::a::A; }"),
        ("low/c.rs", "use crate::high::H;"),
        ("high.rs", "pub struct H;"),
        ("commands/mod.rs", "pub mod run; pub mod check;"),
        ("commands/run.rs", "use crate::commands::check::x;"),
        ("commands/check.rs", "pub fn x() {}"),
    ]);
    let bad = violations(&files, TOY_LAYERS).join("\n");
    assert!(bad.contains("low::c imports high"), "{bad}");
    assert!(
        bad.contains("a circle of imports in src/low: a -> b -> a"),
        "{bad}"
    );
    assert!(
        bad.contains("commands::run imports commands::check"),
        "{bad}"
    );
}

#[test]
fn the_checker_finds_a_circle_through_a_third_module_and_a_missing_layer() {
    let files = tree(&[
        ("lib.rs", "pub mod low; pub mod high; pub mod extra;"),
        ("low/mod.rs", "mod a; mod b; mod c;"),
        ("low/a.rs", "use super::b::X;"),
        ("low/b.rs", "pub struct X; use super::c::*;"),
        ("low/c.rs", "fn f() { super::a::g(); }"),
        ("high.rs", ""),
        ("extra.rs", ""),
    ]);
    let bad = violations(&files, TOY_LAYERS).join("\n");
    assert!(
        bad.contains("a circle of imports in src/low: a -> b -> c -> a"),
        "{bad}"
    );
    assert!(bad.contains("top-level module extra has no layer"), "{bad}");
}
