//! The layer rule of the crate doc, enforced: a module uses only modules of lower layers
//! (`eval` and `job` are siblings, two front ends over `analysis`, and do not use each other;
//! nor do `io` and `store`), and the numerical layers touch no files, environment, process or
//! terminal. Both `crate::x::…` paths and grouped `use crate::{x, y::…}` imports are seen.

use crate::common::repo;

const LAYERS: [(&str, u32); 20] = [
    ("math", 0),
    ("bounds", 0),
    ("lp", 1),
    ("geometry", 2),
    ("feasibility", 3),
    ("cycle", 3),
    ("robot", 4),
    ("wrench", 4),
    ("global", 5),
    ("analysis", 6),
    ("eval", 7),
    ("job", 7),
    ("exec", 8),
    ("io", 9),
    ("store", 9),
    ("plot", 9),
    ("app", 10),
    ("bench", 10),
    ("main", 11),
    ("lib", 11),
];

fn layer(m: &str) -> Option<u32> {
    LAYERS.iter().find(|(n, _)| *n == m).map(|(_, l)| *l)
}

/// Every source file's top-level module and text.
fn sources() -> Vec<(String, String)> {
    files()
        .into_iter()
        .map(|(rel, text)| (rel.split(['/', '.']).next().unwrap().to_string(), text))
        .collect()
}

/// The top-level modules a source names: `crate::x` anywhere, and each item of a grouped
/// `use crate::{x, y::z, …}` (nested braces included).
fn dependencies(text: &str) -> Vec<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    for (i, _) in text.match_indices("crate::") {
        let rest = &text[i + 7..];
        if let Some(group) = rest.strip_prefix('{') {
            // The top-level items of the group: split at depth-0 commas.
            let (mut depth, mut start) = (0, 0);
            for (k, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        out.push(ident(group[start..k].trim()));
                        break;
                    }
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        out.push(ident(group[start..k].trim()));
                        start = k + 1;
                    }
                    _ => {}
                }
            }
        } else {
            out.push(ident(rest));
        }
    }
    out.retain(|d| !d.is_empty() && d != "self");
    out
}

#[test]
fn grouped_imports_are_seen() {
    let deps = dependencies("use crate::{eval::{a, b}, job::Plan, self};\nlet x = crate::math::X;");
    assert_eq!(deps, ["eval", "job", "math"]);
}

#[test]
fn modules_use_only_lower_layers() {
    let mut checked = 0;
    for (module, text) in sources() {
        let own =
            layer(&module).unwrap_or_else(|| panic!("module {module} is not in the layer map"));
        for dep in dependencies(&text) {
            if dep == module {
                continue;
            }
            let Some(l) = layer(&dep) else { continue };
            assert!(l < own, "{module} (layer {own}) uses {dep} (layer {l})");
            for pair in [("io", "store"), ("eval", "job")] {
                assert!(
                    !(module == pair.0 && dep == pair.1 || module == pair.1 && dep == pair.0),
                    "{} and {} are siblings",
                    pair.0,
                    pair.1
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 20);
}

#[test]
fn numerical_layers_touch_no_files_or_terminal() {
    for (module, text) in sources() {
        if layer(&module).unwrap() > 8 {
            continue;
        }
        for bad in [
            "std::fs",
            "std::env",
            "std::process",
            "println!",
            "eprintln!",
        ] {
            assert!(!text.contains(bad), "{module} uses {bad}");
        }
    }
}

/// Every source file under `src/` with its path relative to `src/`.
fn files() -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut stack = vec![repo().join("src")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let rel = p.strip_prefix(repo().join("src")).unwrap();
                out.push((
                    rel.to_string_lossy().into_owned(),
                    std::fs::read_to_string(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

/// External crates per layer: Arrow and Parquet only in `store`; rayon in `exec`, and
/// elsewhere only in a file whose module doc says why it runs in parallel.
#[test]
fn external_crates_stay_in_their_layers() {
    let uses = |text: &str, krate: &str| {
        text.lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .any(|l| l.contains(&format!("{krate}::")) || l.contains(&format!("use {krate}")))
    };
    let doc_says = |text: &str, word: &str| {
        text.lines()
            .take_while(|l| l.starts_with("//!"))
            .any(|l| l.contains(word))
    };
    let mut seen = (0, 0);
    for (path, text) in files() {
        for krate in ["arrow_array", "arrow_schema", "arrow_buffer", "parquet"] {
            if uses(&text, krate) {
                seen.0 += 1;
                let allowed = path.starts_with("store/")
                    || path == "app/figures.rs" && doc_says(&text, "Arrow");
                assert!(
                    allowed,
                    "{path} uses {krate}: Arrow and Parquet belong to store"
                );
            }
        }
        if uses(&text, "rayon") {
            seen.1 += 1;
            assert!(
                path.starts_with("exec/") || doc_says(&text, "rayon"),
                "{path} uses rayon, and its module doc does not say why"
            );
        }
    }
    assert!(seen.0 > 0 && seen.1 > 0, "nothing checked: {seen:?}");
}
