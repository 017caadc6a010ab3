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

/// A file's contents: the Arrow schema (with its metadata) and the rows.
fn read_part(bytes: &[u8]) -> (arrow_schema::SchemaRef, Vec<arrow_array::RecordBatch>) {
    let dir = crate::common::TempDir::new("part-read");
    let path = dir.join("part.parquet");
    std::fs::write(&path, bytes).unwrap();
    let file = std::fs::File::open(&path).unwrap();
    let r = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    let schema = arrow_array::RecordBatchReader::schema(&r);
    (schema, r.map(|b| b.unwrap()).collect())
}

/// Region records that reach every corner of the column table: nulls and non-finite values
/// in nullable and required columns, empty and long vertex lists, repeated and changing
/// strings, the extremes of the integer columns.
fn varied_region_records(n: usize) -> Vec<legfeas::exec::RegionRecord> {
    use legfeas::analysis::Row;
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let legs: [std::sync::Arc<str>; 2] = ["lf,rf,lh,rh".into(), "lf,rf,lh".into()];
    (0..n)
        .map(|i| {
            let mut x = || next() - 0.5;
            let mut row = if i % 11 == 5 {
                Row::failed("ik_unreachable", format!("lf: unreachable ({i})"))
            } else {
                Row {
                    status: "ok".into(),
                    ..Row::default()
                }
            };
            let special = [f64::NAN, f64::INFINITY, -0.0, f64::MIN_POSITIVE, 1e300];
            row.area = (i % 3 != 0).then(|| if i % 17 == 0 { special[i % 5] } else { x() });
            row.margin = Some(if i % 13 == 0 { f64::NEG_INFINITY } else { x() });
            row.com = (i % 4 != 1).then(|| [x(), x(), x()]);
            row.mass = Some(80.0 + i as f64);
            row.centroid = (i % 2 == 0).then(|| [x(), x()]);
            row.chebyshev = (i % 5 != 0).then(|| ([x(), x()], x().abs()));
            row.wrench_vertices = (i % 7 == 0).then_some(i as u32);
            row.solves = i as u32 * 3;
            let len = (i * 7919) % 41;
            row.vertices = (0..len).map(|_| [x(), x()]).collect();
            if i % 9 == 0 {
                row.inner_vertices = (0..i % 5).map(|_| [x(), x()]).collect();
                row.outer_vertices = vec![[x(), f64::NAN]];
                row.hull_area = Some(x());
                row.volume = Some(x());
            }
            legfeas::exec::RegionRecord {
                task_id: if i == 1 {
                    u64::MAX
                } else {
                    1_000_000_007 * i as u64
                },
                chunk_id: if i == 2 { u32::MAX } else { (i / 8) as u32 },
                analysis: ["feasible", "friction", "actuation"][(i / 50) % 3],
                // (Runs of one value: broken in the first chunk, after it, and never.)
                trunk: [x(), x(), 0.58, if i == 100 { x() } else { 0.0 }, x(), 0.0],
                mu: if i == 3 { f64::NAN } else { 0.7 },
                payload_kg: (i % 10) as f64 * 5.0,
                terrain: [0.0, x()],
                extra: vec![if i % 6 == 0 { f64::NAN } else { x() }].into(),
                sample_id: (i % 2 == 1).then_some(i as u32),
                sample_round: (i >= 200 && i % 2 == 1).then_some(0),
                refines_sample: (i % 8 == 3).then_some(i as u32 / 2),
                cell_volume: (i % 2 == 1).then(|| x().abs()),
                stance_legs: legs[(i / 30) % 2].clone(),
                friction_model: ["pyramid_outer", "cone"][i % 2],
                row,
                compute_time_us: if i == 4 { f64::NAN } else { 10.0 + i as f64 },
            }
        })
        .collect()
}

/// A part's row groups: their rows.
fn row_groups(bytes: &[u8]) -> Vec<usize> {
    let dir = crate::common::TempDir::new("part-groups");
    let path = dir.join("part.parquet");
    std::fs::write(&path, bytes).unwrap();
    let r = parquet::file::reader::SerializedFileReader::new(std::fs::File::open(&path).unwrap())
        .unwrap();
    let meta = parquet::file::reader::FileReader::metadata(&r);
    meta.row_groups()
        .iter()
        .map(|g| g.num_rows() as usize)
        .collect()
}

/// Checks that `batches` (a part read back) hold `rows` as the column table says: every
/// value of every column, floats by their bits (a nullable float null where the record has
/// none or a non-finite one), the model name on every row.
fn assert_rows_read_back<R>(
    columns: &[legfeas::store::schema::Column<R>],
    model: &str,
    extra: &dyn Fn(&R, usize) -> f64,
    rows: &[R],
    batches: &[arrow_array::RecordBatch],
) {
    use arrow_array::cast::AsArray;
    use arrow_array::types::{Float64Type, UInt32Type, UInt64Type};
    use arrow_array::Array;
    use legfeas::store::schema::Get;
    let mut at = 0;
    for b in batches {
        for (c, col) in columns.iter().zip(b.columns()) {
            let name = &c.name;
            for i in 0..b.num_rows() {
                let r = &rows[at + i];
                let f64_is = |want: Option<f64>| {
                    let want = if c.nullable {
                        want.filter(|x| x.is_finite())
                    } else {
                        Some(want.unwrap_or(f64::NAN))
                    };
                    let a = col.as_primitive::<Float64Type>();
                    let got = (!a.is_null(i)).then(|| a.value(i));
                    assert_eq!(
                        got.map(f64::to_bits),
                        want.map(f64::to_bits),
                        "{name}, row {}",
                        at + i
                    );
                };
                match &c.get {
                    Get::U64(g) => {
                        assert_eq!(col.as_primitive::<UInt64Type>().value(i), g(r), "{name}")
                    }
                    Get::U32(g) => {
                        let a = col.as_primitive::<UInt32Type>();
                        assert_eq!((!a.is_null(i)).then(|| a.value(i)), g(r), "{name}")
                    }
                    Get::Str(g) => {
                        let a = col.as_string::<i32>();
                        assert_eq!((!a.is_null(i)).then(|| a.value(i)), g(r), "{name}")
                    }
                    Get::Model => assert_eq!(col.as_string::<i32>().value(i), model),
                    Get::F64(g) => f64_is(g(r)),
                    Get::Extra(k) => f64_is(Some(extra(r, *k))),
                    Get::Bool(g) => assert_eq!(col.as_boolean().value(i), g(r), "{name}"),
                    Get::Pairs(g, _) => {
                        let list = col.as_list::<i32>().value(i);
                        let s = list.as_struct();
                        let (x, y) = (
                            s.column(0).as_primitive::<Float64Type>(),
                            s.column(1).as_primitive::<Float64Type>(),
                        );
                        let got: Vec<[u64; 2]> = (0..s.len())
                            .map(|k| [x.value(k).to_bits(), y.value(k).to_bits()])
                            .collect();
                        let want: Vec<[u64; 2]> = g(r)
                            .iter()
                            .map(|p| [p[0].to_bits(), p[1].to_bits()])
                            .collect();
                        assert_eq!(got, want, "{name}, row {}", at + i);
                    }
                }
            }
        }
        at += b.num_rows();
    }
    assert_eq!(at, rows.len(), "every row read back");
}

/// `store::part` (the parquet crate's `ArrowWriter` over the column table): a part gathered
/// chunk by chunk reads back (by the crate's reader) as its records, value for value; it is
/// cut into row groups of about `ROW_GROUP_BYTES`; its footer holds the Arrow schema, the
/// table's metadata and the encodings the table sets.
#[test]
fn parts_read_back_as_their_records() {
    use legfeas::store::part::{write, PartWriter, Table};
    use legfeas::store::schema::schema;
    use parquet::basic::{Compression, Encoding};
    let meta = vec![parquet::file::metadata::KeyValue::new(
        "legfeas.model".into(),
        "hyq".to_string(),
    )];
    let columns = regions_columns(&["torque_scale_hfe".to_string()]);
    let s = schema(&columns);
    let table = Table::new(s.clone(), meta.clone()).unwrap();
    let extra = |r: &legfeas::exec::RegionRecord, k: usize| r.extra[k];
    for n in [0, 1, 7, 3000, 12_000] {
        let records = varied_region_records(n);
        let bytes = write(&table, &columns, "hyq", &extra, &records, 7).unwrap();
        let groups = row_groups(&bytes);
        assert_eq!(groups.iter().sum::<usize>(), n);
        // (~1 kB a row: one row group up to a few thousand rows, several beyond.)
        match n {
            0 => assert!(groups.is_empty()),
            1..=3000 => assert_eq!(groups.len(), 1, "{groups:?}"),
            _ => assert!(groups.len() >= 2, "{groups:?}"),
        }
        let (schema, batches) = read_part(&bytes);
        assert_eq!(schema.fields(), s.fields(), "{n} rows: the schema");
        assert_rows_read_back(&columns, "hyq", &extra, &records, &batches);
        // The encodings: floats in byte streams, the vertex lists uncompressed.
        if n > 0 {
            let dir = crate::common::TempDir::new("part-meta");
            let path = dir.join("p.parquet");
            std::fs::write(&path, &bytes).unwrap();
            let r = parquet::file::reader::SerializedFileReader::new(
                std::fs::File::open(&path).unwrap(),
            )
            .unwrap();
            let meta = parquet::file::reader::FileReader::metadata(&r);
            let kv = meta.file_metadata().key_value_metadata().unwrap();
            let model = kv.iter().find(|k| k.key == "legfeas.model");
            assert_eq!(model.and_then(|k| k.value.as_deref()), Some("hyq"));
            assert!(kv.iter().any(|k| k.key == "ARROW:schema"));
            for c in meta.row_group(0).columns() {
                let path = c.column_path().string();
                let list = path.contains('.');
                assert_eq!(c.compression() == Compression::UNCOMPRESSED, list, "{path}");
                if c.column_type() == parquet::basic::Type::DOUBLE {
                    assert!(
                        c.encodings().any(|e| e == Encoding::BYTE_STREAM_SPLIT),
                        "{path}"
                    );
                }
            }
        }
        // Row groups ended where a caller chooses: the same rows.
        let mut w = PartWriter::new(&table, &columns, Vec::new()).unwrap();
        for (i, piece) in records.chunks(7).enumerate() {
            w.append(&columns, "hyq", &extra, piece).unwrap();
            if i % 150 == 149 {
                w.end_row_group("hyq").unwrap();
            }
        }
        assert_eq!(w.rows(), n);
        let pieces = w.finish("hyq").unwrap();
        assert!(row_groups(&pieces).iter().all(|g| *g <= 1050));
        assert_rows_read_back(&columns, "hyq", &extra, &records, &read_part(&pieces).1);
    }
    // Limit cycles: solved orbits and their stability.
    let columns = cycles_columns();
    let table = Table::new(schema(&columns), meta).unwrap();
    let params = legfeas::cycle::BoundingParams {
        mass: 80.0,
        ..Default::default()
    };
    let records: Vec<_> = (0..22)
        .map(|i| legfeas::exec::CycleRecord {
            task_id: i as u64,
            chunk_id: 0,
            params,
            solution: legfeas::cycle::solve(&params, 0.05 + 0.0125 * i as f64),
            compute_time_us: 1.0,
        })
        .collect();
    let nan = |_: &legfeas::exec::CycleRecord, _: usize| f64::NAN;
    let bytes = write(&table, &columns, "hyq_bounding", &nan, &records, 3).unwrap();
    assert_rows_read_back(
        &columns,
        "hyq_bounding",
        &nan,
        &records,
        &read_part(&bytes).1,
    );
}
