//! One part file: a table's records gathered into column buffers as each chunk finishes
//! ([`Gathered`]), then encoded column by column with the Parquet crate's typed column
//! writers (no Arrow arrays in between), a row group whenever the buffers hold
//! [`ROW_GROUP_BYTES`]. The float and string columns (the lists of vertices, three quarters
//! of a part's bytes, the scalar floats, the names and statuses) are encoded by
//! `store::leaf` into the same bytes without the column writer's copies; the integers and
//! booleans go through the crate's.
//!
//! The schema (the Parquet schema converted from [`super::schema::schema`], with the Arrow
//! schema in the footer as `ArrowWriter` stores it) and the encodings are the dataset's, so a
//! part reads back exactly as if `ArrowWriter` had written the records as Arrow arrays, a
//! row group at the same rows (a test builds those arrays independently and compares the
//! two files). A chunk's rows are gathered while they are in cache and its records dropped
//! then, so the write makes no pass through a group's records per column and a thread holds
//! no records beyond its chunk; the row groups bound the buffers, so that a long part reuses
//! the same memory rather than touching fresh pages (benches/README, sessions 14 and 15). A
//! column that holds one value over a row group (a sweep's fixed inputs, the nulls of the
//! columns other analyses fill) is kept as that value and its count, and written out only
//! at the encoding (`Seq`). The buffers are a thread's, kept from part to part. A run's part
//! goes to its staging file as it is encoded, through a buffer of [`OUT_BYTES`]
//! ([`Gathered::write_into`]); without a file, it is encoded into memory.

use super::leaf;
use super::schema::{Column, Get};
use parquet::basic::{Compression, Encoding, Type as Physical};
use parquet::column::writer::ColumnWriter;
use parquet::data_type::ByteArray;
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::file::writer::{SerializedColumnWriter, SerializedFileWriter};
use parquet::schema::types::{ColumnDescPtr, SchemaDescPtr, SchemaDescriptor, TypePtr};
use std::io::Write;
use std::sync::Arc;

/// A table's Parquet schema and encoding, computed once per dataset.
pub struct Table {
    /// The Parquet schema of the table's Arrow schema.
    root: TypePtr,
    /// Its leaves.
    leaves: SchemaDescPtr,
    /// With the dataset's key-value metadata and the encoded Arrow schema.
    props: Arc<WriterProperties>,
}

impl Table {
    /// The table of `schema`, its parts encoded the one way: the float columns in
    /// `BYTE_STREAM_SPLIT` (the bytes of each value grouped by position, so that the
    /// compressor finds the signs and exponents shared by neighbouring rows), compressed
    /// with LZ4 (`LZ4_RAW`) but for the vertex lists, no dictionaries (the columns are mostly
    /// distinct floats), statistics per column chunk for the scalar columns (what readers
    /// prune on; page-level ones cost more than they save on parts of a few thousand rows;
    /// none for the vertex lists). On the sweep benchmark LZ4 with the byte streams is as
    /// compact as zstd level 1 on plain floats and takes half the instructions to write
    /// (benches/README, session 11). The vertex lists (three quarters of a part's bytes) are
    /// not compressed: five of their eight byte streams are the mantissas' noise, and LZ4
    /// took a tenth of the engine's instructions (0.5 % of the compute on the 2 000-region
    /// sweep) to save a quarter of the file (benches/README, session 21). Parts written with
    /// zstd or with compressed vertex lists by earlier versions still read.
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
                b = b.set_column_compression(c.path().clone(), Compression::UNCOMPRESSED);
                b = b.set_column_statistics_enabled(c.path().clone(), EnabledStatistics::None);
            }
        }
        let mut props = b.build();
        // As `ArrowWriter` does: the Arrow types in the footer, for readers that map back.
        parquet::arrow::add_encoded_arrow_schema_to_metadata(schema, &mut props);
        Ok(Table {
            root: parquet_schema.root_schema_ptr(),
            leaves: Arc::new(SchemaDescriptor::new(parquet_schema.root_schema_ptr())),
            props: Arc::new(props),
        })
    }

    /// The `k` leaves from leaf `first`, if they have the maximum levels `levels` (definition,
    /// repetition) and [`leaf::fits`] writes them.
    fn own_leaves(&self, first: usize, k: usize, levels: (i16, i16)) -> Option<Vec<ColumnDescPtr>> {
        if first + k > self.leaves.num_columns() {
            return None;
        }
        let leaves: Vec<_> = (first..first + k).map(|i| self.leaves.column(i)).collect();
        let levelled = leaves
            .iter()
            .all(|d| (d.max_def_level(), d.max_rep_level()) == levels);
        (levelled && leaf::fits(&self.props, &leaves)).then_some(leaves)
    }

    /// The writer properties of the table's parts (the metadata and encodings).
    pub fn props(&self) -> &WriterProperties {
        &self.props
    }
}

/// The values of one column, gathered.
enum Buf {
    I64(Seq<i64>),
    I32(Seq<i32>),
    F64(Seq<f64>),
    Bool(Seq<bool>),
    /// With the last string's buffer: repeated values (an analysis, a status) share one
    /// buffer rather than each copying it.
    Bytes(Strings),
    /// The model name, the same on every row: written out at the encoding.
    Model,
    /// The two leaves of a list of pairs (their levels are the column's).
    Pairs(Vec<f64>, Vec<f64>),
}

/// A column's values or levels, gathered: while they are all the same, the one value and
/// its count; once a second value comes, every value. Most of a sweep's columns hold one
/// value over a row group (its fixed inputs, the nulls of the columns other analyses fill,
/// the definition levels of lists that are never empty), and a run of one takes no memory:
/// it is written out when the row group is encoded, into a buffer kept for that
/// ([`Runs`]). On the 2 000-region sweep this leaves 19 of the 33 float columns and most
/// levels unwritten until the encoding (benches/README, session 18).
struct Seq<T> {
    /// Every value, once there were two; empty during a run. Its memory is kept.
    all: Vec<T>,
    /// The run: its value and count (none: no value, or `all`).
    run: Option<(T, usize)>,
}

/// Values compared as stored (floats by their bits: a NaN is its own run, ±0 two).
trait Same: Copy {
    fn same(self, other: Self) -> bool;
}

impl Same for f64 {
    fn same(self, other: f64) -> bool {
        self.to_bits() == other.to_bits()
    }
}

macro_rules! same_by_eq {
    ($($t:ty),*) => {$(
        impl Same for $t {
            fn same(self, other: $t) -> bool {
                self == other
            }
        }
    )*};
}
same_by_eq!(i16, i32, i64, bool);

impl<T: Same> Seq<T> {
    fn new() -> Seq<T> {
        Seq {
            all: Vec::new(),
            run: None,
        }
    }

    fn len(&self) -> usize {
        self.run.map_or(self.all.len(), |(_, n)| n)
    }

    #[inline]
    fn push(&mut self, x: T) {
        self.push_n(x, 1);
    }

    /// Appends `k` copies of `x`.
    #[inline]
    fn push_n(&mut self, x: T, k: usize) {
        if k == 0 {
            return;
        }
        match &mut self.run {
            Some((v, n)) if v.same(x) => *n += k,
            Some((v, n)) => {
                let (v, n) = (*v, *n);
                self.run = None;
                self.all.reserve(n + k);
                self.all.extend(std::iter::repeat_n(v, n));
                self.all.extend(std::iter::repeat_n(x, k));
            }
            None if self.all.is_empty() => self.run = Some((x, k)),
            None => self.all.extend(std::iter::repeat_n(x, k)),
        }
    }

    /// Room for `extra` more values, if they are stored (not a run's).
    fn reserve(&mut self, extra: usize) {
        if self.run.is_none() {
            self.all.reserve(extra);
        }
    }

    /// Empties it, keeping the memory.
    fn clear(&mut self) {
        self.all.clear();
        self.run = None;
    }

    /// The values: a run's written out into `out`.
    fn values<'a>(&'a self, out: &'a mut Vec<T>) -> &'a [T] {
        match self.run {
            Some((v, n)) => {
                out.clear();
                out.resize(n, v);
                out
            }
            None => &self.all,
        }
    }
}

/// A string column's values ([`Seq`], with the last string's buffer shared by its repeats).
struct Strings {
    all: Vec<ByteArray>,
    run: Option<(ByteArray, usize)>,
    last: Option<ByteArray>,
}

impl Strings {
    fn len(&self) -> usize {
        self.run.as_ref().map_or(self.all.len(), |(_, n)| *n)
    }

    fn push(&mut self, x: &str) {
        match &mut self.run {
            Some((b, n)) if b.data() == x.as_bytes() => *n += 1,
            Some(_) => {
                let (b, n) = self.run.take().expect("a run");
                self.all.extend(std::iter::repeat_n(b.clone(), n));
                self.last = Some(b);
                self.push_one(x);
            }
            None if self.all.is_empty() => {
                self.run = Some((ByteArray::from(x.as_bytes().to_vec()), 1));
            }
            None => self.push_one(x),
        }
    }

    fn push_one(&mut self, x: &str) {
        let b = match &self.last {
            Some(b) if b.data() == x.as_bytes() => b.clone(),
            _ => self
                .last
                .insert(ByteArray::from(x.as_bytes().to_vec()))
                .clone(),
        };
        self.all.push(b);
    }

    fn clear(&mut self) {
        self.all.clear();
        self.run = None;
    }

    fn values<'a>(&'a self, out: &'a mut Vec<ByteArray>) -> &'a [ByteArray] {
        match &self.run {
            Some((b, n)) => {
                out.clear();
                out.resize(*n, b.clone());
                out
            }
            None => &self.all,
        }
    }
}

/// The buffers runs are written out into at the encoding, one column at a time: a row
/// group's rows of one column at most.
#[derive(Default)]
struct Runs {
    f64: Vec<f64>,
    i64: Vec<i64>,
    i32: Vec<i32>,
    bool: Vec<bool>,
    bytes: Vec<ByteArray>,
    def: Vec<i16>,
}

/// One column: its values and levels.
struct Gather {
    buf: Buf,
    def: Seq<i16>,
    rep: Vec<i16>,
}

impl Gather {
    /// Bytes of the values and levels gathered, as if every value were stored (so that
    /// row groups are cut at the same rows whatever the columns hold).
    fn bytes(&self) -> usize {
        let values = match &self.buf {
            Buf::I64(v) => 8 * v.len(),
            Buf::I32(v) => 4 * v.len(),
            Buf::F64(v) => 8 * v.len(),
            Buf::Bool(v) => v.len(),
            // (The strings' buffers are shared by their repeats.)
            Buf::Bytes(v) => std::mem::size_of::<ByteArray>() * v.len(),
            Buf::Model => 0,
            Buf::Pairs(a, b) => 8 * (a.len() + b.len()),
        };
        values + 2 * (self.def.len() + self.rep.len())
    }
}

/// Values gathered before they are encoded as a row group (bytes of the buffers' values and
/// levels): enough rows (a few thousand feasible regions) that a row group's fixed cost (its
/// column chunks' entries in the footer, ~4 kB) is a few tenths of a percent of its bytes,
/// and few enough that the buffers stay a few MB however long the part.
pub const ROW_GROUP_BYTES: usize = 4 << 20;

/// A part's rows as columns: the values and levels of every column, gathered chunk by chunk
/// as the chunks finish (while their records are in cache, and so that the records are
/// freed at once), encoded as a row group of the part when [`Gathered::full`], and the part
/// finished by [`Gathered::finish`]. The buffers are kept from row group to row group and
/// from part to part.
pub struct Gathered {
    columns: Vec<Gather>,
    /// Rows in the buffers.
    rows: usize,
    /// Rows in the row groups encoded so far.
    encoded: usize,
    /// The part, while it has row groups.
    file: Option<SerializedFileWriter<PartOut>>,
    /// The file the next part goes to ([`Gathered::write_into`]).
    dest: Option<std::fs::File>,
    /// The last part's bytes in memory (or an empty buffer with their capacity).
    out: Vec<u8>,
    /// The float and string columns' encoder's buffers (`store::leaf`).
    leaf: leaf::Scratch,
    /// The runs written out at the encoding.
    runs: Runs,
}

impl Gathered {
    /// Empty buffers for `columns`.
    pub fn new<R>(columns: &[Column<R>]) -> Gathered {
        let columns = columns
            .iter()
            .map(|c| Gather {
                buf: match &c.get {
                    Get::U64(_) => Buf::I64(Seq::new()),
                    Get::U32(_) => Buf::I32(Seq::new()),
                    Get::F64(_) | Get::Extra(_) => Buf::F64(Seq::new()),
                    Get::Bool(_) => Buf::Bool(Seq::new()),
                    Get::Str(_) => Buf::Bytes(Strings {
                        all: Vec::new(),
                        run: None,
                        last: None,
                    }),
                    Get::Model => Buf::Model,
                    Get::Pairs(..) => Buf::Pairs(Vec::new(), Vec::new()),
                },
                def: Seq::new(),
                rep: Vec::new(),
            })
            .collect();
        Gathered {
            columns,
            rows: 0,
            encoded: 0,
            file: None,
            dest: None,
            out: Vec::new(),
            leaf: leaf::Scratch::default(),
            runs: Runs::default(),
        }
    }

    /// Rows of the part so far: encoded and in the buffers.
    pub fn rows(&self) -> usize {
        self.encoded + self.rows
    }

    /// Bytes of the values and levels in the buffers.
    fn bytes(&self) -> usize {
        self.columns.iter().map(Gather::bytes).sum()
    }

    /// The buffers hold a row group's worth ([`ROW_GROUP_BYTES`]).
    pub fn full(&self) -> bool {
        self.bytes() >= ROW_GROUP_BYTES
    }

    /// After a row group's first chunk: room in each buffer for a row group's worth of
    /// rows like the chunk's, so that the buffers do not grow by doubling, each doubling a
    /// copy of what the buffer holds. The room is address space until it is written. On the
    /// 2 000-region sweep this took 2.0 M of the gather's 7.3 M instructions, and 200 of
    /// its 650 page faults (the Parquet writer, no longer handed the blocks the copies
    /// freed, takes most of those back: benches/README, session 16). Buffers kept from an
    /// earlier row group have the room already.
    fn reserve_row_group(&mut self) {
        let bytes = self.bytes();
        if bytes == 0 {
            return;
        }
        // A quarter over the row group: the chunk that fills it lands in the room too.
        let scale = (ROW_GROUP_BYTES + ROW_GROUP_BYTES / 4) / bytes;
        if scale < 2 {
            return;
        }
        for g in &mut self.columns {
            let extra = |len: usize| len * (scale - 1);
            match &mut g.buf {
                Buf::I64(v) => v.reserve(extra(v.len())),
                Buf::I32(v) => v.reserve(extra(v.len())),
                Buf::F64(v) => v.reserve(extra(v.len())),
                Buf::Bool(v) => v.reserve(extra(v.len())),
                Buf::Bytes(v) => {
                    if v.run.is_none() {
                        v.all.reserve(extra(v.all.len()));
                    }
                }
                Buf::Model => {}
                Buf::Pairs(a, b) => {
                    a.reserve(extra(a.len()));
                    b.reserve(extra(b.len()));
                }
            }
            g.def.reserve(extra(g.def.len()));
            g.rep.reserve(extra(g.rep.len()));
        }
    }

    /// Appends `rows` (the columns must be those of [`Gathered::new`]). An error (a null in
    /// a required column: a getter's bug) leaves the buffers part-filled: the caller drops
    /// the part ([`Gathered::clear`]).
    pub fn push<R>(
        &mut self,
        columns: &[Column<R>],
        extra: &dyn Fn(&R, usize) -> f64,
        rows: &[R],
    ) -> Result<(), ParquetError> {
        if columns.len() != self.columns.len() {
            return Err(general("(all)", "not the columns of the gathered part"));
        }
        for (c, g) in columns.iter().zip(&mut self.columns) {
            let (name, nullable) = (c.name.as_str(), c.nullable);
            match (&c.get, &mut g.buf) {
                (Get::U64(f), Buf::I64(v)) => {
                    for r in rows {
                        v.push(f(r) as i64);
                    }
                    if nullable {
                        g.def.push_n(1, rows.len());
                    }
                }
                (Get::U32(f), Buf::I32(v)) => {
                    for r in rows {
                        let x = f(r);
                        if let Some(x) = x {
                            v.push(x as i32);
                        }
                        if !(x.is_some() || nullable) {
                            return Err(general(name, "a null in a column that holds none"));
                        }
                        if nullable {
                            g.def.push(x.is_some() as i16);
                        }
                    }
                }
                (Get::F64(f), Buf::F64(v)) => {
                    f64_values(v, &mut g.def, nullable, rows.iter().map(f))
                }
                (Get::Extra(k), Buf::F64(v)) => {
                    let xs = rows.iter().map(|r| Some(extra(r, *k)));
                    f64_values(v, &mut g.def, nullable, xs)
                }
                (Get::Bool(f), Buf::Bool(v)) => {
                    for r in rows {
                        v.push(f(r));
                    }
                    if nullable {
                        g.def.push_n(1, rows.len());
                    }
                }
                (Get::Str(f), Buf::Bytes(v)) => {
                    for r in rows {
                        let x = f(r);
                        if !(x.is_some() || nullable) {
                            return Err(general(name, "a null in a column that holds none"));
                        }
                        if nullable {
                            g.def.push(x.is_some() as i16);
                        }
                        if let Some(x) = x {
                            v.push(x);
                        }
                    }
                }
                (Get::Model, Buf::Model) => {
                    if nullable {
                        g.def.push_n(1, rows.len());
                    }
                }
                (Get::Pairs(f, _), Buf::Pairs(a, b)) => {
                    // A list of required pairs: an empty list is one level below its
                    // elements.
                    let max_def = nullable as i16 + 1;
                    for r in rows {
                        let list = f(r);
                        if list.is_empty() {
                            g.def.push(max_def - 1);
                            g.rep.push(0);
                            continue;
                        }
                        g.def.push_n(max_def, list.len());
                        g.rep.push(0);
                        g.rep.resize(g.rep.len() + list.len() - 1, 1);
                        a.extend(list.iter().map(|p| p[0]));
                        b.extend(list.iter().map(|p| p[1]));
                    }
                }
                _ => return Err(general(name, "not the column of the gathered part")),
            }
        }
        let first = self.rows == 0;
        self.rows += rows.len();
        if first {
            self.reserve_row_group();
        }
        Ok(())
    }

    /// Appends `rows` ([`Gathered::push`]) and encodes the buffers as a row group once
    /// they are [`Gathered::full`]: what a run does with each chunk.
    pub fn append<R>(
        &mut self,
        table: &Table,
        columns: &[Column<R>],
        model: &str,
        extra: &dyn Fn(&R, usize) -> f64,
        rows: &[R],
    ) -> Result<(), ParquetError> {
        self.push(columns, extra, rows)?;
        if self.full() {
            self.end_row_group(table, columns, model)?;
        }
        Ok(())
    }

    /// Empties every buffer, keeping its memory.
    fn clear_buffers(&mut self) {
        for g in &mut self.columns {
            match &mut g.buf {
                Buf::I64(v) => v.clear(),
                Buf::I32(v) => v.clear(),
                Buf::F64(v) => v.clear(),
                Buf::Bool(v) => v.clear(),
                Buf::Bytes(v) => v.clear(),
                Buf::Model => {}
                Buf::Pairs(a, b) => {
                    a.clear();
                    b.clear();
                }
            }
            g.def.clear();
            g.rep.clear();
        }
        self.rows = 0;
    }

    /// Drops the part in progress (its row groups and the rows gathered), and the file it
    /// was to be written to (the caller removes it), keeping the buffers' memory.
    pub fn clear(&mut self) {
        self.clear_buffers();
        self.dest = None;
        if let Some(mut f) = self.file.take() {
            // (Not finished: its bytes are only a buffer to reuse.)
            let out = f.inner_mut();
            out.file = None;
            self.out = std::mem::take(&mut out.buf);
            self.out.clear();
        }
        self.encoded = 0;
    }

    /// Writes the part in progress, or the next part, to `file` as it is encoded (through
    /// a buffer of [`OUT_BYTES`]), rather than into memory: [`Gathered::finish`] returns
    /// the file, its bytes all written but not synced.
    pub fn write_into(&mut self, file: std::fs::File) {
        match &mut self.file {
            Some(f) => f.inner_mut().file = Some(file),
            None => self.dest = Some(file),
        }
    }

    /// Encodes the rows gathered as a row group of the part (none if no row is gathered).
    /// An error drops the part.
    pub fn end_row_group<R>(
        &mut self,
        table: &Table,
        columns: &[Column<R>],
        model: &str,
    ) -> Result<(), ParquetError> {
        let r = self.encode_row_group(table, columns, model);
        if r.is_err() {
            self.clear();
        }
        r
    }

    /// The part: the rows gathered as its last row group and the footer, in memory or in
    /// the file given to [`Gathered::write_into`]. The part is done (the next push starts
    /// another); an error drops it.
    pub fn finish<R>(
        &mut self,
        table: &Table,
        columns: &[Column<R>],
        model: &str,
    ) -> Result<Part<'_>, ParquetError> {
        self.end_row_group(table, columns, model)?;
        let file = match self.file.take() {
            Some(f) => f,
            // As `ArrowWriter`: a part without rows has no row group.
            None => self.open(table)?,
        };
        self.encoded = 0;
        let r = file.into_inner().and_then(|mut out| {
            let file = out.file.take();
            if let Some(mut f) = file.as_ref() {
                f.write_all(&out.buf)?;
                out.buf.clear();
            }
            self.out = out.buf;
            Ok(file)
        });
        match r {
            Ok(Some(file)) => Ok(Part::File(file)),
            Ok(None) => Ok(Part::Bytes(&self.out)),
            Err(e) => {
                self.clear();
                Err(e)
            }
        }
    }

    fn open(&mut self, table: &Table) -> Result<SerializedFileWriter<PartOut>, ParquetError> {
        let mut buf = std::mem::take(&mut self.out);
        buf.clear();
        let file = self.dest.take();
        // Room for the first row group's encoding, which is smaller than its values (or
        // for what is held before a write to the file).
        buf.reserve(match file {
            None => self.bytes() + (64 << 10),
            Some(_) => OUT_BYTES,
        });
        let out = PartOut { buf, file };
        SerializedFileWriter::new(out, table.root.clone(), table.props.clone())
    }

    fn encode_row_group<R>(
        &mut self,
        table: &Table,
        columns: &[Column<R>],
        model: &str,
    ) -> Result<(), ParquetError> {
        if self.rows == 0 {
            return Ok(());
        }
        if columns.len() != self.columns.len() {
            return Err(general("(all)", "not the columns of the gathered part"));
        }
        if self.file.is_none() {
            self.file = Some(self.open(table)?);
        }
        let file = self.file.as_mut().expect("opened above");
        let mut group = file.next_row_group()?;
        // The Parquet leaf of the column's (first) values.
        let mut leaf_at = 0;
        for (c, g) in columns.iter().zip(&mut self.columns) {
            let name = c.name.as_str();
            // A list of pairs is two leaves, repeated; any other column one. The maximum
            // levels (definition, repetition) of the column's leaves.
            let is_list = matches!(g.buf, Buf::Pairs(..));
            let (first_leaf, k) = (leaf_at, 1 + is_list as usize);
            leaf_at += k;
            let levels = (c.nullable as i16 + is_list as i16, is_list as i16);
            // The float and string columns (the vertex lists, most of a part's bytes, the
            // scalar floats, the names and statuses) by the leaf encoder when the table's
            // properties for them are the ones it writes and it takes the strings; integers
            // and booleans by the crate's column writer.
            let runs = &mut self.runs;
            let def = g.def.values(&mut runs.def);
            let none = leaf::Values::F64(&[]);
            let own = match &g.buf {
                Buf::Pairs(a, b) => Some([leaf::Values::F64(a), leaf::Values::F64(b)]),
                Buf::F64(v) => Some([leaf::Values::F64(v.values(&mut runs.f64)), none]),
                Buf::Bytes(v) => Some([
                    match &v.run {
                        Some((b, n)) => leaf::Values::Repeated(b.data(), *n),
                        None => leaf::Values::Bytes(&v.all),
                    },
                    none,
                ]),
                Buf::Model => Some([leaf::Values::Repeated(model.as_bytes(), self.rows), none]),
                _ => None,
            };
            // (`write_leaves` says whether it took the strings, having written nothing if not.)
            let leaves = own
                .as_ref()
                .and_then(|_| table.own_leaves(first_leaf, k, levels));
            if let (Some(values), Some(leaves)) = (&own, leaves) {
                let (values, rows) = (&values[..k], self.rows);
                let s = &mut self.leaf;
                let written = leaf::write_leaves(
                    &mut group,
                    &leaves,
                    &table.props,
                    values,
                    def,
                    &g.rep,
                    rows,
                    s,
                )?;
                if written {
                    continue;
                }
            }
            let mut col = group
                .next_column()?
                .ok_or_else(|| general(name, "not in the Parquet schema"))?;
            let (max_def, max_rep) = {
                let d = descriptor(&mut col);
                (d.max_def_level(), d.max_rep_level())
            };
            if (max_def, max_rep) != levels {
                return Err(general(
                    name,
                    format!("levels ({max_def}, {max_rep}) in the Parquet schema, not the table's"),
                ));
            }
            let values = match &g.buf {
                Buf::I64(v) => Values::I64(v.values(&mut runs.i64)),
                Buf::I32(v) => Values::I32(v.values(&mut runs.i32)),
                Buf::F64(v) => Values::F64(v.values(&mut runs.f64)),
                Buf::Bool(v) => Values::Bool(v.values(&mut runs.bool)),
                Buf::Bytes(v) => Values::Bytes(v.values(&mut runs.bytes)),
                Buf::Model => {
                    runs.bytes.clear();
                    let b = ByteArray::from(model.as_bytes().to_vec());
                    runs.bytes.resize(self.rows, b);
                    Values::Bytes(&runs.bytes)
                }
                Buf::Pairs(a, b) => {
                    put(&mut col, name, Values::F64(a), def, &g.rep)?;
                    col.close()?;
                    col = group
                        .next_column()?
                        .ok_or_else(|| general(name, "no second leaf in the Parquet schema"))?;
                    Values::F64(b)
                }
            };
            put(&mut col, name, values, def, &g.rep)?;
            col.close()?;
        }
        if group.next_column()?.is_some() {
            return Err(ParquetError::General(
                "the Parquet schema has more columns than the table".into(),
            ));
        }
        group.close()?;
        self.encoded += self.rows;
        self.clear_buffers();
        Ok(())
    }
}

/// The part of `rows`, gathered and cut into row groups as a run's chunks of
/// `chunk` rows would be: [`Gathered`] in one go.
pub fn write<R>(
    table: &Table,
    columns: &[Column<R>],
    model: &str,
    extra: &dyn Fn(&R, usize) -> f64,
    rows: &[R],
    chunk: usize,
) -> Result<Vec<u8>, ParquetError> {
    let mut g = Gathered::new(columns);
    for piece in rows.chunks(chunk.max(1)) {
        g.append(table, columns, model, extra, piece)?;
    }
    g.finish(table, columns, model)?;
    Ok(std::mem::take(&mut g.out))
}

/// A finished part ([`Gathered::finish`]).
pub enum Part<'a> {
    /// Its bytes.
    Bytes(&'a [u8]),
    /// The file it was written to ([`Gathered::write_into`]), not synced.
    File(std::fs::File),
}

impl<'a> Part<'a> {
    /// Its bytes, if they are in memory.
    pub fn bytes(self) -> Option<&'a [u8]> {
        match self {
            Part::Bytes(b) => Some(b),
            Part::File(_) => None,
        }
    }
}

/// What a part written to a file holds in memory at most: column chunks of more are
/// written to the file as they come.
pub const OUT_BYTES: usize = 64 << 10;

/// A part's bytes as they are encoded: all of them in memory, or on to a file through a
/// buffer of [`OUT_BYTES`], so that a part's memory is that buffer however long the part
/// (and no fresh pages hold a copy of what the file holds: benches/README, session 19).
struct PartOut {
    buf: Vec<u8>,
    file: Option<std::fs::File>,
}

impl Write for PartOut {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        if let Some(mut f) = self.file.as_ref() {
            if self.buf.len() + b.len() > OUT_BYTES {
                f.write_all(&self.buf)?;
                self.buf.clear();
                if b.len() >= OUT_BYTES {
                    f.write_all(b)?;
                    return Ok(b.len());
                }
            }
        }
        self.buf.extend_from_slice(b);
        Ok(b.len())
    }

    /// Nothing: the Parquet writer flushes after each column chunk, and the buffer is
    /// written when full and at the part's end.
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// A float column's values: a nullable column holds its finite values (a non-finite one is
/// a null), a required one every value (a missing one as NaN).
fn f64_values(
    v: &mut Seq<f64>,
    def: &mut Seq<i16>,
    nullable: bool,
    xs: impl ExactSizeIterator<Item = Option<f64>>,
) {
    if nullable {
        for x in xs {
            let x = x.filter(|x| x.is_finite());
            def.push(x.is_some() as i16);
            if let Some(x) = x {
                v.push(x);
            }
        }
    } else {
        for x in xs {
            v.push(x.unwrap_or(f64::NAN));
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::borrow::Cow;

    struct Rec {
        id: u64,
        x: Option<f64>,
        pts: Vec<[f64; 2]>,
    }

    fn columns() -> Vec<Column<Rec>> {
        let c = |name: &str, nullable, get| Column {
            name: name.to_string(),
            nullable,
            doc: "",
            get,
        };
        vec![
            c("id", false, Get::U64(|r: &Rec| r.id)),
            c("x", true, Get::F64(|r: &Rec| r.x)),
            c(
                "pts",
                false,
                Get::Pairs(|r: &Rec| Cow::Borrowed(&r.pts), ["a", "b"]),
            ),
        ]
    }

    fn recs(from: u64, n: u64) -> Vec<Rec> {
        (from..from + n)
            .map(|i| Rec {
                id: i,
                x: (i % 3 != 0).then_some(i as f64),
                pts: vec![[i as f64, 1.0]; (i % 5) as usize + 10],
            })
            .collect()
    }

    /// Where each buffer's values and levels are.
    fn addresses(g: &Gathered) -> Vec<usize> {
        let mut a = Vec::new();
        for c in &g.columns {
            match &c.buf {
                Buf::I64(v) => a.push(v.all.as_ptr() as usize),
                Buf::F64(v) => a.push(v.all.as_ptr() as usize),
                Buf::Pairs(x, y) => a.extend([x.as_ptr() as usize, y.as_ptr() as usize]),
                _ => unreachable!("not among the test's columns"),
            }
            a.extend([c.def.all.as_ptr() as usize, c.rep.as_ptr() as usize]);
        }
        a
    }

    /// A column gathered as a run, then as values, is what a plain vector of the same
    /// pushes holds: floats by their bits (NaNs and signed zeros apart), runs broken at
    /// their first value, their last, and by pushes of several copies or none.
    #[test]
    fn a_seq_holds_what_was_pushed() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move |n: u64| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 33) % n
        };
        let kinds = [0.0, -0.0, f64::NAN, -f64::NAN, 1.5];
        let mut out = Vec::new();
        for case in 0..300 {
            let mut seq = Seq::new();
            let mut plain: Vec<f64> = Vec::new();
            let mut x = kinds[next(5) as usize];
            for _ in 0..case % 37 {
                if next(4) == 0 {
                    x = kinds[next(5) as usize];
                }
                let k = next(4) as usize;
                seq.push_n(x, k);
                plain.extend(std::iter::repeat_n(x, k));
                assert_eq!(seq.len(), plain.len());
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(seq.values(&mut out)), bits(&plain), "case {case}");
                // One value so far: no memory written.
                let one = plain.iter().all(|y| y.to_bits() == plain[0].to_bits());
                assert_eq!(seq.all.is_empty(), one, "case {case}");
            }
            seq.clear();
            assert_eq!(seq.len(), 0);
            assert!(seq.values(&mut out).is_empty());
        }
    }

    /// The room made after a row group's first chunk holds the rest of the row group, the
    /// chunk that fills it included: no buffer moves (grows by copying) on the way.
    #[test]
    fn a_row_group_fills_its_buffers_without_moving_them() {
        let columns = columns();
        let mut g = Gathered::new(&columns);
        let extra = |_: &Rec, _: usize| f64::NAN;
        g.push(&columns, &extra, &recs(0, 8)).unwrap();
        let at = addresses(&g);
        let mut pushed = 8;
        while !g.full() {
            g.push(&columns, &extra, &recs(pushed, 8)).unwrap();
            pushed += 8;
            assert_eq!(addresses(&g), at, "after {pushed} rows");
        }
        // (About 4 MiB of rows of a few hundred bytes.)
        assert!(pushed > 10_000, "{pushed} rows");
    }
}
