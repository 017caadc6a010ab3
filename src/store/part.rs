//! One part file, written by the parquet crate's `ArrowWriter`: a table's records appended
//! chunk by chunk into plain column vectors ([`PartWriter::append`]), which become one
//! `RecordBatch` and one row group whenever they hold [`ROW_GROUP_BYTES`] of values, and at
//! the end. A chunk's rows are gathered while they are in cache and its records dropped
//! then; the row groups bound the memory a long part holds.
//!
//! Each row group is one batch handed to the writer at once, not one batch per chunk: each
//! `write` costs every column a fixed pass through the crate's encoder, which on chunks of a
//! few rows would cost more than the rows' encoding itself.

use super::schema::{Column, Get};
use arrow_array::types::{ArrowPrimitiveType, Float64Type, UInt32Type, UInt64Type};
use arrow_array::{
    ArrayRef, BooleanArray, Float64Array, ListArray, PrimitiveArray, RecordBatch, StringArray,
    StructArray,
};
use arrow_buffer::{NullBufferBuilder, OffsetBuffer};
use arrow_schema::{DataType, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, Encoding, Type as Physical};
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use std::io::Write;
use std::sync::Arc;

/// A table's Arrow schema and writer properties, computed once per dataset.
pub struct Table {
    schema: SchemaRef,
    props: WriterProperties,
}

impl Table {
    /// The table of `schema`, its parts encoded the one way: the float columns in
    /// `BYTE_STREAM_SPLIT` (the bytes of each value grouped by position, so that the
    /// compressor finds the signs and exponents shared by neighbouring rows), compressed
    /// with LZ4 (`LZ4_RAW`) but for the vertex lists, no dictionaries (the columns are mostly
    /// distinct floats), statistics per column chunk for the scalar columns (what readers
    /// prune on; none for the vertex lists). The vertex lists (three quarters of a part's
    /// bytes) are not compressed: five of their eight byte streams are the mantissas' noise,
    /// so LZ4 saves little of them for much of the write's time (benches/README). Parts
    /// written with zstd or with compressed vertex lists by earlier versions still read.
    pub fn new(schema: SchemaRef, meta: Vec<KeyValue>) -> Result<Table, ParquetError> {
        let parquet_schema = parquet::arrow::ArrowSchemaConverter::new().convert(&schema)?;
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
                b = b.set_column_compression(c.path().clone(), Compression::UNCOMPRESSED);
                b = b.set_column_statistics_enabled(c.path().clone(), EnabledStatistics::None);
            }
        }
        Ok(Table {
            schema,
            props: b.build(),
        })
    }
}

/// Values gathered before they are written as a row group (bytes of the values as Arrow
/// stores them: 8 a float or `u64`, 16 a vertex, a string's or a list's offset and its
/// contents): enough rows (a few
/// thousand feasible regions) that a row group's fixed cost (its column chunks' entries in
/// the footer, ~4 kB) is a few tenths of a percent of its bytes, and few enough that the
/// buffers stay a few MB however long the part.
pub const ROW_GROUP_BYTES: usize = 4 << 20;

/// One column's values and validity, gathered in plain vectors (which Arrow's arrays then
/// take over without a copy).
struct Values<T> {
    values: Vec<T>,
    nulls: NullBufferBuilder,
}

impl<T: arrow_buffer::ArrowNativeType> Values<T> {
    fn new() -> Self {
        Values {
            values: Vec::new(),
            nulls: NullBufferBuilder::new(0),
        }
    }

    #[inline]
    fn push(&mut self, v: Option<T>) {
        match v {
            Some(v) => {
                self.values.push(v);
                self.nulls.append_non_null();
            }
            None => {
                self.values.push(T::default());
                self.nulls.append_null();
            }
        }
    }

    fn take<P: ArrowPrimitiveType<Native = T>>(&mut self) -> PrimitiveArray<P> {
        PrimitiveArray::new(std::mem::take(&mut self.values).into(), self.nulls.finish())
    }
}

/// One column's values, gathered.
enum Builder {
    U64(Values<u64>),
    U32(Values<u32>),
    F64(Values<f64>),
    /// The strings' bytes, each row's end offset (after a leading 0), the validity.
    Str(Vec<u8>, Vec<i32>, NullBufferBuilder),
    Bool(Vec<bool>),
    /// The model name, the same on every row: written out when the batch is built.
    Model,
    /// The two fields of a list of pairs, and each row's end offset (after a leading 0).
    Pairs(Vec<f64>, Vec<f64>, Vec<i32>),
}

impl Builder {
    /// Values gathered (a list's vertices).
    fn len(&self) -> usize {
        match self {
            Builder::U64(v) => v.values.len(),
            Builder::U32(v) => v.values.len(),
            Builder::F64(v) => v.values.len(),
            Builder::Str(b, _, _) => b.len(),
            Builder::Bool(v) => v.len(),
            Builder::Model => 0,
            Builder::Pairs(a, _, _) => a.len(),
        }
    }

    /// Room for `scale` times what the column holds.
    fn reserve(&mut self, scale: usize) {
        let n = self.len() * (scale - 1);
        match self {
            Builder::U64(v) => v.values.reserve(n),
            Builder::U32(v) => v.values.reserve(n),
            Builder::F64(v) => v.values.reserve(n),
            Builder::Str(b, o, _) => {
                o.reserve(o.len() * (scale - 1));
                b.reserve(n)
            }
            Builder::Bool(v) => v.reserve(n),
            Builder::Model => {}
            Builder::Pairs(a, b, o) => {
                o.reserve(o.len() * (scale - 1));
                a.reserve(n);
                b.reserve(n);
            }
        }
    }
}

/// Bytes past `i32` offsets: a row group's strings or vertices are far below (the row
/// group is cut at [`ROW_GROUP_BYTES`]), so this is a bug's guard, not a limit.
fn offset(n: usize) -> Result<i32, ParquetError> {
    i32::try_from(n).map_err(|_| ParquetError::General("a row group over 2 GiB".into()))
}

/// A part being written: the writer (its row groups so far) and the rows gathered since.
pub struct PartWriter<W: Write + Send> {
    writer: ArrowWriter<W>,
    schema: SchemaRef,
    builders: Vec<Builder>,
    rows: usize,
    written: usize,
    bytes: usize,
}

impl<W: Write + Send> PartWriter<W> {
    /// A part of `table` with `columns` (those of the table's schema), written to `out`.
    pub fn new<R>(table: &Table, columns: &[Column<R>], out: W) -> Result<Self, ParquetError> {
        if columns.len() != table.schema.fields().len() {
            return Err(ParquetError::General(
                "the columns are not the table's".into(),
            ));
        }
        let builders = columns
            .iter()
            .map(|c| match &c.get {
                Get::U64(_) => Builder::U64(Values::new()),
                Get::U32(_) => Builder::U32(Values::new()),
                Get::Str(_) => Builder::Str(Vec::new(), vec![0], NullBufferBuilder::new(0)),
                Get::F64(_) | Get::Extra(_) => Builder::F64(Values::new()),
                Get::Bool(_) => Builder::Bool(Vec::new()),
                Get::Model => Builder::Model,
                Get::Pairs(..) => Builder::Pairs(Vec::new(), Vec::new(), vec![0]),
            })
            .collect();
        Ok(PartWriter {
            writer: ArrowWriter::try_new(out, table.schema.clone(), Some(table.props.clone()))?,
            schema: table.schema.clone(),
            builders,
            rows: 0,
            written: 0,
            bytes: 0,
        })
    }

    /// Rows of the part so far: written and gathered.
    pub fn rows(&self) -> usize {
        self.written + self.rows
    }

    /// Appends `rows` (`columns` are those of [`PartWriter::new`]; `extra(r, k)` is a row's
    /// `k`-th job parameter), and writes the rows gathered as a row group once they hold
    /// [`ROW_GROUP_BYTES`]. A nullable float column holds null for a missing or non-finite
    /// value; a required one holds the value as computed (missing: NaN).
    pub fn append<R>(
        &mut self,
        columns: &[Column<R>],
        model: &str,
        extra: &dyn Fn(&R, usize) -> f64,
        rows: &[R],
    ) -> Result<(), ParquetError> {
        let mut bytes = 0;
        for (c, b) in columns.iter().zip(&mut self.builders) {
            let float = |v: Option<f64>| {
                if c.nullable {
                    v.filter(|x| x.is_finite())
                } else {
                    Some(v.unwrap_or(f64::NAN))
                }
            };
            match (&c.get, b) {
                (Get::U64(f), Builder::U64(b)) => {
                    rows.iter().for_each(|r| b.push(Some(f(r))));
                    bytes += 8 * rows.len();
                }
                (Get::U32(f), Builder::U32(b)) => {
                    rows.iter().for_each(|r| b.push(f(r)));
                    bytes += 4 * rows.len();
                }
                (Get::Str(f), Builder::Str(data, ends, nulls)) => {
                    for r in rows {
                        let s = f(r);
                        data.extend_from_slice(s.unwrap_or_default().as_bytes());
                        ends.push(offset(data.len())?);
                        nulls.append(s.is_some());
                        bytes += 4 + s.map_or(0, str::len);
                    }
                }
                (Get::F64(f), Builder::F64(b)) => {
                    rows.iter().for_each(|r| b.push(float(f(r))));
                    bytes += 8 * rows.len();
                }
                (Get::Extra(k), Builder::F64(b)) => {
                    rows.iter().for_each(|r| b.push(float(Some(extra(r, *k)))));
                    bytes += 8 * rows.len();
                }
                (Get::Bool(f), Builder::Bool(b)) => {
                    b.extend(rows.iter().map(f));
                    bytes += rows.len();
                }
                (Get::Model, Builder::Model) => bytes += (4 + model.len()) * rows.len(),
                (Get::Pairs(f, _), Builder::Pairs(a, bs, ends)) => {
                    for r in rows {
                        let list = f(r);
                        a.extend(list.iter().map(|p| p[0]));
                        bs.extend(list.iter().map(|p| p[1]));
                        ends.push(offset(a.len())?);
                        bytes += 4 + 16 * list.len();
                    }
                }
                _ => {
                    return Err(ParquetError::General(format!(
                        "{}: not the column of the part",
                        c.name
                    )))
                }
            }
        }
        let first = self.rows == 0;
        self.rows += rows.len();
        self.bytes += bytes;
        if self.bytes >= ROW_GROUP_BYTES {
            self.end_row_group(model)?;
        } else if first && self.bytes > 0 {
            // After a row group's first chunk: room for a row group of rows like it, so
            // that the vectors do not grow by doubling, each doubling a copy into fresh
            // pages (a quarter over: the chunk that fills the row group lands in it too).
            let scale = (ROW_GROUP_BYTES + ROW_GROUP_BYTES / 4) / self.bytes;
            if scale >= 2 {
                self.builders.iter_mut().for_each(|b| b.reserve(scale));
            }
        }
        Ok(())
    }

    /// Writes the rows gathered as a row group (none if there is none).
    pub fn end_row_group(&mut self, model: &str) -> Result<(), ParquetError> {
        if self.rows == 0 {
            return Ok(());
        }
        let n = self.rows;
        let arrays = self
            .builders
            .iter_mut()
            .zip(self.schema.fields())
            .map(|(b, field)| -> Result<ArrayRef, ParquetError> {
                Ok(match b {
                    Builder::U64(v) => Arc::new(v.take::<UInt64Type>()),
                    Builder::U32(v) => Arc::new(v.take::<UInt32Type>()),
                    Builder::F64(v) => Arc::new(v.take::<Float64Type>()),
                    Builder::Str(data, ends, nulls) => {
                        let ends = std::mem::replace(ends, vec![0]);
                        Arc::new(StringArray::try_new(
                            OffsetBuffer::new(ends.into()),
                            std::mem::take(data).into(),
                            nulls.finish(),
                        )?)
                    }
                    Builder::Bool(v) => Arc::new(BooleanArray::from(std::mem::take(v))),
                    Builder::Model => {
                        Arc::new(StringArray::from_iter_values(std::iter::repeat_n(model, n)))
                    }
                    Builder::Pairs(a, bs, ends) => {
                        let DataType::List(item) = field.data_type() else {
                            return Err(ParquetError::General(format!(
                                "{}: not a list column",
                                field.name()
                            )));
                        };
                        let DataType::Struct(fields) = item.data_type() else {
                            return Err(ParquetError::General(format!(
                                "{}: not a list of pairs",
                                field.name()
                            )));
                        };
                        let pair: [ArrayRef; 2] = [
                            Arc::new(Float64Array::from(std::mem::take(a))),
                            Arc::new(Float64Array::from(std::mem::take(bs))),
                        ];
                        let pairs = StructArray::try_new(fields.clone(), pair.into(), None)?;
                        let ends = std::mem::replace(ends, vec![0]);
                        Arc::new(ListArray::try_new(
                            item.clone(),
                            OffsetBuffer::new(ends.into()),
                            Arc::new(pairs),
                            None,
                        )?)
                    }
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        self.rows = 0;
        self.bytes = 0;
        self.written += n;
        let batch = RecordBatch::try_new(self.schema.clone(), arrays)?;
        self.writer.write(&batch)?;
        self.writer.flush()
    }

    /// The part: the rows gathered as its last row group, then the footer. Returns the
    /// output, every byte written to it but not synced.
    pub fn finish(mut self, model: &str) -> Result<W, ParquetError> {
        self.end_row_group(model)?;
        self.writer.into_inner()
    }
}

/// `records` written as a whole part into memory, a row group ended after every
/// `chunk_rows` rows that reach [`ROW_GROUP_BYTES`]: what a run writes of the same rows
/// arriving in chunks of `chunk_rows`.
pub fn write<R>(
    table: &Table,
    columns: &[Column<R>],
    model: &str,
    extra: &dyn Fn(&R, usize) -> f64,
    records: &[R],
    chunk_rows: usize,
) -> Result<Vec<u8>, ParquetError> {
    let mut w = PartWriter::new(table, columns, Vec::new())?;
    for piece in records.chunks(chunk_rows.max(1)) {
        w.append(columns, model, extra, piece)?;
    }
    w.finish(model)
}
