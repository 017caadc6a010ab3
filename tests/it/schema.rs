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

/// The reference for `store::part::write`: each column as an Arrow array, built from the
/// column table's accessors the straightforward way (Arrow's own builders and its list
/// layout), then written by `ArrowWriter`.
mod reference {
    use arrow_array::{
        ArrayRef, BooleanArray, Float64Array, ListArray, RecordBatch, StringArray, StructArray,
        UInt32Array, UInt64Array,
    };
    use arrow_buffer::OffsetBuffer;
    use arrow_schema::{DataType, Field, Schema};
    use legfeas::store::schema::{Column, Get};
    use std::sync::Arc;

    fn array<R>(
        c: &Column<R>,
        field: &Field,
        model: &str,
        extra: &dyn Fn(&R, usize) -> f64,
        rows: &[&R],
    ) -> ArrayRef {
        let f64s = |get: &dyn Fn(&R) -> Option<f64>| -> ArrayRef {
            Arc::new(
                rows.iter()
                    .map(|r| {
                        let v = get(r);
                        if c.nullable {
                            v.filter(|x| x.is_finite())
                        } else {
                            Some(v.unwrap_or(f64::NAN))
                        }
                    })
                    .collect::<Float64Array>(),
            )
        };
        match &c.get {
            Get::U64(g) => Arc::new(rows.iter().map(|r| Some(g(r))).collect::<UInt64Array>()),
            Get::U32(g) => Arc::new(rows.iter().map(|r| g(r)).collect::<UInt32Array>()),
            Get::Str(g) => Arc::new(rows.iter().map(|r| g(r)).collect::<StringArray>()),
            Get::Model => Arc::new(rows.iter().map(|_| Some(model)).collect::<StringArray>()),
            Get::F64(g) => f64s(g),
            Get::Extra(k) => f64s(&|r| Some(extra(r, *k))),
            Get::Bool(g) => Arc::new(rows.iter().map(|r| Some(g(r))).collect::<BooleanArray>()),
            Get::Pairs(g, _) => {
                let DataType::List(item) = field.data_type() else {
                    panic!("{}: a list column", c.name)
                };
                let DataType::Struct(fields) = item.data_type() else {
                    panic!("{}: a list of structs", c.name)
                };
                let lists: Vec<Vec<[f64; 2]>> = rows.iter().map(|r| g(r).into_owned()).collect();
                let a: Float64Array = lists.iter().flatten().map(|p| Some(p[0])).collect();
                let b: Float64Array = lists.iter().flatten().map(|p| Some(p[1])).collect();
                let pairs =
                    StructArray::try_new(fields.clone(), vec![Arc::new(a), Arc::new(b)], None)
                        .unwrap();
                let offsets = OffsetBuffer::<i32>::from_lengths(lists.iter().map(|l| l.len()));
                Arc::new(ListArray::try_new(item.clone(), offsets, Arc::new(pairs), None).unwrap())
            }
        }
    }

    pub fn part<R>(
        schema: &Arc<Schema>,
        props: &parquet::file::properties::WriterProperties,
        columns: &[Column<R>],
        model: &str,
        extra: &dyn Fn(&R, usize) -> f64,
        rows: &[&R],
        row_groups: &[usize],
    ) -> Vec<u8> {
        let mut w =
            parquet::arrow::ArrowWriter::try_new(Vec::new(), schema.clone(), Some(props.clone()))
                .unwrap();
        let mut at = 0;
        for &n in row_groups {
            let rows = &rows[at..at + n];
            at += n;
            let arrays = columns
                .iter()
                .zip(schema.fields())
                .map(|(c, f)| array(c, f, model, extra, rows))
                .collect();
            let batch = RecordBatch::try_new(schema.clone(), arrays).unwrap();
            w.write(&batch).unwrap();
            w.flush().unwrap();
        }
        assert_eq!(at, rows.len(), "the row groups hold every row");
        w.into_inner().unwrap()
    }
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

/// `store::part::write` (the typed column writers) writes the file `ArrowWriter` writes of
/// the same records as Arrow arrays, a row group at the same rows: the same bytes, so the
/// same schema, metadata, statistics and values for every reader. (The bytes, not the
/// batches read back, are compared: Arrow's equality of float arrays holding NaN is not
/// reliable.)
#[test]
fn parts_are_the_files_arrow_writer_writes() {
    use legfeas::store::part::{write, Gathered, Part, Table};
    use legfeas::store::schema::schema;
    let meta = vec![parquet::file::metadata::KeyValue::new(
        "legfeas.model".into(),
        "hyq".to_string(),
    )];
    // Regions: one job parameter column; the sizes of a small part, of a multi-page one and
    // of one of several row groups.
    let columns = regions_columns(&["torque_scale_hfe".to_string()]);
    let s = schema(&columns);
    let table = Table::new(&s, meta.clone()).unwrap();
    let same = |ours: &[u8], theirs: &[u8], what: &str| {
        // (Not `assert_eq!` on the bytes: a failure would print megabytes.)
        let first = ours.iter().zip(theirs).position(|(a, b)| a != b);
        assert!(
            ours.len() == theirs.len() && first.is_none(),
            "{what}: {} bytes against {}, the first difference at {first:?}",
            ours.len(),
            theirs.len()
        );
    };
    let dir = crate::common::TempDir::new("parts-into-files");
    for n in [0, 1, 7, 3000, 12_000] {
        let records = varied_region_records(n);
        let rows: Vec<_> = records.iter().collect();
        let extra = |r: &legfeas::exec::RegionRecord, k: usize| r.extra[k];
        let ours = write(&table, &columns, "hyq", &extra, &records, 8).unwrap();
        let groups = row_groups(&ours);
        assert_eq!(groups.iter().sum::<usize>(), n);
        // Cut where the buffers reach ROW_GROUP_BYTES (4 MiB): one row group up to a few
        // thousand of these rows (~1 kB each), several beyond.
        match n {
            0 => assert!(groups.is_empty()),
            1..=3000 => assert_eq!(groups.len(), 1),
            _ => assert!(groups.len() >= 2, "{groups:?}"),
        }
        let theirs = reference::part(&s, table.props(), &columns, "hyq", &extra, &rows, &groups);
        same(&ours, &theirs, &format!("{n} rows"));
        let (a, b) = (read_part(&ours), read_part(&theirs));
        assert_eq!(a.0, b.0, "{n} rows: the schemas");
        assert_eq!(a.1.iter().map(|b| b.num_rows()).sum::<usize>(), n);
        // Gathered chunk by chunk (7 rows at a time, as a run's chunks finish), row groups
        // ended where a test chooses, into buffers that held a part and a part dropped
        // half-way: the file of those row groups.
        let mut g = Gathered::new(&columns);
        g.push(&columns, &extra, &varied_region_records(5)).unwrap();
        g.finish(&table, &columns, "other").unwrap();
        g.push(&columns, &extra, &varied_region_records(9)).unwrap();
        g.end_row_group(&table, &columns, "other").unwrap();
        g.push(&columns, &extra, &varied_region_records(3)).unwrap();
        g.clear();
        for (i, piece) in records.chunks(7).enumerate() {
            g.push(&columns, &extra, piece).unwrap();
            if i % 150 == 149 {
                g.end_row_group(&table, &columns, "hyq").unwrap();
            }
        }
        assert_eq!(g.rows(), n);
        let pieces = g.finish(&table, &columns, "hyq").unwrap();
        let pieces = pieces.bytes().expect("in memory").to_vec();
        let cut: Vec<usize> = (0..n.div_ceil(1050))
            .map(|i| (n - 1050 * i).min(1050))
            .collect();
        assert_eq!(row_groups(&pieces), cut);
        let theirs = reference::part(&s, table.props(), &columns, "hyq", &extra, &rows, &cut);
        same(&pieces, &theirs, &format!("{n} rows in pieces"));
        // Written to a file as it is encoded (the file given before the part, or after its
        // first row group): the same bytes. The 12 000-row part is over `OUT_BYTES`.
        for late in [false, true] {
            let path = dir.join(format!("part-{n}-{late}.parquet"));
            let mut file = Some(std::fs::File::create(&path).unwrap());
            if !late {
                g.write_into(file.take().unwrap());
            }
            for (i, piece) in records.chunks(7).enumerate() {
                g.push(&columns, &extra, piece).unwrap();
                if i % 150 == 149 {
                    g.end_row_group(&table, &columns, "hyq").unwrap();
                    if let Some(f) = file.take() {
                        g.write_into(f);
                    }
                }
            }
            if let Some(f) = file.take() {
                g.write_into(f);
            }
            let part = g.finish(&table, &columns, "hyq").unwrap();
            assert!(matches!(part, Part::File(_)), "{n} rows: not in the file");
            drop(part);
            let written = std::fs::read(&path).unwrap();
            same(
                &written,
                &pieces,
                &format!("{n} rows into a file, late {late}"),
            );
        }
        // A part dropped half-way lets go of its file.
        g.write_into(std::fs::File::create(dir.join("dropped")).unwrap());
        g.push(&columns, &extra, &records[..n.min(9)]).unwrap();
        g.clear();
        let part = g.finish(&table, &columns, "hyq").unwrap();
        assert!(
            part.bytes().is_some(),
            "{n} rows: the next part is in memory"
        );
    }
    // Limit cycles: solved orbits and their stability.
    let columns = cycles_columns();
    let s = schema(&columns);
    let table = Table::new(&s, meta).unwrap();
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
    let rows: Vec<_> = records.iter().collect();
    let nan = |_: &legfeas::exec::CycleRecord, _: usize| f64::NAN;
    let ours = write(&table, &columns, "hyq_bounding", &nan, &records, 3).unwrap();
    let theirs = reference::part(
        &s,
        table.props(),
        &columns,
        "hyq_bounding",
        &nan,
        &rows,
        &[22],
    );
    let (a, b) = (read_part(&ours), read_part(&theirs));
    assert_eq!(a.0, b.0, "limit cycles: the schemas");
    assert_eq!(
        a.1.iter().map(|b| b.num_rows()).sum::<usize>(),
        records.len()
    );
    assert!(ours == theirs, "limit cycles: the bytes differ");
}
