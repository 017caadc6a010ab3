//! The float and string columns of a part (the polygons' vertex coordinates, three quarters
//! of its bytes, the scalar floats, the names and statuses) as column chunks, encoded
//! straight from the gathered values and levels.
//!
//! The bytes are the ones the parquet crate's column writer (60.x, data pages v1) writes for
//! a double leaf (`BYTE_STREAM_SPLIT`) or a string one (`PLAIN`; strings that fit one page
//! and are not truncated in the statistics, [`takes`]) under the table's properties
//! (`LZ4_RAW` or no compression, no dictionary, statistics per column chunk or none): the
//! same page cuts (mini-batches of `write_batch_size` levels, ended at a row in a list, a
//! page ended after the mini-batch that reaches the page's byte or row limit), the same
//! levels (the RLE/bit-packing hybrid, run for run as the crate's encoder decides its runs),
//! the same value streams and LZ4 blocks, the same statistics (extremes in total order
//! without NaNs, null and NaN counts, level histograms, the strings' bytes), and the page
//! headers, column metadata and offset index as the crate's own types build them. What it
//! saves is the crate's copies (the values into the encoder's growing buffer, that buffer
//! into the split streams, levels and streams into the page, the page into a zeroed LZ4
//! output, the output into the page, each in fresh memory) and the second encoding of the
//! levels that the two leaves of a list share: here the levels are encoded once, and the
//! page and the column chunk (which the LZ4 blocks, or the uncompressed pages themselves,
//! are written into) are two buffers kept from part to part. A column of one string is
//! written from that string and its count. The tests
//! `leaves_are_the_bytes_the_crates_column_writer_writes` (pages compressed and not, cut by
//! bytes and by rows; null and empty lists; nulls, signed zeros, infinities and NaNs of both
//! signs; columns of nulls or NaNs only; strings in runs, of one value, of nulls only,
//! distinct, empty and of the longest length taken) and
//! `schema::parts_are_the_files_arrow_writer_writes` hold the bytes to the crate's.
//!
//! [`fits`] says whether the table's properties for a column's leaves are the ones encoded
//! here; any other column goes through the crate's column writer.

use bytes::Bytes;
use parquet::basic::{Compression, Encoding, EncodingMask, PageType, Type as Physical};
use parquet::column::writer::ColumnCloseResult;
use parquet::data_type::ByteArray;
use parquet::errors::ParquetError;
use parquet::file::metadata::{
    ColumnChunkMetaData, LevelHistogram, OffsetIndexBuilder, PageEncodingStats,
};
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterVersion};
use parquet::file::reader::{ChunkReader, Length};
use parquet::file::statistics::{Statistics, ValueStatistics};
use parquet::file::writer::SerializedRowGroupWriter;
use parquet::schema::types::ColumnDescPtr;
use std::io::Write;

/// The buffers kept from column to column and part to part: the pages' cuts and encoded
/// levels (the leaves of a list share them), the page being compressed, and the column
/// chunk (page headers and LZ4 blocks or pages) before it is spliced into the row group.
#[derive(Default)]
pub struct Scratch {
    cuts: Vec<Cut>,
    levels: Vec<u8>,
    page: Vec<u8>,
    chunk: Vec<u8>,
}

/// The values of one leaf: doubles (written `BYTE_STREAM_SPLIT`) or strings (`PLAIN`): each
/// of them, or one string `n` times (a column of one value, as gathered).
#[derive(Clone, Copy)]
pub enum Values<'a> {
    F64(&'a [f64]),
    Bytes(&'a [ByteArray]),
    Repeated(&'a [u8], usize),
}

impl Values<'_> {
    fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::Bytes(v) => v.len(),
            Values::Repeated(_, n) => *n,
        }
    }

    /// Bytes a page holds of values `range`.
    fn size(&self, range: std::ops::Range<usize>) -> usize {
        match self {
            Values::F64(_) => 8 * range.len(),
            Values::Bytes(v) => v[range].iter().map(|b| 4 + b.len()).sum(),
            Values::Repeated(b, _) => (4 + b.len()) * range.len(),
        }
    }

    /// The strings' bytes in values `range` (their lengths not counted).
    fn string_bytes(&self, range: std::ops::Range<usize>) -> i64 {
        match self {
            Values::F64(_) => 0,
            Values::Bytes(v) => v[range].iter().map(|b| b.len() as i64).sum(),
            Values::Repeated(b, _) => (b.len() * range.len()) as i64,
        }
    }

    fn encoding(&self) -> Encoding {
        match self {
            Values::F64(_) => Encoding::BYTE_STREAM_SPLIT,
            Values::Bytes(_) | Values::Repeated(..) => Encoding::PLAIN,
        }
    }

    /// Values `range` as a page holds them, into `out` (of their [`Values::size`]): a
    /// string as its length (4 bytes, little-endian) and its bytes.
    fn encode(&self, out: &mut [u8], range: std::ops::Range<usize>) {
        let mut at = 0;
        let mut put = |b: &[u8]| {
            out[at..at + 4].copy_from_slice(&(b.len() as u32).to_le_bytes());
            out[at + 4..at + 4 + b.len()].copy_from_slice(b);
            at += 4 + b.len();
        };
        match self {
            Values::F64(v) => split_streams(out, &v[range]),
            Values::Bytes(v) => v[range].iter().for_each(|b| put(b.data())),
            Values::Repeated(b, _) => range.for_each(|_| put(b)),
        }
    }

    /// The strings' extremes in byte order (those of doubles are [`min_max`]'s).
    fn string_extremes(&self) -> (Option<ByteArray>, Option<ByteArray>) {
        match self {
            Values::F64(_) => (None, None),
            Values::Bytes(v) => {
                let (mut lo, mut hi) = match v.first() {
                    Some(b) => (b, b),
                    None => return (None, None),
                };
                for b in &v[1..] {
                    // (Repeats share their buffer: most comparisons are of a pointer.)
                    if b.data().as_ptr() == lo.data().as_ptr() && b.len() == lo.len() {
                        continue;
                    }
                    if b.data() < lo.data() {
                        lo = b;
                    }
                    if b.data() > hi.data() {
                        hi = b;
                    }
                }
                (Some(lo.clone()), Some(hi.clone()))
            }
            Values::Repeated(b, n) => {
                let b = (*n > 0).then(|| ByteArray::from(b.to_vec()));
                (b.clone(), b)
            }
        }
    }
}

/// Whether the leaf `descr` (which [`fits`]) is written here with `values`: doubles always;
/// strings when they fit one page by bytes (so that the crate cuts no page, and no
/// mini-batch, by their sizes) and none is longer than the statistics' truncation length.
fn takes(props: &WriterProperties, descr: &ColumnDescPtr, values: &Values) -> bool {
    match values {
        Values::F64(_) => true,
        Values::Bytes(_) | Values::Repeated(..) => {
            let path = descr.path();
            let longest = match values {
                Values::Bytes(v) => v.iter().map(|b| b.len()).max().unwrap_or(0),
                Values::Repeated(b, _) => b.len(),
                Values::F64(_) => 0,
            };
            values.size(0..values.len()) < props.column_data_page_size_limit(path)
                && props
                    .statistics_truncate_length()
                    .is_none_or(|t| longest <= t)
        }
    }
}

/// One page of a column's leaves.
struct Cut {
    /// Its levels (`Scratch::levels`, the repetition and the definition levels encoded).
    levels: std::ops::Range<usize>,
    level_count: usize,
    /// Its values: the first one's index and their count.
    first_value: usize,
    values: usize,
    rows: usize,
}

/// Whether `leaves` (a column's: a list's leaves or one scalar column) are written here
/// under `props`: doubles in `BYTE_STREAM_SPLIT` or strings in `PLAIN` ([`takes`] says which
/// strings), of one type and the same levels, at most one of them repeated (a list), in
/// pages v1 compressed with `LZ4_RAW` or not compressed, with no dictionary,
/// statistics per column chunk or none, an offset index, no encryption, and the same page
/// limits (their pages are cut alike).
pub fn fits(props: &WriterProperties, leaves: &[ColumnDescPtr]) -> bool {
    let Some(first) = leaves.first() else {
        return false;
    };
    let limits = |d: &ColumnDescPtr| {
        (
            props.column_data_page_size_limit(d.path()),
            props.column_data_page_row_count_limit(d.path()),
        )
    };
    props.writer_version() == WriterVersion::PARQUET_1_0
        && !props.offset_index_disabled()
        && props.write_batch_size() > 0
        && leaves.iter().all(|d| {
            let path = d.path();
            let encoding = props.encoding(path);
            let typed = match d.physical_type() {
                Physical::DOUBLE => encoding == Some(Encoding::BYTE_STREAM_SPLIT),
                Physical::BYTE_ARRAY => matches!(encoding, None | Some(Encoding::PLAIN)),
                _ => false,
            };
            typed
                && d.physical_type() == first.physical_type()
                && d.max_rep_level() <= 1
                && (d.max_def_level(), d.max_rep_level())
                    == (first.max_def_level(), first.max_rep_level())
                && matches!(
                    props.compression(path),
                    Compression::LZ4_RAW | Compression::UNCOMPRESSED
                )
                && !props.dictionary_enabled(path)
                && matches!(
                    props.statistics_enabled(path),
                    EnabledStatistics::None | EnabledStatistics::Chunk
                )
                && limits(d) == limits(first)
        })
}

/// The leaves of one column (`leaves`, which [`fits`]) written into `group` as its next
/// columns: `values[k]` the values of leaf `k` (those of the levels `def` at the maximum
/// definition level, of the leaf's type), `def` and `rep` the levels (empty where the
/// maximum level is 0), `rows` rows. False, with nothing written, when it does not take the
/// values ([`takes`]: strings the crate's writer must cut or truncate).
#[allow(clippy::too_many_arguments)]
pub fn write_leaves<W: Write + Send>(
    group: &mut SerializedRowGroupWriter<'_, W>,
    leaves: &[ColumnDescPtr],
    props: &WriterProperties,
    values: &[Values],
    def: &[i16],
    rep: &[i16],
    rows: usize,
    s: &mut Scratch,
) -> Result<bool, ParquetError> {
    let Some(first) = leaves.first() else {
        return Ok(true);
    };
    let bad = |what: String| ParquetError::General(format!("column {}: {what}", first.path()));
    let (max_def, max_rep) = (first.max_def_level(), first.max_rep_level());
    let n = match (max_def, max_rep) {
        (0, 0) => values.first().map_or(0, |v| v.len()),
        (0, _) => rep.len(),
        _ => def.len(),
    };
    let levels_given = (def.len() == n) == (max_def > 0) && (rep.len() == n) == (max_rep > 0);
    if n == 0 || !levels_given || rep.first().is_some_and(|&r| r != 0) {
        return Err(bad(format!(
            "{} definition and {} repetition levels, for maximum levels {max_def} and {max_rep}",
            def.len(),
            rep.len()
        )));
    }
    let typed = leaves.iter().zip(values).all(|(d, v)| {
        matches!(
            (d.physical_type(), v),
            (Physical::DOUBLE, Values::F64(_))
                | (
                    Physical::BYTE_ARRAY,
                    Values::Bytes(_) | Values::Repeated(..)
                )
        )
    });
    if !typed {
        return Err(bad("values not of the leaves' types".into()));
    }
    if !leaves.iter().zip(values).all(|(d, v)| takes(props, d, v)) {
        return Ok(false);
    }
    if leaves.len() != values.len()
        || def.iter().any(|&d| !(0..=max_def).contains(&d))
        || rep.iter().any(|&r| !(0..=max_rep).contains(&r))
    {
        return Err(bad(format!(
            "levels outside 0..={max_def} and 0..={max_rep}"
        )));
    }
    // Strings fit one page by bytes ([`takes`]): no page is cut by their sizes.
    let width = match values.first() {
        Some(Values::F64(_)) | None => 8,
        Some(_) => 0,
    };
    cut_pages(s, props, first, width, n, def, rep);
    let counted = s.cuts.last().map_or(0, |c| c.first_value + c.values);
    let counted_rows: usize = s.cuts.iter().map(|c| c.rows).sum();
    if counted_rows != rows || values.iter().any(|v| v.len() != counted) {
        return Err(bad(format!(
            "{rows} rows and {:?} values, for levels of {counted_rows} rows and {counted} values",
            values.iter().map(|v| v.len()).collect::<Vec<_>>(),
        )));
    }
    let biggest = values.iter().map(|v| v.size(0..v.len())).max().unwrap_or(0);
    if s.cuts
        .iter()
        .any(|c| c.levels.len() + 8 * c.values > i32::MAX as usize / 2)
        || biggest > i32::MAX as usize / 2
    {
        return Err(bad("a page of over 1 GiB".into()));
    }
    // A level histogram: at maximum level 1, the levels at 1 are the values (definition) or
    // the levels after a row's first (repetition).
    let histogram = |levels: &[i16], max: i16, at_1: usize| {
        LevelHistogram::try_new(max).map(|_| {
            let mut h = vec![0i64; max as usize + 1];
            if max == 1 {
                h[1] = at_1 as i64;
                h[0] = (n - at_1) as i64;
            } else {
                for &l in levels {
                    h[l as usize] += 1;
                }
            }
            LevelHistogram::from(h)
        })
    };
    for (d, &v) in leaves.iter().zip(values) {
        let statistics =
            (props.statistics_enabled(d.path()) == EnabledStatistics::Chunk).then(|| {
                let (nulls, signed) = (Some((n - v.len()) as u64), d.sort_order().is_signed());
                let stats = match v {
                    Values::F64(v) => {
                        let (min, max, nans) = min_max(v);
                        Statistics::Double(
                            ValueStatistics::new(min, max, None, nulls, false)
                                .with_nan_count((!v.is_empty()).then_some(nans))
                                .with_backwards_compatible_min_max(signed),
                        )
                    }
                    // (Strings not truncated: [`takes`].)
                    Values::Bytes(_) | Values::Repeated(..) => {
                        let (min, max) = v.string_extremes();
                        Statistics::ByteArray(
                            ValueStatistics::new(min, max, None, nulls, false)
                                .with_backwards_compatible_min_max(signed),
                        )
                    }
                };
                (
                    stats,
                    histogram(rep, max_rep, n - rows),
                    histogram(def, max_def, v.len()),
                )
            });
        let compression = props.compression(d.path());
        write_leaf(group, d, v, n, rows, compression, statistics, s)?;
    }
    Ok(true)
}

/// The chunk statistics' minimum, maximum and NaN count of `values`, as the crate's column
/// writer finds them: the extremes in IEEE 754 total order of the values that are not NaN,
/// or of the NaNs if every value is one; none of no values.
fn min_max(values: &[f64]) -> (Option<f64>, Option<f64>, u64) {
    // The bits as an integer of the same order as `f64::total_cmp` (a map that is its own
    // inverse).
    let key = |b: i64| b ^ ((((b >> 63) as u64) >> 1) as i64);
    let value = |k: i64| f64::from_bits(key(k) as u64);
    if values.is_empty() {
        return (None, None, 0);
    }
    // NaNs skipped without a branch: they take the identity of each extreme.
    let (mut lo, mut hi, mut nans) = (i64::MAX, i64::MIN, 0u64);
    for &v in values {
        let (k, nan) = (key(v.to_bits() as i64), v.is_nan());
        lo = lo.min(if nan { i64::MAX } else { k });
        hi = hi.max(if nan { i64::MIN } else { k });
        nans += nan as u64;
    }
    if nans == values.len() as u64 {
        // Only NaNs: their own extremes.
        let keys = values.iter().map(|v| key(v.to_bits() as i64));
        (lo, hi) = keys.fold((i64::MAX, i64::MIN), |(l, h), k| (l.min(k), h.max(k)));
    }
    (Some(value(lo)), Some(value(hi)), nans)
}

/// The pages of a column's leaves, as the crate's column writer cuts them: mini-batches of
/// `write_batch_size` levels (`n` of them; each ended at a row in a list); a page ends after
/// the mini-batch that brings its values to the page's byte limit or its rows to the row
/// limit, and at the end. Each page's levels are encoded once, for all the leaves.
fn cut_pages(
    s: &mut Scratch,
    props: &WriterProperties,
    descr: &ColumnDescPtr,
    width: usize,
    n: usize,
    def: &[i16],
    rep: &[i16],
) {
    let (max_def, max_rep) = (descr.max_def_level(), descr.max_rep_level());
    let path = descr.path();
    let byte_limit = props.column_data_page_size_limit(path);
    let row_limit = props.column_data_page_row_count_limit(path);
    let batch = props.write_batch_size();
    s.cuts.clear();
    s.levels.clear();
    let (mut start, mut first_value) = (0, 0);
    let (mut values, mut rows) = (0, 0);
    let mut at = 0;
    while at < n {
        let mut end = (at + batch).min(n);
        if max_rep > 0 {
            while end < n && rep[end] != 0 {
                end += 1;
            }
            rows += rep[at..end].iter().filter(|&&r| r == 0).count();
        } else {
            rows += end - at;
        }
        values += if max_def > 0 {
            def[at..end].iter().filter(|&&d| d == max_def).count()
        } else {
            end - at
        };
        at = end;
        if at < n && rows < row_limit && width * values < byte_limit {
            continue;
        }
        let from = s.levels.len();
        if max_rep > 0 {
            encode_levels(&mut s.levels, &rep[start..at], max_rep);
        }
        if max_def > 0 {
            encode_levels(&mut s.levels, &def[start..at], max_def);
        }
        s.cuts.push(Cut {
            levels: from..s.levels.len(),
            level_count: at - start,
            first_value,
            values,
            rows,
        });
        first_value += values;
        start = at;
        (values, rows) = (0, 0);
    }
}

/// Room for a data page's header before its body (an LZ4 block, or the page itself): the
/// header is written after the body (its size is the body's) and moved next to it.
const HEADER_ROOM: usize = 64;

/// One leaf's column chunk (`n` levels, `rows` rows), its pages cut as `s.cuts` and
/// compressed as `compression` says (`LZ4_RAW` or none: [`fits`]), into `group`, with its
/// statistics and level histograms if given.
#[allow(clippy::too_many_arguments)]
fn write_leaf<W: Write + Send>(
    group: &mut SerializedRowGroupWriter<'_, W>,
    descr: &ColumnDescPtr,
    values: Values,
    n: usize,
    rows: usize,
    compression: Compression,
    statistics: Option<(Statistics, Option<LevelHistogram>, Option<LevelHistogram>)>,
    s: &mut Scratch,
) -> Result<(), ParquetError> {
    // The chunk's bytes so far: `s.chunk[..at]` (the buffers only grow, so that their bytes
    // are zeroed once, not for every page).
    let mut at = 0;
    let mut offsets = OffsetIndexBuilder::new();
    let mut uncompressed = 0u64;
    for c in &s.cuts {
        let levels = &s.levels[c.levels.clone()];
        let range = c.first_value..c.first_value + c.values;
        let len = levels.len() + values.size(range.clone());
        // The page's body after room for its header: the LZ4 block of the page built in
        // `s.page`, or the page built there itself.
        let (chunk, size) = if compression == Compression::LZ4_RAW {
            let page = room(&mut s.page, len);
            fill_page(page, levels, values, range.clone());
            let bound = lz4_flex::block::get_maximum_output_size(len);
            let chunk = room(&mut s.chunk, at + HEADER_ROOM + bound);
            let size = lz4_flex::block::compress_into(page, &mut chunk[at + HEADER_ROOM..])
                .map_err(|e| ParquetError::External(Box::new(e)))?;
            (chunk, size)
        } else {
            let chunk = room(&mut s.chunk, at + HEADER_ROOM + len);
            fill_page(
                &mut chunk[at + HEADER_ROOM..],
                levels,
                values,
                range.clone(),
            );
            (chunk, len)
        };
        let mut header = [0u8; HEADER_ROOM];
        let h = page_header(&mut header, len, size, c.level_count, values.encoding());
        chunk.copy_within(at + HEADER_ROOM..at + HEADER_ROOM + size, at + h);
        chunk[at..at + h].copy_from_slice(&header[..h]);
        offsets.append_row_count(c.rows as i64);
        if values.encoding() == Encoding::PLAIN && statistics.is_some() {
            offsets.append_unencoded_byte_array_data_bytes(Some(values.string_bytes(range)));
        }
        offsets.append_offset_and_size(at as i64, (h + size) as i32);
        uncompressed += (h + len) as u64;
        at += h + size;
    }
    let encoding = values.encoding();
    let encodings: &[Encoding] = match descr.max_def_level().max(descr.max_rep_level()) {
        0 => &[encoding],
        _ => &[Encoding::RLE, encoding],
    };
    let mut metadata = ColumnChunkMetaData::builder(descr.clone())
        .set_compression(compression)
        .set_encodings_mask(EncodingMask::new_from_encodings(encodings.iter()))
        .set_page_encoding_stats(vec![PageEncodingStats {
            page_type: PageType::DATA_PAGE,
            encoding,
            count: s.cuts.len() as i32,
        }])
        .set_total_compressed_size(at as i64)
        .set_total_uncompressed_size(uncompressed as i64)
        .set_num_values(n as i64)
        .set_data_page_offset(0)
        .set_dictionary_page_offset(None);
    if let Some((stats, rep, def)) = statistics {
        if values.encoding() == Encoding::PLAIN {
            let bytes = values.string_bytes(0..values.len());
            metadata = metadata.set_unencoded_byte_array_data_bytes(Some(bytes));
        }
        metadata = metadata
            .set_statistics(stats)
            .set_repetition_level_histogram(rep)
            .set_definition_level_histogram(def);
    }
    let metadata = metadata.build()?;
    let close = ColumnCloseResult {
        bytes_written: at as u64,
        rows_written: rows as u64,
        metadata,
        bloom_filter: None,
        column_index: None,
        offset_index: Some(offsets.build()),
    };
    group.append_column(&Chunk(&s.chunk[..at]), close)
}

/// A data page's body (`page`, of its size): its encoded levels, then the values `range`.
fn fill_page(page: &mut [u8], levels: &[u8], values: Values, range: std::ops::Range<usize>) {
    page[..levels.len()].copy_from_slice(levels);
    values.encode(&mut page[levels.len()..], range);
}

/// A v1 data page's header (Thrift compact protocol, as the crate writes it: the page type,
/// the sizes, then the data page header's value count and encodings, no statistics) into
/// `out`; its length.
fn page_header(
    out: &mut [u8; HEADER_ROOM],
    uncompressed: usize,
    compressed: usize,
    values: usize,
    encoding: Encoding,
) -> usize {
    // Thrift's values (parquet.thrift), not the crate's enums' discriminants.
    const DATA_PAGE: i64 = 0;
    const RLE: i64 = 3;
    // (`PLAIN` is 0; [`fits`] writes no other.)
    let encoding: i64 = match encoding {
        Encoding::BYTE_STREAM_SPLIT => 9,
        _ => 0,
    };
    // Compact protocol field types.
    const I32: u8 = 5;
    const STRUCT: u8 = 12;
    let mut w = Thrift { out, at: 0 };
    // PageHeader: fields 1 (type), 2 and 3 (sizes), 5 (the data page header).
    for v in [DATA_PAGE, uncompressed as i64, compressed as i64] {
        w.field(1, I32);
        w.int(v);
    }
    w.field(2, STRUCT);
    // DataPageHeader: fields 1 (values), 2, 3 and 4 (encodings of values, definition and
    // repetition levels).
    for v in [values as i64, encoding, RLE, RLE] {
        w.field(1, I32);
        w.int(v);
    }
    w.byte(0);
    w.byte(0);
    w.at
}

/// A Thrift compact protocol writer of a page header.
struct Thrift<'a> {
    out: &'a mut [u8; HEADER_ROOM],
    at: usize,
}

impl Thrift<'_> {
    fn byte(&mut self, b: u8) {
        self.out[self.at] = b;
        self.at += 1;
    }

    /// A field's header: its id's delta from the last field's, and its type.
    fn field(&mut self, delta: u8, kind: u8) {
        self.byte((delta << 4) | kind);
    }

    /// An integer: zigzag, then ULEB128.
    fn int(&mut self, v: i64) {
        let mut z = ((v << 1) ^ (v >> 63)) as u64;
        while z >= 0x80 {
            self.byte((z as u8 & 0x7f) | 0x80);
            z >>= 7;
        }
        self.byte(z as u8);
    }
}

/// `buf`'s first `len` bytes, the buffer grown (zeroed) if it is shorter.
fn room(buf: &mut Vec<u8>, len: usize) -> &mut [u8] {
    if buf.len() < len {
        buf.resize(len, 0);
    }
    &mut buf[..len]
}

/// The values' byte streams (`BYTE_STREAM_SPLIT`: byte `j` of every value, for `j` in 0..8)
/// into `out` (8 bytes a value): sixteen values at a time in SSE2 registers on x86-64
/// ([`split_sixteens`]), the rest eight at a time as an 8 × 8 byte transpose.
fn split_streams(out: &mut [u8], values: &[f64]) {
    let m = values.len();
    if m == 0 {
        return;
    }
    #[cfg(target_arch = "x86_64")]
    // SAFETY: SSE2 is part of every x86-64 target.
    let done = unsafe { split_sixteens(out, values) };
    #[cfg(not(target_arch = "x86_64"))]
    let done = 0;
    let mut s: [&mut [u8]; 8] = Default::default();
    for (slot, stream) in s.iter_mut().zip(out.chunks_exact_mut(m)) {
        *slot = &mut stream[done..];
    }
    let blocks = values[done..].chunks_exact(8);
    let tail = blocks.remainder();
    for (k, block) in blocks.enumerate() {
        let mut x = [0u64; 8];
        for (x, v) in x.iter_mut().zip(block) {
            *x = v.to_bits();
        }
        transpose(&mut x);
        for (stream, x) in s.iter_mut().zip(x) {
            stream[8 * k..8 * k + 8].copy_from_slice(&x.to_le_bytes());
        }
    }
    let at = m - done - tail.len();
    for (i, v) in tail.iter().enumerate() {
        for (stream, b) in s.iter_mut().zip(v.to_le_bytes()) {
            stream[at + i] = b;
        }
    }
}

/// The byte streams of `values`' first sixteens ([`split_streams`], `out` 8 bytes a value):
/// how many values it did. Sixteen values are eight registers of two; four rounds of byte
/// unpacks (the low or high halves of two registers interleaved) move one bit of a value's
/// index into each lane's position and one bit of the byte's out, so that each register
/// ends up holding one byte position of all sixteen, in order. About half an instruction a
/// byte, a fifth of the 8 × 8 transposes' (benches/README, session 18).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse2")]
fn split_sixteens(out: &mut [u8], values: &[f64]) -> usize {
    use std::arch::x86_64::{__m128i, _mm_loadu_si128, _mm_storeu_si128};
    use std::arch::x86_64::{_mm_setzero_si128, _mm_unpackhi_epi8, _mm_unpacklo_epi8};
    /// Interleaves the registers `a` and `a + stride` (for `a` without the bit `stride`):
    /// a lane's position moves up a bit and takes the register's bit `stride` in; the
    /// position's top bit becomes the register's bit.
    #[target_feature(enable = "sse2")]
    fn round(r: &mut [__m128i; 8], stride: usize) {
        for a in (0..8).filter(|a| a & stride == 0) {
            let (x, y) = (r[a], r[a + stride]);
            r[a] = _mm_unpacklo_epi8(x, y);
            r[a + stride] = _mm_unpackhi_epi8(x, y);
        }
    }
    // A lane starts at (value bit 0, byte bits 2..0), a register at (value bits 3..1). After
    // the rounds on register bits 2, 1, 0, 2 the lane is (value bits 3..0) and the register
    // (byte bits 0, 2, 1): byte j's register.
    const REGISTER: [usize; 8] = {
        let mut r = [0; 8];
        let mut j = 0;
        while j < 8 {
            r[j] = (j & 1) << 2 | (j >> 2 & 1) << 1 | (j >> 1 & 1);
            j += 1;
        }
        r
    };
    let m = values.len();
    let n = m / 16 * 16;
    assert!(out.len() >= 8 * m, "room for the byte streams");
    for k in (0..n).step_by(16) {
        let mut r = [_mm_setzero_si128(); 8];
        let block = &values[k..k + 16];
        for (i, r) in r.iter_mut().enumerate() {
            // SAFETY: values `2i` and `2i + 1` of `block` are 16 bytes in bounds; the load
            // is unaligned.
            *r = unsafe { _mm_loadu_si128(block[2 * i..2 * i + 2].as_ptr().cast()) };
        }
        for stride in [4, 2, 1, 4] {
            round(&mut r, stride);
        }
        for (j, &at) in REGISTER.iter().enumerate() {
            let stream = &mut out[j * m + k..j * m + k + 16];
            // SAFETY: `stream` is 16 bytes in bounds; the store is unaligned.
            unsafe { _mm_storeu_si128(stream.as_mut_ptr().cast(), r[at]) };
        }
    }
    n
}

/// The 8 × 8 bytes `x` (byte `j` of `x[i]`, least significant first) transposed: byte `i` of
/// `x[j]` afterwards. Three rounds, each swapping the off-diagonal halves of 2 × 2 blocks
/// (of 4, 2, then 1 bytes).
fn transpose(x: &mut [u64; 8]) {
    for i in 0..4 {
        let (a, b) = (x[i], x[i + 4]);
        x[i] = (a & 0x0000_0000_FFFF_FFFF) | (b << 32);
        x[i + 4] = (a >> 32) | (b & 0xFFFF_FFFF_0000_0000);
    }
    const M16: u64 = 0x0000_FFFF_0000_FFFF;
    for i in [0, 1, 4, 5] {
        let (a, b) = (x[i], x[i + 2]);
        x[i] = (a & M16) | ((b & M16) << 16);
        x[i + 2] = ((a >> 16) & M16) | (b & !M16);
    }
    const M8: u64 = 0x00FF_00FF_00FF_00FF;
    for i in [0, 2, 4, 6] {
        let (a, b) = (x[i], x[i + 1]);
        x[i] = (a & M8) | ((b & M8) << 8);
        x[i + 1] = ((a >> 8) & M8) | (b & !M8);
    }
}

/// `levels` as a v1 page holds them: their encoded length (4 bytes, little-endian) and the
/// RLE/bit-packing hybrid of bit width `max`'s.
fn encode_levels(out: &mut Vec<u8>, levels: &[i16], max: i16) {
    let at = out.len();
    out.extend_from_slice(&[0; 4]);
    let mut e = Rle::new(16 - (max as u16).leading_zeros() as u8, std::mem::take(out));
    e.put_all(levels);
    *out = e.finish();
    let len = (out.len() - at - 4) as i32;
    out[at..at + 4].copy_from_slice(&len.to_le_bytes());
}

/// Values in a bit-packed group.
const GROUP: usize = 8;
/// Groups in a bit-packed run at most (its header's 6 bits).
const MAX_GROUPS: usize = 64;

/// The RLE/bit-packing hybrid encoder, deciding its runs as the parquet crate's
/// `RleEncoder` does (so that its bytes are the crate's): values are taken in groups of 8
/// from the start of a run; a group of one repeated value starts a repeat run, which goes
/// on while the value does; other groups accumulate into a bit-packed run of at most 63
/// groups. At the end, a tail of one repeated value (with no bit-packed run before it) is a
/// repeat run; any other tail pads its last group with zeros.
struct Rle {
    width: u8,
    out: Vec<u8>,
    /// The bit-packed run's values, its last group partial.
    pending: Vec<u16>,
    current: u16,
    repeats: usize,
}

impl Rle {
    fn new(width: u8, out: Vec<u8>) -> Rle {
        Rle {
            width,
            out,
            pending: Vec::with_capacity(GROUP * MAX_GROUPS),
            current: 0,
            repeats: 0,
        }
    }

    fn put(&mut self, v: u16) {
        if self.current == v {
            self.repeats += 1;
            if self.repeats > GROUP {
                return;
            }
        } else {
            if self.repeats >= GROUP {
                self.repeat_run();
            }
            self.repeats = 1;
            self.current = v;
        }
        self.pending.push(v);
        if self.pending.len().is_multiple_of(GROUP) {
            if self.repeats >= GROUP {
                self.pending.truncate(self.pending.len() - GROUP);
                if !self.pending.is_empty() {
                    self.packed_run();
                }
                return;
            }
            if self.pending.len() / GROUP + 1 >= MAX_GROUPS {
                self.packed_run();
            }
            self.repeats = 0;
        }
    }

    /// [`Rle::put`] of each of `levels`, a group at a time where the run state allows: the
    /// rest of a repeat run at once, and whole groups while no run is pending mid-group.
    fn put_all(&mut self, levels: &[i16]) {
        let mut i = 0;
        while i < levels.len() {
            if self.repeats >= GROUP && levels[i] as u16 == self.current {
                let c = self.current;
                let run = levels[i..].iter().take_while(|&&l| l as u16 == c).count();
                self.repeats += run;
                i += run;
                continue;
            }
            // (At a group's start outside a repeat run, `repeats` is 0.)
            if self.repeats < GROUP
                && self.pending.len().is_multiple_of(GROUP)
                && levels.len() - i >= GROUP
            {
                let group = &levels[i..i + GROUP];
                i += GROUP;
                if group.iter().all(|&l| l == group[0]) {
                    if !self.pending.is_empty() {
                        self.packed_run();
                    }
                    self.current = group[0] as u16;
                    self.repeats = GROUP;
                } else {
                    self.pending.extend(group.iter().map(|&l| l as u16));
                    self.current = group[GROUP - 1] as u16;
                    if self.pending.len() / GROUP + 1 >= MAX_GROUPS {
                        self.packed_run();
                    }
                }
                continue;
            }
            self.put(levels[i] as u16);
            i += 1;
        }
    }

    fn finish(mut self) -> Vec<u8> {
        if !self.pending.is_empty() || self.repeats > 0 {
            let tail = self.pending.len() % GROUP;
            let all_repeat = self.pending.len() == tail && (self.repeats == tail || tail == 0);
            if self.repeats > 0 && all_repeat {
                self.repeat_run();
            } else {
                if tail > 0 {
                    self.pending.resize(self.pending.len() + GROUP - tail, 0);
                }
                if !self.pending.is_empty() {
                    self.packed_run();
                }
            }
        }
        self.out
    }

    fn repeat_run(&mut self) {
        let mut header = (self.repeats as u64) << 1;
        while header >= 0x80 {
            self.out.push((header as u8 & 0x7f) | 0x80);
            header >>= 7;
        }
        self.out.push(header as u8);
        let bytes = (self.width as usize).div_ceil(8);
        self.out
            .extend_from_slice(&(self.current as u64).to_le_bytes()[..bytes]);
        self.pending.clear();
        self.repeats = 0;
    }

    /// The pending groups as a bit-packed run: a header byte, then each group's values in
    /// `width` bits each, least significant bit first.
    fn packed_run(&mut self) {
        let groups = self.pending.len() / GROUP;
        self.out.push(((groups << 1) | 1) as u8);
        let w = self.width as u32;
        for g in self.pending.chunks_exact(GROUP) {
            let mut bits = 0u128;
            for (k, &v) in g.iter().enumerate() {
                bits |= (v as u128) << (k as u32 * w);
            }
            self.out
                .extend_from_slice(&bits.to_le_bytes()[..self.width as usize]);
        }
        self.pending.clear();
    }
}

/// A column chunk's bytes, for [`SerializedRowGroupWriter::append_column`].
struct Chunk<'a>(&'a [u8]);

impl Length for Chunk<'_> {
    fn len(&self) -> u64 {
        self.0.len() as u64
    }
}

impl<'a> ChunkReader for Chunk<'a> {
    type T = &'a [u8];

    fn get_read(&self, start: u64) -> Result<&'a [u8], ParquetError> {
        self.0
            .get(start as usize..)
            .ok_or_else(|| ParquetError::EOF(format!("no byte {start} in the column chunk")))
    }

    fn get_bytes(&self, start: u64, length: usize) -> Result<Bytes, ParquetError> {
        let s = start as usize;
        self.0
            .get(s..s.saturating_add(length))
            .map(Bytes::copy_from_slice)
            .ok_or_else(|| {
                ParquetError::EOF(format!("no bytes {start}+{length} in the column chunk"))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parquet::data_type::{ByteArrayType, DoubleType};
    use parquet::file::writer::SerializedFileWriter;
    use parquet::schema::parser::parse_message_type;
    use parquet::schema::types::SchemaDescriptor;
    use std::sync::Arc;

    /// A linear congruential generator's high bits, from `seed`: the tests' pseudo-random
    /// numbers.
    fn numbers(mut seed: u64) -> impl FnMut() -> u64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            seed >> 33
        }
    }

    /// A list of (x, y) in `rows` rows of up to 40 vertices, with empty lists and (if
    /// `nullable`) null ones.
    fn lists(rows: usize, nullable: bool, seed: u64) -> Leaves {
        let (mut x, mut y, mut def, mut rep) = (vec![], vec![], vec![], vec![]);
        let mut next = numbers(seed);
        let top = nullable as i16 + 1;
        for _ in 0..rows {
            let len = match next() % 10 {
                0 => 0,
                1 if nullable => usize::MAX,
                _ => (next() % 41) as usize,
            };
            if len == 0 || len == usize::MAX {
                def.push(if len == 0 { top - 1 } else { 0 });
                rep.push(0);
                continue;
            }
            for k in 0..len {
                def.push(top);
                rep.push((k > 0) as i16);
                x.push(0.25 * (next() % 64) as f64 - 3.0);
                y.push((next() as f64).sqrt() * 1e-3);
            }
        }
        Leaves {
            values: vec![Data::F64(x), Data::F64(y)],
            def,
            rep,
        }
    }

    /// One column's leaves: their values, and the levels they share.
    struct Leaves {
        values: Vec<Data>,
        def: Vec<i16>,
        rep: Vec<i16>,
    }

    /// One leaf's values.
    enum Data {
        F64(Vec<f64>),
        Bytes(Vec<ByteArray>),
        Repeated(Vec<u8>, usize),
    }

    /// The part of one row group of `columns` (of the Parquet schema `schema`), each leaf
    /// written by the crate's column writer or by [`write_leaves`].
    fn part(
        props: &Arc<WriterProperties>,
        schema: &str,
        columns: &[Leaves],
        rows: usize,
        ours: bool,
    ) -> Vec<u8> {
        let schema = Arc::new(parse_message_type(schema).unwrap());
        let descr = SchemaDescriptor::new(schema.clone());
        let mut file = SerializedFileWriter::new(Vec::new(), schema, props.clone()).unwrap();
        let mut group = file.next_row_group().unwrap();
        let mut s = Scratch::default();
        let mut leaf = 0;
        for c in columns {
            let k = c.values.len();
            let leaves: Vec<_> = (leaf..leaf + k).map(|i| descr.column(i)).collect();
            leaf += k;
            if ours {
                assert!(fits(props, &leaves));
                let values: Vec<Values> = c
                    .values
                    .iter()
                    .map(|v| match v {
                        Data::F64(v) => Values::F64(v),
                        Data::Bytes(v) => Values::Bytes(v),
                        Data::Repeated(b, n) => Values::Repeated(b, *n),
                    })
                    .collect();
                let written = write_leaves(
                    &mut group, &leaves, props, &values, &c.def, &c.rep, rows, &mut s,
                )
                .unwrap();
                assert!(written, "values the test's writer takes");
                continue;
            }
            let def = (!c.def.is_empty()).then_some(&c.def[..]);
            let rep = (!c.rep.is_empty()).then_some(&c.rep[..]);
            for v in &c.values {
                let mut col = group.next_column().unwrap().unwrap();
                match v {
                    Data::F64(v) => col.typed::<DoubleType>().write_batch(v, def, rep),
                    Data::Bytes(v) => col.typed::<ByteArrayType>().write_batch(v, def, rep),
                    Data::Repeated(b, n) => col.typed::<ByteArrayType>().write_batch(
                        &vec![ByteArray::from(b.clone()); *n],
                        def,
                        rep,
                    ),
                }
                .unwrap();
                col.close().unwrap();
            }
        }
        group.close().unwrap();
        file.into_inner().unwrap()
    }

    /// A nullable column of `rows` rows (runs of nulls, signed zeros, infinities, NaNs of both
    /// signs), a required one (with NaNs), one of nulls only and one of NaNs only.
    fn scalars(rows: usize, seed: u64) -> Vec<Leaves> {
        let mut next = numbers(seed);
        let special = [
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
        ];
        let (mut a, mut def) = (vec![], vec![]);
        let mut b = vec![];
        for r in 0..rows {
            let null = (r / 37) % 3 == 0 && !next().is_multiple_of(4);
            def.push(!null as i16);
            if !null {
                a.push(match next() % 8 {
                    0 => special[(next() % 6) as usize],
                    _ => (next() % 1000) as f64 * 0.01 - 5.0,
                });
            }
            b.push(if next().is_multiple_of(50) {
                f64::NAN
            } else {
                (next() % 7) as f64
            });
        }
        vec![
            Leaves {
                values: vec![Data::F64(a)],
                def: def.clone(),
                rep: vec![],
            },
            Leaves {
                values: vec![Data::F64(b)],
                def: vec![],
                rep: vec![],
            },
            Leaves {
                values: vec![Data::F64(vec![])],
                def: vec![0; rows],
                rep: vec![],
            },
            Leaves {
                values: vec![Data::F64(vec![-f64::NAN; rows])],
                def: vec![],
                rep: vec![],
            },
        ]
    }

    /// String columns of `rows` rows in the schema [`STRINGS`]: a nullable one of runs of a
    /// few names (the empty string and one of 64 bytes, the longest taken, among them), a
    /// required one of one name, a nullable one of nulls only, and a required one of
    /// distinct texts.
    fn strings(rows: usize, seed: u64) -> Vec<Leaves> {
        let mut next = numbers(seed);
        let names: [&[u8]; 5] = [b"feasible", b"", b"friction", &[b'z'; 64], b"ok\xc3\xa9"];
        let (mut a, mut def, mut d) = (vec![], vec![], vec![]);
        let mut name = 0;
        for r in 0..rows {
            if next().is_multiple_of(40) {
                name = (next() % 5) as usize;
            }
            let null = (r / 23) % 4 == 1;
            def.push(!null as i16);
            if !null {
                a.push(ByteArray::from(names[name].to_vec()));
            }
            d.push(ByteArray::from(
                format!("text {}", next() % 10_000).into_bytes(),
            ));
        }
        let names: Vec<ByteArray> = names.iter().map(|n| ByteArray::from(n.to_vec())).collect();
        // (Repeats sharing a buffer, as gathered.)
        let a: Vec<ByteArray> = a
            .into_iter()
            .map(|b| names.iter().find(|n| **n == b).unwrap().clone())
            .collect();
        vec![
            Leaves {
                values: vec![Data::Bytes(a)],
                def,
                rep: vec![],
            },
            Leaves {
                values: vec![Data::Repeated(b"hyq".to_vec(), rows)],
                def: vec![],
                rep: vec![],
            },
            Leaves {
                values: vec![Data::Repeated(vec![], 0)],
                def: vec![0; rows],
                rep: vec![],
            },
            Leaves {
                values: vec![Data::Bytes(d)],
                def: vec![],
                rep: vec![],
            },
        ]
    }

    /// The schema of [`strings`].
    const STRINGS: &str = "message m { optional binary a (STRING); required binary b (STRING); \
        optional binary c (STRING); required binary d (STRING); }";

    #[test]
    fn leaves_are_the_bytes_the_crates_column_writer_writes() {
        // (page byte limit, mini-batch levels, page row limit): one page per leaf, pages cut
        // by bytes at several batch sizes, and by rows; each with the pages compressed by
        // LZ4 and not compressed.
        let mut strings_checked = 0;
        let cuts = [
            (1 << 20, 1024, 20_000),
            (4096, 64, 20_000),
            (1000, 7, 20_000),
            (1 << 20, 1024, 50),
            (64, 3, 5),
        ];
        let compressions = [Compression::LZ4_RAW, Compression::UNCOMPRESSED];
        let cases = cuts.into_iter().flat_map(|c| compressions.map(|z| (c, z)));
        for ((limit, batch, row_limit), compression) in cases {
            let rows = 3000;
            // Doubles in `BYTE_STREAM_SPLIT`; strings in the default encoding (`PLAIN`), with
            // room for a chunk's strings in one page.
            let properties = |statistics, strings: bool| {
                let b = WriterProperties::builder()
                    .set_compression(compression)
                    .set_dictionary_enabled(false)
                    .set_statistics_enabled(statistics)
                    .set_data_page_size_limit(if strings { limit.max(1 << 16) } else { limit })
                    .set_write_batch_size(batch)
                    .set_data_page_row_count_limit(row_limit)
                    .set_created_by("test".into());
                let b = match strings {
                    true => b,
                    false => b.set_encoding(Encoding::BYTE_STREAM_SPLIT),
                };
                Arc::new(b.build())
            };
            let props = |statistics| properties(statistics, false);
            let string_props = |statistics| properties(statistics, true);
            let what = format!("limit {limit}, batch {batch}, rows {row_limit}, {compression}");
            for statistics in [EnabledStatistics::None, EnabledStatistics::Chunk] {
                for nullable in [false, true] {
                    let schema = format!(
                        "message m {{ {} group v (LIST) {{ repeated group list {{ required group \
                         item {{ required double x; required double y; }} }} }} }}",
                        if nullable { "optional" } else { "required" }
                    );
                    let list = [lists(rows, nullable, limit as u64 + batch as u64)];
                    let p = props(statistics);
                    let theirs = part(&p, &schema, &list, rows, false);
                    let ours = part(&p, &schema, &list, rows, true);
                    assert!(
                        ours == theirs,
                        "{what}, {statistics:?}, nullable list {nullable}"
                    );
                }
                let schema = "message m { optional double a; required double b; \
                              optional double c; required double d; }";
                let columns = scalars(rows, limit as u64);
                let p = props(statistics);
                let theirs = part(&p, schema, &columns, rows, false);
                let ours = part(&p, schema, &columns, rows, true);
                assert!(ours == theirs, "{what}, {statistics:?}, scalars");
                // Strings (the default encoding, `PLAIN`), where they fit one page by bytes.
                let columns = strings(rows, limit as u64 + 11);
                let p = string_props(statistics);
                let fit = |(i, c): (usize, &Leaves)| {
                    let d = SchemaDescriptor::new(Arc::new(parse_message_type(STRINGS).unwrap()))
                        .column(i);
                    match &c.values[0] {
                        Data::Bytes(v) => takes(&p, &d, &Values::Bytes(v)),
                        Data::Repeated(b, n) => takes(&p, &d, &Values::Repeated(b, *n)),
                        Data::F64(_) => unreachable!("strings"),
                    }
                };
                if columns.iter().enumerate().all(fit) {
                    let theirs = part(&p, STRINGS, &columns, rows, false);
                    let ours = part(&p, STRINGS, &columns, rows, true);
                    assert!(ours == theirs, "{what}, {statistics:?}, strings");
                    strings_checked += 1;
                }
            }
        }
        assert!(strings_checked >= 8, "{strings_checked} string cases");
    }

    /// The hybrid encoding decoded by the spec (repeat runs: a ULEB128 header `count << 1`
    /// and the value in whole bytes; bit-packed runs: a header `groups << 1 | 1` and groups
    /// of 8 values, least significant bit first), to check the encoder against.
    fn decode(bytes: &[u8], width: u8, n: usize) -> Vec<u16> {
        let mut out = Vec::new();
        let mut i = 0;
        while out.len() < n {
            let mut header = 0u64;
            let mut shift = 0;
            loop {
                let b = bytes[i];
                i += 1;
                header |= ((b & 0x7f) as u64) << shift;
                shift += 7;
                if b & 0x80 == 0 {
                    break;
                }
            }
            if header & 1 == 0 {
                let nb = (width as usize).div_ceil(8);
                let mut v = [0u8; 8];
                v[..nb].copy_from_slice(&bytes[i..i + nb]);
                i += nb;
                out.extend(std::iter::repeat_n(
                    u64::from_le_bytes(v) as u16,
                    (header >> 1) as usize,
                ));
            } else {
                let count = (header >> 1) as usize * GROUP;
                for k in 0..count {
                    let bit = k * width as usize;
                    let mut v = 0u16;
                    for b in 0..width as usize {
                        let at = bit + b;
                        v |= (((bytes[i + at / 8] >> (at % 8)) & 1) as u16) << b;
                    }
                    out.push(v);
                }
                i += count * width as usize / 8;
            }
        }
        assert_eq!(i, bytes.len(), "bytes after the encoded values");
        out.truncate(n);
        out
    }

    #[test]
    fn byte_streams_are_the_bytes_by_position() {
        for m in [0usize, 1, 7, 8, 9, 15, 16, 17, 24, 31, 32, 33, 61, 200] {
            let values: Vec<f64> = (0..m)
                .map(|i| (i as f64 - 20.5) * 1.37e-3 + 1e3 * (i % 3) as f64)
                .collect();
            let mut out = vec![0xee; 8 * m];
            split_streams(&mut out, &values);
            for (i, v) in values.iter().enumerate() {
                for (j, b) in v.to_le_bytes().into_iter().enumerate() {
                    assert_eq!(out[j * m + i], b, "value {i} of {m}, byte {j}");
                }
            }
        }
    }

    #[test]
    fn levels_decode_to_themselves() {
        // Runs of every length around the group size, at every phase, in widths 1 and 2.
        let mut next = numbers(7);
        for width in [1u8, 2] {
            for case in 0..400 {
                let mut v = Vec::new();
                while v.len() < case {
                    let value = (next() % (1 << width)) as u16;
                    let run = 1 + (next() % 20) as usize;
                    v.extend(std::iter::repeat_n(value, run));
                }
                v.truncate(case);
                let mut e = Rle::new(width, Vec::new());
                for &x in &v {
                    e.put(x);
                }
                let bytes = e.finish();
                assert_eq!(
                    decode(&bytes, width, v.len()),
                    v,
                    "width {width}, case {case}"
                );
                // A group at a time: the same runs.
                let mut e = Rle::new(width, Vec::new());
                e.put_all(&v.iter().map(|&x| x as i16).collect::<Vec<_>>());
                assert_eq!(e.finish(), bytes, "put_all, width {width}, case {case}");
            }
        }
    }

    #[test]
    fn a_long_repeat_is_one_run_and_a_packed_run_holds_63_groups() {
        let mut e = Rle::new(1, Vec::new());
        for _ in 0..1000 {
            e.put(1);
        }
        // 1000 << 1 = 2000 in ULEB128 (0xd0 0x0f), then the value.
        assert_eq!(e.finish(), vec![0xd0, 0x0f, 0x01]);
        let alternating: Vec<u16> = (0..GROUP * 64).map(|k| (k % 2) as u16).collect();
        let mut e = Rle::new(1, Vec::new());
        for &x in &alternating {
            e.put(x);
        }
        let bytes = e.finish();
        // A run of 63 groups (header 127, 63 bytes of 0b10101010), then one of a group.
        assert_eq!(bytes.len(), 1 + 63 + 1 + 1);
        assert_eq!((bytes[0], bytes[1], bytes[64]), (127, 0xaa, 3));
        assert_eq!(decode(&bytes, 1, alternating.len()), alternating);
    }
}
