//! The one registry of analysis kinds, shared by `eval` problems, job `[[analysis]]` tables
//! and the Python package.
//!
//! A kind is its name, the keys of its settings struct and the function that validates those settings into an [`Analysis`]; each kind's module declares
//! its own [`Kind`] beside its settings struct (with `deny_unknown_fields`), its row and its
//! run. This file only lists them ([`KINDS`]) and looks a name up: adding a kind is its own
//! file plus one line here.
//!
//! In a job, an `[[analysis]]` table is `kind` and the kind's settings ([`resolve`]). In an
//! `eval` problem the same settings sit beside the problem's stance keys: [`split`] takes
//! the kind's keys out of the problem, so that each half is checked by its own struct and
//! an unknown key is refused by the stance's.
//!
//! The settings are read with [`typed`] (serde with the key path of every error), not as a
//! serde internally tagged enum: serde buffers such an enum's content before it picks the
//! variant, and the key paths of the errors inside are lost.

use super::{global, local, reachable, wrench, Analysis, InputError};
use crate::bounds::echo;
use crate::robot::model::did_you_mean;
use serde::de::{self, Deserialize, Deserializer, Visitor};
use serde_json::{Map, Value};

/// One kind of analysis.
pub struct Kind {
    /// The `kind` value (and the `analysis` column of its rows, but for the region-specific
    /// names of global regions and volumes: [`Analysis::name`]).
    pub name: &'static str,
    /// The keys of its settings.
    pub keys: fn() -> &'static [&'static str],
    /// Its settings as written (without `kind`), validated; errors keyed within them.
    pub resolve: fn(Value) -> Result<Analysis, InputError>,
}

/// Every kind, in the order the messages list them.
pub const KINDS: &[Kind] = &[
    local::FRICTION,
    local::ACTUATION,
    local::FEASIBLE,
    global::GLOBAL_REGION,
    global::VOLUME,
    wrench::WRENCH_POLYTOPE,
    reachable::REACHABLE_REGION,
];

/// Former names, still accepted with a note naming the current one.
const FORMER: &[(&str, &str)] = &[("fwp", "wrench_polytope")];

/// The names of the kinds, as a message lists them (`"friction", … or "reachable_region"`).
pub fn names() -> String {
    choices(&[])
}

/// The names of the kinds and then `more` (a caller's kinds that are not analyses, as
/// `eval`'s `kinematics`), as a message lists them.
pub fn choices(more: &[&str]) -> String {
    or_list(KINDS.iter().map(|k| k.name).chain(more.iter().copied()))
}

/// Names quoted and listed as a message lists choices: `"a", "b" or "c"`.
fn or_list<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    let n: Vec<String> = names.into_iter().map(|n| format!("\"{n}\"")).collect();
    match n.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => n.concat(),
    }
}

/// The kind named `name`, with a note when it is a former name. An unknown name is an error
/// under `kind` that lists the kinds (and the nearest name); `more` are names of the caller's
/// own that are not analyses (an `eval` problem's `kinematics`), listed too.
pub fn kind(name: &str, more: &[&str]) -> Result<(&'static Kind, Option<String>), InputError> {
    let (name, note) = match FORMER.iter().find(|(old, _)| *old == name) {
        Some((old, new)) => (
            *new,
            Some(format!(
                "kind \"{old}\" is the former name of \"{new}\"; write kind = \"{new}\""
            )),
        ),
        None => (name, None),
    };
    if let Some(k) = KINDS.iter().find(|k| k.name == name) {
        return Ok((k, note));
    }
    let all: Vec<String> = KINDS
        .iter()
        .map(|k| k.name)
        .chain(more.iter().copied())
        .map(String::from)
        .collect();
    Err(InputError::new(
        "kind",
        format!(
            "unknown analysis \"{}\"{}; use {}",
            echo(name),
            did_you_mean(name, &all),
            choices(more)
        ),
    ))
}

/// A job's `[[analysis]]` table (or any object of `kind` and settings) validated into its
/// analysis, with the note of a former kind name. Errors are keyed within the table.
pub fn resolve(table: Value) -> Result<(Analysis, Option<String>), InputError> {
    let Value::Object(mut map) = table else {
        return Err(InputError::new(
            "",
            format!("give a table with a kind: {}", names()),
        ));
    };
    let name = kind_field(&map, &names(), "kind = ")?;
    map.remove("kind");
    let (k, note) = kind(&name, &[])?;
    let a = (k.resolve)(Value::Object(map)).map_err(|e| other_kinds(e, k))?;
    Ok((a, note))
}

/// An unknown key's error, with the kinds whose setting it is (a Voronoi `samples` given to a
/// `feasible` analysis: it belongs to "global_region" or "volume").
pub(crate) fn other_kinds(e: InputError, kind: &Kind) -> InputError {
    let Some(key) = e
        .message
        .strip_prefix("unknown field `")
        .and_then(|m| m.split('`').next())
    else {
        return e;
    };
    let owners: Vec<&str> = KINDS
        .iter()
        .filter(|k| k.name != kind.name && (k.keys)().contains(&key))
        .map(|k| k.name)
        .collect();
    if owners.is_empty() {
        return e;
    }
    let message = format!(
        "{}; \"{key}\" is a setting of kind {}, not of \"{}\"",
        e.message,
        or_list(owners),
        kind.name
    );
    InputError { message, ..e }
}

/// The `kind` of a table or problem, which must be a string; `choices` lists the kinds and
/// `add` is how a missing one is written (`kind = ` in TOML, `"kind": ` in JSON).
pub(crate) fn kind_field(
    map: &Map<String, Value>,
    choices: &str,
    add: &str,
) -> Result<String, InputError> {
    match map.get("kind") {
        Some(Value::String(s)) => Ok(s.clone()),
        Some(_) => Err(InputError::new(
            "kind",
            format!("must be a string: {choices}"),
        )),
        None => Err(InputError::new(
            "kind",
            format!("missing; add {add}{choices}"),
        )),
    }
}

/// Splits a problem's keys: the kind's settings (those of `kind`'s settings struct) and the
/// rest (the problem's stance), each to be checked by its own struct. `kind` itself goes to
/// neither.
pub fn split(kind: &Kind, mut problem: Map<String, Value>) -> (Value, Value) {
    problem.remove("kind");
    let keys = (kind.keys)();
    let mut own = Map::new();
    for k in keys {
        if let Some(v) = problem.remove(*k) {
            own.insert(k.to_string(), v);
        }
    }
    (Value::Object(own), Value::Object(problem))
}

/// The prefix that marks a non-finite number turned into a string (JSON has none: `eval`
/// reads Python's bare `NaN` and `Infinity` as such strings), so that the error names the
/// key that holds one.
pub const NON_FINITE: &str = "legfeas:non-finite:";

/// A JSON value as one of the typed specs, errors named by their path (`(file)` for the
/// whole value) with the fixes for unknown keys and non-finite numbers.
pub fn typed<T: serde::de::DeserializeOwned>(value: Value) -> Result<T, InputError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let mut inner = e.into_inner().to_string();
        let hint = if inner.starts_with("unknown field") {
            "; remove it or fix its spelling"
        } else if let Some(i) = inner.find(NON_FINITE) {
            let token: String = inner[i + NON_FINITE.len()..]
                .chars()
                .take_while(|c| *c != '"')
                .collect();
            inner = format!("is {token}");
            "; give a finite number"
        } else {
            ""
        };
        InputError::new(
            if path == "." { "(file)".into() } else { path },
            format!("{inner}{hint}"),
        )
    })
}

/// The field names of a struct that derives `Deserialize`: what serde hands its
/// deserializer (no hand-written list to keep in step with the struct).
pub fn fields_of<'de, T: Deserialize<'de>>() -> &'static [&'static str] {
    /// A deserializer that only records the fields a struct asks for.
    struct Fields<'a>(&'a mut &'static [&'static str]);

    #[derive(Debug)]
    struct Stop;
    impl std::fmt::Display for Stop {
        fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("fields recorded")
        }
    }
    impl std::error::Error for Stop {}
    impl de::Error for Stop {
        fn custom<M: std::fmt::Display>(_: M) -> Stop {
            Stop
        }
    }

    impl<'de> Deserializer<'de> for Fields<'_> {
        type Error = Stop;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
            Err(Stop)
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Stop> {
            *self.0 = fields;
            Err(Stop)
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes
            byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map enum
            identifier ignored_any
        }
    }

    let mut out: &'static [&'static str] = &[];
    let _ = T::deserialize(Fields(&mut out));
    out
}
