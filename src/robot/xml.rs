//! Layer 4 (robot) — may use: bounds, roxmltree.
//!
//! Model files are untrusted input: every XML file a model reads (URDF, SRDF) is parsed here
//! first with guards ([`parse_xml`]): no DTD, so no entity expansion (an entity bomb is
//! refused before anything is expanded); a bounded node count and nesting depth.

use super::ModelError;
use crate::bounds::{MAX_XML_DEPTH, MAX_XML_NODES};

/// Parses XML with the guards every model file gets: no DTD (an entity bomb is refused
/// before any expansion), at most [`MAX_XML_NODES`] nodes and [`MAX_XML_DEPTH`] levels.
pub fn parse_xml<'a>(text: &'a str, file: &str) -> Result<roxmltree::Document<'a>, ModelError> {
    let opt = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: MAX_XML_NODES,
        ..Default::default()
    };
    let doc = roxmltree::Document::parse_with_options(text, opt).map_err(|e| {
        let hint = match e {
            roxmltree::Error::DtdDetected => {
                "a DTD (<!DOCTYPE …>) is not accepted in a model file: remove it"
            }
            roxmltree::Error::NodesLimitReached => "the file has too many elements",
            _ => "fix the XML",
        };
        ModelError::new(file, "", format!("the XML does not parse: {e}; {hint}"))
    })?;
    // Depth without recursion: nodes come in document order, parents first.
    let mut depth = vec![0usize; doc.descendants().count() + 1];
    for n in doc.root().descendants().skip(1) {
        let d = n.parent().map_or(0, |p| depth[p.id().get_usize()]) + 1;
        depth[n.id().get_usize()] = d;
        if d > MAX_XML_DEPTH {
            return Err(ModelError::new(
                file,
                "",
                format!(
                    "elements nested more than {MAX_XML_DEPTH} deep (line {}): not a robot description",
                    doc.text_pos_at(n.range().start).row
                ),
            ));
        }
    }
    Ok(doc)
}

/// A whitespace-separated list of `len` to `max` numbers, each finite and within 1e7 (the
/// coordinates, limits and masses of a model file); `Err` says what is wrong with `v`, for
/// the caller to name the element.
pub(crate) fn parse_numbers(v: &str, len: usize, max: usize) -> Result<Vec<f64>, String> {
    let xs: Vec<f64> = v
        .split_whitespace()
        .map(|s| s.parse::<f64>().unwrap_or(f64::NAN))
        .collect();
    if xs.len() < len || xs.len() > max {
        let n = if len == max {
            format!("{len}")
        } else {
            format!("{len} to {max}")
        };
        return Err(format!(
            "is \"{}\": give {n} numbers",
            crate::bounds::echo(v)
        ));
    }
    if !xs.iter().all(|x| x.is_finite() && x.abs() <= 1e7) {
        return Err(format!("is {xs:?}: not finite (or beyond 1e7)"));
    }
    Ok(xs)
}
