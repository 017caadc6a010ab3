//! The layer rule of the crate doc, enforced: a module uses only modules of lower layers
//! (`io` and `store` are siblings and do not use each other), and the numerical layers touch
//! no files, environment, process or terminal.

use crate::common::repo;

const LAYERS: [(&str, u32); 19] = [
    ("math", 0),
    ("bounds", 0),
    ("lp", 1),
    ("geometry", 2),
    ("feasibility", 3),
    ("cycle", 3),
    ("robot", 4),
    ("wrench", 4),
    ("global", 5),
    ("eval", 6),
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

fn sources() -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut stack = vec![repo().join("src")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let rel = p
                    .strip_prefix(repo().join("src"))
                    .unwrap()
                    .to_string_lossy()
                    .to_string();
                let module = rel.split(['/', '.']).next().unwrap().to_string();
                out.push((module, std::fs::read_to_string(&p).unwrap()));
            }
        }
    }
    out
}

#[test]
fn modules_use_only_lower_layers() {
    let mut checked = 0;
    for (module, text) in sources() {
        let own =
            layer(&module).unwrap_or_else(|| panic!("module {module} is not in the layer map"));
        for (i, _) in text.match_indices("crate::") {
            let dep: String = text[i + 7..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if dep == module || dep.is_empty() {
                continue;
            }
            let Some(l) = layer(&dep) else { continue };
            assert!(l < own, "{module} (layer {own}) uses {dep} (layer {l})");
            assert!(
                !(module == "io" && dep == "store" || module == "store" && dep == "io"),
                "io and store are siblings"
            );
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
