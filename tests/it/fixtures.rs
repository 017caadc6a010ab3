//! Regression fixtures: every example job's dataset and every `jobs/*.json` answer, recorded
//! from the engine before a refactor, must come out bit-identical after it (all columns but
//! the timing; floats by their bits). The fixture holds one SHA-256 per output
//! (`tests/fixtures/outputs.json`); `LEGFEAS_RECORD_FIXTURES=1 cargo test --release fixtures`
//! records them anew (only when a change of answers is intended, and said so in the commit).

use crate::batch::table_rows;
use crate::common::repo;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::process::Command;

fn hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Drops the keys that measure time, recursively.
fn without_timing(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.remove("timing");
            m.values_mut().for_each(without_timing);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(without_timing),
        _ => {}
    }
}

/// Columns added to an example's dataset since its fixture was recorded (the fixture holds
/// the rows without them): schema 3 made the job-wide `[model] overrides` columns.
const ADDED: &[(&str, &[&str])] = &[
    ("hyq_fwp_study.toml", &["torque_scale_hfe"]),
    ("hyq_global_study.toml", &["torque_scale_hfe"]),
    ("hyq_payload_knee.toml", &["torque_scale_hfe"]),
    ("hyq_steps.toml", &["torque_scale_hfe", "torque_scale_kfe"]),
];

/// The rows of a dataset without the cells of `skip` columns.
fn rows_without(rows: Vec<String>, skip: &[&str]) -> Vec<String> {
    rows.into_iter()
        .map(|r| {
            r.split(' ')
                .filter(|c| !skip.iter().any(|s| c.starts_with(&format!("{s}="))))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect()
}

fn outputs() -> BTreeMap<String, String> {
    let mut files: Vec<_> = std::fs::read_dir(repo().join("jobs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let tmp = std::env::temp_dir().join(format!("legfeas-fixtures-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let mut out = BTreeMap::new();
    for f in files {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let ext = f.extension().unwrap().to_string_lossy().to_string();
        let digest = if ext == "json" {
            let o = Command::new(env!("CARGO_BIN_EXE_legfeas"))
                .current_dir(repo())
                .args(["eval", f.to_str().unwrap()])
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let mut v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            without_timing(&mut v);
            hex(serde_json::to_string(&v).unwrap().as_bytes())
        } else {
            let dir = tmp.join(&name);
            let o = Command::new(env!("CARGO_BIN_EXE_legfeas"))
                .current_dir(repo())
                .args(["run", f.to_str().unwrap(), "--quiet", "--output"])
                .arg(&dir)
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let table = if dir.join("limit_cycles").exists() {
                "limit_cycles"
            } else {
                "regions"
            };
            let skip = ADDED
                .iter()
                .find(|(f, _)| *f == name)
                .map_or(&[][..], |(_, c)| *c);
            let rows = table_rows(&dir, table);
            if name == "hyq_steps.toml" {
                // The added columns hold the job-wide override values on every row.
                let (hfe, kfe) = (0.6f64.to_bits(), 0.5f64.to_bits());
                assert!(rows
                    .iter()
                    .all(|r| r.contains(&format!("torque_scale_hfe={hfe:x}"))
                        && r.contains(&format!("torque_scale_kfe={kfe:x}"))));
            }
            hex(rows_without(rows, skip).join("\n").as_bytes())
        };
        out.insert(name, digest);
    }
    let _ = std::fs::remove_dir_all(&tmp);
    out
}

#[test]
fn example_outputs_are_unchanged() {
    let path = repo().join("tests/fixtures/outputs.json");
    let got = outputs();
    if std::env::var_os("LEGFEAS_RECORD_FIXTURES").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, serde_json::to_string_pretty(&got).unwrap() + "\n").unwrap();
        return;
    }
    let want: BTreeMap<String, String> =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let changed: Vec<&String> = want
        .keys()
        .chain(got.keys())
        .filter(|k| want.get(*k) != got.get(*k))
        .collect();
    assert!(
        changed.is_empty(),
        "outputs differ from the recorded fixtures: {changed:?}"
    );
}
