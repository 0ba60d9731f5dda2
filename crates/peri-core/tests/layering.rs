//! The core's folders depend on each other one way (ARCHITECTURE.md): this reads the
//! sources and fails on an arrow that points back — a module cycle, an input type that
//! imports run-time state, or a part that imports its owner.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// `crate::X` references of every top-level module of `src`, comments left out.
fn arrows() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut stack = vec![src.clone()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("src is readable") {
            let path = entry.expect("a directory entry").path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            let rel = path.strip_prefix(&src).expect("under src");
            let top = rel
                .components()
                .next()
                .expect("a file")
                .as_os_str()
                .to_string_lossy()
                .trim_end_matches(".rs")
                .to_owned();
            if top == "lib" {
                continue;
            }
            let text = std::fs::read_to_string(&path).expect("a source file");
            let targets = out.entry(top.clone()).or_default();
            for line in text.lines() {
                let code = line.split("//").next().unwrap_or("");
                for (at, _) in code.match_indices("crate::") {
                    let name: String = code[at + 7..]
                        .chars()
                        .take_while(|c| c.is_ascii_lowercase() || *c == '_')
                        .collect();
                    if !name.is_empty() && name != top {
                        targets.insert(name);
                    }
                }
            }
        }
    }
    out
}

#[test]
fn the_core_has_no_module_cycles() {
    let g = arrows();
    // Depth-first search from every module; a module met again on its own path is a cycle.
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) {
        if let Some(at) = path.iter().position(|p| p == n) {
            panic!("module cycle: {}", path[at..].join(" → ") + " → " + n);
        }
        if !done.insert(n.to_owned()) {
            return;
        }
        path.push(n.to_owned());
        for m in g.get(n).into_iter().flatten() {
            visit(m, g, path, done);
        }
        path.pop();
    }
    let mut done = BTreeSet::new();
    for n in g.keys() {
        visit(n, &g, &mut Vec::new(), &mut done);
    }
    assert!(g.len() >= 10, "too few modules found: {:?}", g.keys());
}

#[test]
fn input_types_import_no_run_time_state_and_parts_never_their_owner() {
    let g = arrows();
    let input = &g["input"];
    assert!(
        input.iter().all(|m| m == "geometry" || m == "error"),
        "input imports {input:?}: input types may use only geometry and error"
    );
    for (m, targets) in &g {
        assert!(
            m == "simulation" || !targets.contains("simulation"),
            "{m} imports simulation, its owner: pass it the parts it needs instead"
        );
    }
}
