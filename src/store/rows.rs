//! A dataset's rows as the figures read them: each part's batch with its columns by name, a
//! number or text per cell and a list of pairs per vertex cell, so that nothing above the
//! store names an Arrow type.

use arrow_array::{
    Array, Float64Array, ListArray, RecordBatch, StringArray, StructArray, UInt32Array, UInt64Array,
};

/// The rows of one part (or one of its row groups), as read.
pub struct Batch(RecordBatch);

/// A column of a batch: floats and integers as numbers, strings as text.
pub enum Col<'a> {
    F(&'a Float64Array),
    U32(&'a UInt32Array),
    U64(&'a UInt64Array),
    S(&'a StringArray),
}

impl Col<'_> {
    /// Row `i` as a number (none for a null or a text column).
    pub fn num(&self, i: usize) -> Option<f64> {
        match self {
            Col::F(a) => (!a.is_null(i)).then(|| a.value(i)),
            Col::U32(a) => (!a.is_null(i)).then(|| a.value(i) as f64),
            Col::U64(a) => (!a.is_null(i)).then(|| a.value(i) as f64),
            Col::S(_) => None,
        }
    }

    /// Row `i` as text (a number as Rust prints it; none for a null).
    pub fn text(&self, i: usize) -> Option<String> {
        match self {
            Col::S(a) => (!a.is_null(i)).then(|| a.value(i).to_string()),
            _ => self.num(i).map(|x| format!("{x}")),
        }
    }
}

impl Batch {
    pub fn num_rows(&self) -> usize {
        self.0.num_rows()
    }

    /// The column names, in order.
    pub fn names(&self) -> Vec<String> {
        self.0
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect()
    }

    /// The column `name`; an error says which columns there are, or that it is neither a
    /// number nor text.
    pub fn column(&self, name: &str) -> Result<Col<'_>, String> {
        let a = self.0.column_by_name(name).ok_or_else(|| {
            format!(
                "no column \"{name}\"; the columns are {}",
                self.names().join(", ")
            )
        })?;
        let any = a.as_any();
        if let Some(a) = any.downcast_ref::<Float64Array>() {
            Ok(Col::F(a))
        } else if let Some(a) = any.downcast_ref::<UInt32Array>() {
            Ok(Col::U32(a))
        } else if let Some(a) = any.downcast_ref::<UInt64Array>() {
            Ok(Col::U64(a))
        } else if let Some(a) = any.downcast_ref::<StringArray>() {
            Ok(Col::S(a))
        } else {
            Err(format!("column \"{name}\" is neither a number nor text"))
        }
    }

    /// Row `i` of a list-of-pairs column (`vertices`): its pairs.
    pub fn pairs(&self, name: &str, i: usize) -> Result<Vec<[f64; 2]>, String> {
        let list = self
            .0
            .column_by_name(name)
            .and_then(|a| a.as_any().downcast_ref::<ListArray>())
            .ok_or_else(|| format!("no list column \"{name}\""))?;
        let v = list.value(i);
        let pairs = v
            .as_any()
            .downcast_ref::<StructArray>()
            .ok_or_else(|| format!("{name}: not a list of pairs"))?;
        let field = |k: usize| {
            pairs
                .column(k)
                .as_any()
                .downcast_ref::<Float64Array>()
                .ok_or_else(|| format!("{name}: field {k} is not a float"))
        };
        let (xs, ys) = (field(0)?, field(1)?);
        Ok((0..xs.len()).map(|k| [xs.value(k), ys.value(k)]).collect())
    }
}

/// Every batch of a dataset's table, part by part.
pub fn read(root: &std::path::Path, table: &str) -> Result<Vec<Batch>, super::StoreError> {
    Ok(super::read_table(root, table)?
        .into_iter()
        .map(Batch)
        .collect())
}
