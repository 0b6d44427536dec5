//! The core's module graph has no circle: read every source file (no compilation), collect the
//! `crate::<module>` and `super::<module>` paths it names outside its `#[cfg(test)]` module, and
//! look for cycles among the top-level modules (`error`, `keys`, `math`, `mass`, `schema`, …) and
//! among the submodules of `mass` (`ctx`, `law`, `tape`, `rigid`, `kinds`, `bodies`, …; their
//! parent `mass/mod.rs` holds the shared types every child uses and is left out).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

type Graph = BTreeMap<String, BTreeSet<String>>;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("read src") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code before the file's test module (a unit-test module may import anything), without
/// comment lines (a doc link is not an import).
fn non_test(text: &str) -> String {
    let code = match text.find("#[cfg(test)]\nmod ") {
        Some(i) => &text[..i],
        None => text,
    };
    code.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n")
}

/// Identifiers following `prefix` (`crate::`, `super::`) in `text`.
fn names_after<'a>(text: &'a str, prefix: &str) -> Vec<&'a str> {
    let mut out = vec![];
    let mut rest = text;
    while let Some(i) = rest.find(prefix) {
        let after = &rest[i + prefix.len()..];
        let end = after.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(after.len());
        out.push(&after[..end]);
        rest = &after[end..];
    }
    out
}

/// (top-level graph, graph of the children of `mass`).
fn graphs(src: &Path) -> (Graph, Graph) {
    let mut files = vec![];
    rust_files(src, &mut files);
    let top: BTreeSet<String> = files
        .iter()
        .filter_map(|p| {
            let rel = p.strip_prefix(src).ok()?;
            let first = rel.components().next()?.as_os_str().to_str()?;
            Some(first.trim_end_matches(".rs").to_string())
        })
        .filter(|m| m != "lib")
        .collect();
    let mass_children: BTreeSet<String> = files
        .iter()
        .filter_map(|p| {
            let rel = p.strip_prefix(src.join("mass")).ok()?;
            let first = rel.components().next()?.as_os_str().to_str()?;
            Some(first.trim_end_matches(".rs").to_string())
        })
        .filter(|m| m != "mod")
        .collect();
    let (mut g, mut gm) = (Graph::new(), Graph::new());
    for p in &files {
        let rel = p.strip_prefix(src).expect("under src");
        let parts: Vec<String> =
            rel.components().map(|c| c.as_os_str().to_string_lossy().trim_end_matches(".rs").to_string()).collect();
        if parts[0] == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(p).expect("read");
        let text = non_test(&text);
        let text = text.as_str();
        let from = parts[0].clone();
        for n in names_after(text, "crate::") {
            if top.contains(n) && n != from {
                g.entry(from.clone()).or_default().insert(n.to_string());
            }
        }
        if from == "mass" && parts.len() >= 2 && parts[1] != "mod" {
            let child = parts[1].clone();
            let mut targets: Vec<&str> = vec![];
            let mut rest = text;
            while let Some(i) = rest.find("crate::mass::") {
                let after = &rest[i + "crate::mass::".len()..];
                let end = after.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(after.len());
                targets.push(&after[..end]);
                rest = &after[end..];
            }
            // `super::x` from mass/<child>.rs names a sibling; from mass/<child>/<file>.rs, the child itself.
            if parts.len() == 2 {
                targets.extend(names_after(text, "super::"));
            }
            for t in targets {
                if mass_children.contains(t) && t != child {
                    gm.entry(child.clone()).or_default().insert(t.to_string());
                }
            }
        }
    }
    (g, gm)
}

/// A cycle of the graph (as a path that returns to its start), if any.
fn find_cycle(g: &Graph) -> Option<Vec<String>> {
    fn visit(n: &str, g: &Graph, state: &mut BTreeMap<String, u8>, stack: &mut Vec<String>) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let i = stack.iter().position(|s| s == m).unwrap_or(0);
                    let mut c = stack[i..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(m, g, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, g, &mut state, &mut vec![]) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn core_modules_have_no_circle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let (g, gm) = graphs(&src);
    assert!(g.contains_key("scenario") && g["scenario"].contains("mass"), "the parser found no edges: {g:?}");
    assert!(gm.contains_key("kinds"), "the parser found no edges inside mass: {gm:?}");
    assert_eq!(find_cycle(&g), None, "circle among the core's modules: {g:#?}");
    assert_eq!(find_cycle(&gm), None, "circle among the modules of mass: {gm:#?}");
    // The layers the crate documentation states, bottom up: nothing imports a module above it.
    let order =
        ["error", "keys", "math", "mass", "columns", "schema", "orbit", "torque", "dynamics", "scenario", "sim"];
    for (i, m) in order.iter().enumerate() {
        for dep in g.get(*m).into_iter().flatten() {
            if let Some(j) = order.iter().position(|x| x == dep) {
                assert!(j < i, "{m} imports {dep}, a module above it");
            }
        }
    }
}

#[test]
fn the_cycle_finder_finds_a_cycle() {
    let mut g = Graph::new();
    g.entry("a".into()).or_default().insert("b".into());
    g.entry("b".into()).or_default().insert("c".into());
    assert_eq!(find_cycle(&g), None);
    g.entry("c".into()).or_default().insert("a".into());
    assert_eq!(find_cycle(&g), Some(vec!["a".into(), "b".into(), "c".into(), "a".into()]));
}
