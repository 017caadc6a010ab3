//! The output schema's one definition (`store::schema`'s column tables) and the README's
//! column lists are the same text; `LEGFEAS_WRITE_README=1 cargo test --release schema`
//! writes the README's lists anew from the tables.

use crate::common::repo;
use legfeas::store::schema::{cycles_columns, markdown, regions_columns};

fn sections() -> [(&'static str, String); 2] {
    [
        (
            "regions",
            markdown(&regions_columns(&["<job parameter>".to_string()])),
        ),
        ("limit_cycles", markdown(&cycles_columns())),
    ]
}

#[test]
fn readme_column_lists_are_the_schema() {
    let path = repo().join("README.md");
    let mut text = std::fs::read_to_string(&path).unwrap();
    let write = std::env::var_os("LEGFEAS_WRITE_README").is_some();
    for (table, want) in sections() {
        let open = format!("<!-- columns: {table} ");
        let start = text
            .find(&open)
            .unwrap_or_else(|| panic!("README: no {open}"));
        let body = start + text[start..].find("-->\n").unwrap() + 4;
        let end = body + text[body..].find("<!-- /columns -->").unwrap();
        if write {
            text.replace_range(body..end, &want);
        } else {
            assert_eq!(
                text[body..end],
                want,
                "README's {table} columns differ from the schema"
            );
        }
    }
    if write {
        std::fs::write(&path, text).unwrap();
    }
}

/// Every column has a distinct name, and the job-specific ones sit after the sample's
/// columns.
#[test]
fn column_names_are_unique() {
    let extra = ["torque_scale_kfe".to_string(), "foot_lf_dz_m".to_string()];
    let cols = regions_columns(&extra);
    let names: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
    let mut sorted = names.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), names.len());
    let at = names.iter().position(|n| *n == "sample_id").unwrap();
    assert_eq!(
        &names[at + 1..at + 4],
        ["sample_round", "refines_sample", "cell_volume"]
    );
    assert_eq!(&names[at + 4..at + 6], ["torque_scale_kfe", "foot_lf_dz_m"]);
    let c = cycles_columns();
    let mut n: Vec<&str> = c.iter().map(|c| c.name.as_str()).collect();
    let len = n.len();
    n.sort();
    n.dedup();
    assert_eq!(n.len(), len);
}
