//! One part file: a table's records encoded column by column with the Parquet crate's typed
//! column writers, straight from the records (no Arrow arrays in between).
//!
//! The schema (the Parquet schema converted from [`super::schema::schema`], with the Arrow
//! schema in the footer as `ArrowWriter` stores it) and the encodings are the dataset's, so a
//! part reads back exactly as if `ArrowWriter` had written the records as Arrow arrays (a test
//! builds those arrays independently and compares the two files). Each column's values and
//! levels go to scratch buffers that the next column reuses, and its pages go to the file as
//! they are produced: the write holds one column at a time, not the whole part twice.

use super::schema::{Column, Get};
use parquet::basic::{Compression, Encoding, Type as Physical};
use parquet::column::writer::ColumnWriter;
use parquet::data_type::ByteArray;
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::file::writer::{SerializedColumnWriter, SerializedFileWriter};
use parquet::schema::types::TypePtr;
use std::io::Write;
use std::sync::Arc;

/// A table's Parquet schema and encoding, computed once per dataset.
pub struct Table {
    /// The Parquet schema of the table's Arrow schema.
    root: TypePtr,
    /// With the dataset's key-value metadata and the encoded Arrow schema.
    props: Arc<WriterProperties>,
}

impl Table {
    /// The table of `schema`, its parts encoded the one way: LZ4 (`LZ4_RAW`), no
    /// dictionaries (the columns are mostly distinct floats), statistics per column chunk
    /// for the scalar columns (what readers prune on; page-level ones cost more than they
    /// save on parts of a few thousand rows; none for the vertex lists), and the float
    /// columns in `BYTE_STREAM_SPLIT` (the bytes of each value grouped by position, so that
    /// the compressor finds the signs and exponents shared by neighbouring rows). On the
    /// sweep benchmark this is as compact as zstd level 1 on plain floats and takes half
    /// the instructions to write (benches/README, session 11). Parts written with zstd by
    /// earlier versions still read.
    pub fn new(schema: &arrow_schema::Schema, meta: Vec<KeyValue>) -> Result<Table, ParquetError> {
        let parquet_schema = parquet::arrow::ArrowSchemaConverter::new().convert(schema)?;
        let mut b = WriterProperties::builder()
            .set_compression(Compression::LZ4_RAW)
            .set_created_by(format!("legfeas {}", env!("CARGO_PKG_VERSION")))
            .set_statistics_enabled(EnabledStatistics::Chunk)
            .set_dictionary_enabled(false)
            .set_key_value_metadata(Some(meta));
        for c in parquet_schema.columns() {
            if c.physical_type() == Physical::DOUBLE {
                b = b.set_column_encoding(c.path().clone(), Encoding::BYTE_STREAM_SPLIT);
            }
            if c.path().parts().len() > 1 {
                b = b.set_column_statistics_enabled(c.path().clone(), EnabledStatistics::None);
            }
        }
        let mut props = b.build();
        // As `ArrowWriter` does: the Arrow types in the footer, for readers that map back.
        parquet::arrow::add_encoded_arrow_schema_to_metadata(schema, &mut props);
        Ok(Table {
            root: parquet_schema.root_schema_ptr(),
            props: Arc::new(props),
        })
    }

    /// The writer properties of the table's parts (the metadata and encodings).
    pub fn props(&self) -> &WriterProperties {
        &self.props
    }
}

/// Scratch of one column: its values (one of the typed buffers) and levels.
#[derive(Default)]
struct Scratch<'r> {
    f64s: Vec<f64>,
    f64s_b: Vec<f64>,
    i64s: Vec<i64>,
    i32s: Vec<i32>,
    bools: Vec<bool>,
    bytes: Vec<ByteArray>,
    /// The last string made a `ByteArray`: repeated values (an analysis, a status) share one
    /// buffer rather than each copying it.
    last: Option<(&'r str, ByteArray)>,
    def: Vec<i16>,
    rep: Vec<i16>,
}

impl<'r> Scratch<'r> {
    fn clear(&mut self) {
        self.f64s.clear();
        self.f64s_b.clear();
        self.i64s.clear();
        self.i32s.clear();
        self.bools.clear();
        self.bytes.clear();
        self.def.clear();
        self.rep.clear();
    }

    /// One definition level for a value that is present (or not): nothing for a required
    /// column.
    fn present(&mut self, nullable: bool, yes: bool) {
        if nullable {
            self.def.push(yes as i16);
        }
    }

    /// The level of an optional value, or an error for a null in a required column.
    fn optional(&mut self, column: &str, nullable: bool, yes: bool) -> Result<(), ParquetError> {
        if !(yes || nullable) {
            return Err(general(column, "a null in a column that holds none"));
        }
        self.present(nullable, yes);
        Ok(())
    }

    fn string(&mut self, s: &'r str) -> ByteArray {
        match &self.last {
            Some((l, b)) if *l == s => b.clone(),
            _ => {
                let b = ByteArray::from(s.as_bytes().to_vec());
                self.last = Some((s, b.clone()));
                b
            }
        }
    }
}

/// The typed values of one leaf.
enum Values<'a> {
    F64(&'a [f64]),
    I64(&'a [i64]),
    I32(&'a [i32]),
    Bool(&'a [bool]),
    Bytes(&'a [ByteArray]),
}

fn general(column: &str, what: impl std::fmt::Display) -> ParquetError {
    ParquetError::General(format!("column {column}: {what}"))
}

/// Writes the part of `rows` to `out` and returns it (flushed, not synced).
pub fn write<'r, R, W: Write + Send>(
    out: W,
    table: &Table,
    columns: &[Column<R>],
    model: &str,
    extra: &dyn Fn(&R, usize) -> f64,
    rows: &[&'r R],
) -> Result<W, ParquetError> {
    let mut file = SerializedFileWriter::new(out, table.root.clone(), table.props.clone())?;
    if rows.is_empty() {
        // As `ArrowWriter`: a part without rows has no row group.
        return file.into_inner();
    }
    let mut group = file.next_row_group()?;
    let n = rows.len();
    let mut s = Scratch {
        f64s: Vec::with_capacity(n),
        i64s: Vec::with_capacity(n),
        i32s: Vec::with_capacity(n),
        bools: Vec::with_capacity(n),
        bytes: Vec::with_capacity(n),
        def: Vec::with_capacity(n),
        ..Scratch::default()
    };
    for c in columns {
        s.clear();
        let name = c.name.as_str();
        let mut col = group
            .next_column()?
            .ok_or_else(|| general(name, "not in the Parquet schema"))?;
        let (max_def, max_rep) = {
            let d = descriptor(&mut col);
            (d.max_def_level(), d.max_rep_level())
        };
        let is_list = matches!(c.get, Get::Pairs(..));
        if (max_def, max_rep) != (c.nullable as i16 + is_list as i16, is_list as i16) {
            return Err(general(
                name,
                format!("levels ({max_def}, {max_rep}) in the Parquet schema, not the table's"),
            ));
        }
        let nullable = c.nullable;
        let values = match &c.get {
            Get::U64(g) => {
                for &r in rows {
                    s.i64s.push(g(r) as i64);
                    s.present(nullable, true);
                }
                Values::I64(&s.i64s)
            }
            Get::U32(g) => {
                for &r in rows {
                    let v = g(r);
                    s.optional(name, nullable, v.is_some())?;
                    s.i32s.extend(v.map(|v| v as i32));
                }
                Values::I32(&s.i32s)
            }
            Get::F64(g) => {
                for &r in rows {
                    f64_value(&mut s, nullable, g(r));
                }
                Values::F64(&s.f64s)
            }
            Get::Extra(k) => {
                for &r in rows {
                    f64_value(&mut s, nullable, Some(extra(r, *k)));
                }
                Values::F64(&s.f64s)
            }
            Get::Bool(g) => {
                for &r in rows {
                    s.bools.push(g(r));
                    s.present(nullable, true);
                }
                Values::Bool(&s.bools)
            }
            Get::Str(g) => {
                for &r in rows {
                    let v = g(r);
                    s.optional(name, nullable, v.is_some())?;
                    if let Some(v) = v {
                        let b = s.string(v);
                        s.bytes.push(b);
                    }
                }
                Values::Bytes(&s.bytes)
            }
            Get::Model => {
                let b = ByteArray::from(model.as_bytes().to_vec());
                s.bytes.resize(n, b);
                if nullable {
                    s.def.resize(n, 1);
                }
                Values::Bytes(&s.bytes)
            }
            Get::Pairs(g, _) => {
                // A list of required pairs: an empty list is one level below its elements.
                for &r in rows {
                    let list = g(r);
                    if list.is_empty() {
                        s.def.push(max_def - 1);
                        s.rep.push(0);
                    }
                    for (j, p) in list.iter().enumerate() {
                        s.def.push(max_def);
                        s.rep.push((j > 0) as i16);
                        s.f64s.push(p[0]);
                        s.f64s_b.push(p[1]);
                    }
                }
                put(&mut col, name, Values::F64(&s.f64s), &s.def, &s.rep)?;
                col.close()?;
                col = group
                    .next_column()?
                    .ok_or_else(|| general(name, "no second leaf in the Parquet schema"))?;
                Values::F64(&s.f64s_b)
            }
        };
        put(&mut col, name, values, &s.def, &s.rep)?;
        col.close()?;
    }
    if group.next_column()?.is_some() {
        return Err(ParquetError::General(
            "the Parquet schema has more columns than the table".into(),
        ));
    }
    group.close()?;
    file.into_inner()
}

fn f64_value(s: &mut Scratch, nullable: bool, v: Option<f64>) {
    if nullable {
        let v = v.filter(|x| x.is_finite());
        s.present(true, v.is_some());
        s.f64s.extend(v);
    } else {
        s.f64s.push(v.unwrap_or(f64::NAN));
    }
}

fn descriptor<'c>(
    col: &'c mut SerializedColumnWriter<'_>,
) -> &'c parquet::schema::types::ColumnDescriptor {
    match col.untyped() {
        ColumnWriter::BoolColumnWriter(w) => w.get_descriptor(),
        ColumnWriter::Int32ColumnWriter(w) => w.get_descriptor(),
        ColumnWriter::Int64ColumnWriter(w) => w.get_descriptor(),
        ColumnWriter::Int96ColumnWriter(w) => w.get_descriptor(),
        ColumnWriter::FloatColumnWriter(w) => w.get_descriptor(),
        ColumnWriter::DoubleColumnWriter(w) => w.get_descriptor(),
        ColumnWriter::ByteArrayColumnWriter(w) => w.get_descriptor(),
        ColumnWriter::FixedLenByteArrayColumnWriter(w) => w.get_descriptor(),
    }
}

/// One leaf's values and levels (empty: none) into its column writer.
fn put(
    col: &mut SerializedColumnWriter<'_>,
    name: &str,
    values: Values,
    def: &[i16],
    rep: &[i16],
) -> Result<(), ParquetError> {
    let def = (!def.is_empty()).then_some(def);
    let rep = (!rep.is_empty()).then_some(rep);
    match (col.untyped(), values) {
        (ColumnWriter::DoubleColumnWriter(w), Values::F64(v)) => w.write_batch(v, def, rep),
        (ColumnWriter::Int64ColumnWriter(w), Values::I64(v)) => w.write_batch(v, def, rep),
        (ColumnWriter::Int32ColumnWriter(w), Values::I32(v)) => w.write_batch(v, def, rep),
        (ColumnWriter::BoolColumnWriter(w), Values::Bool(v)) => w.write_batch(v, def, rep),
        (ColumnWriter::ByteArrayColumnWriter(w), Values::Bytes(v)) => w.write_batch(v, def, rep),
        (w, _) => {
            return Err(general(
                name,
                format!(
                    "the Parquet schema's type {:?} is not the table's",
                    physical(w)
                ),
            ))
        }
    }
    .map(|_| ())
}

fn physical(w: &ColumnWriter<'_>) -> Physical {
    match w {
        ColumnWriter::BoolColumnWriter(_) => Physical::BOOLEAN,
        ColumnWriter::Int32ColumnWriter(_) => Physical::INT32,
        ColumnWriter::Int64ColumnWriter(_) => Physical::INT64,
        ColumnWriter::Int96ColumnWriter(_) => Physical::INT96,
        ColumnWriter::FloatColumnWriter(_) => Physical::FLOAT,
        ColumnWriter::DoubleColumnWriter(_) => Physical::DOUBLE,
        ColumnWriter::ByteArrayColumnWriter(_) => Physical::BYTE_ARRAY,
        ColumnWriter::FixedLenByteArrayColumnWriter(_) => Physical::FIXED_LEN_BYTE_ARRAY,
    }
}
