//! The text of a study file in its format, JSON or TOML, and `--set` overrides on it.
//!
//! Both formats become the same JSON text before the study is read, so they share one set of
//! types, checks and key-path messages, and a TOML study has the hash of its JSON twin (the
//! hash is of the parsed document: see [`crate::Study::hash`]). The format is chosen by the
//! file's extension: `.toml` is TOML, anything else JSON. A UTF-8 byte-order mark at the start
//! is skipped in both.
//!
//! The document is held as a [`Tree`], which keeps the keys of every object in file order
//! (the order of the axes of a `grid` is the order of its runs).

use std::fmt;
use std::path::Path;

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::ser::{Serialize, SerializeMap, SerializeSeq, Serializer};

use crate::definition::error::StudyError;

/// The key TOML's deserialiser uses for a date-time (which a study never holds).
const TOML_DATETIME: &str = "$__toml_private_datetime";

/// The format of a study file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// JSON (RFC 8259), the contract's format.
    Json,
    /// TOML 1.0: the same document, with comments.
    Toml,
}

impl Format {
    /// The format of the file at `path`: TOML for a `.toml` extension, JSON otherwise.
    pub fn of(path: &Path) -> Format {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("toml") => Format::Toml,
            _ => Format::Json,
        }
    }

    /// `JSON` or `TOML`, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Format::Json => "JSON",
            Format::Toml => "TOML",
        }
    }
}

/// A parsed document with the keys of every object in file order.
#[derive(Debug, Clone, PartialEq)]
pub enum Tree {
    /// JSON `null` (TOML has none).
    Null,
    /// `true` or `false`.
    Bool(bool),
    /// A number as JSON would hold it: an integer stays an integer, a float a float.
    Number(serde_json::Number),
    /// A string.
    String(String),
    /// An array.
    Array(Vec<Tree>),
    /// An object (a TOML table), keys in file order.
    Object(Vec<(String, Tree)>),
}

/// The deepest nesting of objects and lists a study document may have: far beyond any key of
/// the schema, and below the recursion limit (128) of the JSON reader the tree is handed to.
pub const MAX_DEPTH: usize = 120;

impl Tree {
    /// The key path of the first value nested deeper than [`MAX_DEPTH`] objects and lists
    /// (`road.a.a...`), `None` when the whole tree is within it.
    pub fn too_deep(&self) -> Option<String> {
        fn walk(node: &Tree, depth: usize, at: &mut String) -> bool {
            let nested = matches!(node, Tree::Object(_) | Tree::Array(_));
            if nested && depth >= MAX_DEPTH {
                return true;
            }
            match node {
                Tree::Object(entries) => entries.iter().any(|(k, v)| {
                    let len = at.len();
                    *at = join(at, k);
                    let deep = walk(v, depth + 1, at);
                    if !deep {
                        at.truncate(len);
                    }
                    deep
                }),
                Tree::Array(items) => items.iter().enumerate().any(|(i, v)| {
                    let len = at.len();
                    at.push_str(&format!("[{i}]"));
                    let deep = walk(v, depth + 1, at);
                    if !deep {
                        at.truncate(len);
                    }
                    deep
                }),
                _ => false,
            }
        }
        let mut at = String::new();
        walk(self, 0, &mut at).then_some(at)
    }

    /// The entry at `key` of an object.
    pub fn get(&self, key: &str) -> Option<&Tree> {
        match self {
            Tree::Object(entries) => entries.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    /// The JSON text of the tree, keys in file order.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a tree serialises")
    }

    /// The tree as a [`serde_json::Value`] (keys sorted).
    pub fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a tree serialises")
    }

    /// The tree of a JSON value (keys in the value's order).
    pub fn from_value(value: &serde_json::Value) -> Tree {
        serde_json::from_value(value.clone()).expect("a JSON value is a tree")
    }

    /// The first value that JSON cannot hold (a TOML date-time or a non-finite float), with
    /// its key path and what it is.
    fn first_foreign(&self, key: &str) -> Option<(String, &'static str)> {
        match self {
            Tree::Object(entries) => {
                if entries.iter().any(|(k, _)| k == TOML_DATETIME) {
                    return Some((key.to_owned(), "a TOML date-time"));
                }
                entries
                    .iter()
                    .find_map(|(k, v)| v.first_foreign(&join(key, k)))
            }
            Tree::Array(items) => items
                .iter()
                .enumerate()
                .find_map(|(i, v)| v.first_foreign(&format!("{key}[{i}]"))),
            _ => None,
        }
    }
}

fn join(key: &str, name: &str) -> String {
    if key.is_empty() {
        name.to_owned()
    } else {
        format!("{key}.{name}")
    }
}

impl<'de> Deserialize<'de> for Tree {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(TreeVisitor)
    }
}

struct TreeVisitor;

impl<'de> Visitor<'de> for TreeVisitor {
    type Value = Tree;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a value")
    }

    fn visit_bool<E>(self, v: bool) -> Result<Tree, E> {
        Ok(Tree::Bool(v))
    }

    fn visit_i64<E>(self, v: i64) -> Result<Tree, E> {
        Ok(Tree::Number(v.into()))
    }

    fn visit_u64<E>(self, v: u64) -> Result<Tree, E> {
        Ok(Tree::Number(v.into()))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Tree, E> {
        serde_json::Number::from_f64(v)
            .map(Tree::Number)
            .ok_or_else(|| {
                E::custom(format_args!(
                    "{v} is not a finite number: give a finite one"
                ))
            })
    }

    fn visit_str<E>(self, v: &str) -> Result<Tree, E> {
        Ok(Tree::String(v.to_owned()))
    }

    fn visit_string<E>(self, v: String) -> Result<Tree, E> {
        Ok(Tree::String(v))
    }

    fn visit_unit<E>(self) -> Result<Tree, E> {
        Ok(Tree::Null)
    }

    fn visit_none<E>(self) -> Result<Tree, E> {
        Ok(Tree::Null)
    }

    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Tree, D::Error> {
        Tree::deserialize(d)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Tree, A::Error> {
        let mut items = Vec::new();
        while let Some(v) = seq.next_element()? {
            items.push(v);
        }
        Ok(Tree::Array(items))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Tree, A::Error> {
        let mut entries: Vec<(String, Tree)> = Vec::new();
        while let Some(key) = map.next_key::<String>()? {
            let value = map.next_value()?;
            // JSON's last-one-wins, as `serde_json::Value` reads a repeated key.
            if let Some(slot) = entries.iter_mut().find(|(k, _)| *k == key) {
                slot.1 = value;
            } else {
                entries.push((key, value));
            }
        }
        Ok(Tree::Object(entries))
    }
}

impl Serialize for Tree {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Tree::Null => s.serialize_unit(),
            Tree::Bool(b) => s.serialize_bool(*b),
            Tree::Number(n) => n.serialize(s),
            Tree::String(v) => s.serialize_str(v),
            Tree::Array(items) => {
                let mut seq = s.serialize_seq(Some(items.len()))?;
                for v in items {
                    seq.serialize_element(v)?;
                }
                seq.end()
            }
            Tree::Object(entries) => {
                let mut map = s.serialize_map(Some(entries.len()))?;
                for (k, v) in entries {
                    map.serialize_entry(k, v)?;
                }
                map.end()
            }
        }
    }
}

/// A `--set PATH=VALUE` option: a value that replaces (or adds) the one at a key path of the
/// study document before the study is read, so that it is typed, checked and hashed exactly as
/// if the file said it.
///
/// `PATH` is a dotted key path as in error messages and axis paths (`t_max_s`, `vehicle.c_tf`,
/// `road.parts[1].height_m`, `sweep[0].grid.speed_kmh`); missing tables on the way are
/// created. `VALUE` is read as JSON (`3`, `[40, 60]`, `{"linspace": [1, 2, 3]}`, `"C"`), and
/// as a plain string when it is not JSON (`road.class=C`). Setting one of two alternative
/// spellings of a quantity removes the other at the same level (`speed_kmh`/`speed_m_s`,
/// `start_s`/`start_m`, `class`/`gd_n0_m3`).
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The option as given, `PATH=VALUE` (for messages).
    pub given: String,
    /// The key path, split into names and array indices.
    steps: Vec<Step>,
    /// The value to put there.
    value: Tree,
}

#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// Alternative spellings of one quantity: setting one removes the other.
const ALTERNATIVES: [(&str, &str); 3] = [
    ("speed_kmh", "speed_m_s"),
    ("start_s", "start_m"),
    ("class", "gd_n0_m3"),
];

/// The steps of a `--set` key path: names joined by dots, `[i]` for list entries, and a name
/// in double quotes where it holds dots itself (an axis path as a key of `grid`, `zip` or
/// `sample.ranges`: `sweep[0].grid."road.amplitude_m"`).
fn key_path_steps(path: &str) -> Result<Vec<Step>, String> {
    let not_a_path = || {
        format!(
            "`{path}` is not a key path: write names joined by dots, with [i] for list entries, e.g. road.parts[1].height_m, and an axis key in double quotes, e.g. sweep[0].grid.\"road.amplitude_m\""
        )
    };
    let mut steps = Vec::new();
    let mut rest = path;
    loop {
        let name = if let Some(quoted) = rest.strip_prefix('"') {
            let (name, after) = quoted.split_once('"').ok_or_else(not_a_path)?;
            rest = after;
            name
        } else {
            let end = rest.find(['.', '[']).unwrap_or(rest.len());
            let (name, after) = rest.split_at(end);
            if !name
                .chars()
                .all(|c| c.is_alphanumeric() || "_$-".contains(c))
            {
                return Err(not_a_path());
            }
            rest = after;
            name
        };
        if name.is_empty() {
            return Err(not_a_path());
        }
        steps.push(Step::Key(name.to_owned()));
        while let Some(r) = rest.strip_prefix('[') {
            let Some((i, r)) = r
                .split_once(']')
                .and_then(|(i, r)| i.parse::<usize>().ok().map(|i| (i, r)))
            else {
                return Err(format!(
                    "`{path}`: a list index is written [i] with a whole number i, e.g. sweep[0].grid.speed_kmh"
                ));
            };
            steps.push(Step::Index(i));
            rest = r;
        }
        match rest.strip_prefix('.') {
            Some(r) => rest = r,
            None if rest.is_empty() => return Ok(steps),
            None => return Err(not_a_path()),
        }
    }
}

impl Override {
    /// Reads `PATH=VALUE`; the error says what is wrong with it.
    pub fn parse(given: &str) -> Result<Override, String> {
        let Some((path, value)) = given.split_once('=') else {
            return Err(format!(
                "`{given}` has no `=`: write PATH=VALUE, e.g. vehicle.c_tf=2000"
            ));
        };
        let path = path.trim();
        let steps = key_path_steps(path)?;
        let value = serde_json::from_str::<Tree>(value.trim())
            .unwrap_or_else(|_| Tree::String(value.to_owned()));
        Ok(Override {
            given: given.to_owned(),
            steps,
            value,
        })
    }

    /// The key path as written in error messages (`sweep[0].grid.speed_kmh`).
    pub fn path(&self) -> String {
        let mut out = String::new();
        for step in &self.steps {
            match step {
                Step::Key(k) => {
                    if !out.is_empty() {
                        out.push('.');
                    }
                    out.push_str(k);
                }
                Step::Index(i) => out.push_str(&format!("[{i}]")),
            }
        }
        out
    }

    /// Whether an error at `key` concerns the value this option set: the key is the path, a
    /// key inside it, or the (named) object that holds it (`--set tyre.envelope=point` and
    /// an error at `tyre`).
    pub fn covers(&self, key: &str) -> bool {
        let path = self.path();
        let inside = |outer: &str, inner: &str| {
            inner
                .strip_prefix(outer)
                .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
        };
        key == path || inside(&path, key) || (!key.is_empty() && inside(key, &path))
    }

    /// Puts the value into `tree`.
    pub fn apply(&self, tree: &mut Tree) -> Result<(), String> {
        let mut node = tree;
        let mut at = String::new();
        for (k, step) in self.steps.iter().enumerate() {
            let last = k + 1 == self.steps.len();
            match step {
                Step::Key(name) => {
                    if matches!(node, Tree::Null) {
                        *node = Tree::Object(Vec::new());
                    }
                    let Tree::Object(entries) = node else {
                        return Err(format!(
                            "`{at}` is not a table, so it has no key `{name}`: set `{at}` itself"
                        ));
                    };
                    if last {
                        for (a, b) in ALTERNATIVES {
                            let other = if name == a {
                                b
                            } else if name == b {
                                a
                            } else {
                                continue;
                            };
                            entries.retain(|(key, _)| key != other);
                        }
                    }
                    let i = match entries.iter().position(|(key, _)| key == name) {
                        Some(i) => i,
                        None => {
                            entries.push((name.clone(), Tree::Null));
                            entries.len() - 1
                        }
                    };
                    at = join(&at, name);
                    node = &mut entries[i].1;
                }
                Step::Index(i) => {
                    let Tree::Array(items) = node else {
                        return Err(format!("`{at}` is not a list: drop the [{i}]"));
                    };
                    let len = items.len();
                    let Some(slot) = items.get_mut(*i) else {
                        return Err(format!(
                            "`{at}` has {len} entries (indices 0 to {}): no entry [{i}]",
                            len.saturating_sub(1)
                        ));
                    };
                    at = format!("{at}[{i}]");
                    node = slot;
                }
            }
        }
        *node = self.value.clone();
        Ok(())
    }
}

/// The largest study or vehicle file read [bytes]: far above any written by hand or generated
/// (a million listed axis values take some 20 MB), and a bound on what a wrong path (a log file,
/// an image) makes ridesweep allocate.
pub const MAX_DOCUMENT_BYTES: u64 = 256 << 20;

/// The bytes of the study or vehicle file at `path`. Only a regular file of at most
/// [`MAX_DOCUMENT_BYTES`] is read: a FIFO would block the read forever and a device
/// (`/dev/zero`) never end it, filling the memory.
pub(crate) fn read_document(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::{Error, ErrorKind, Read};
    let too_large = || {
        Error::new(
            ErrorKind::InvalidInput,
            format!(
                "larger than the {} MiB a study or vehicle file may have",
                MAX_DOCUMENT_BYTES >> 20
            ),
        )
    };
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            "not a regular file (a directory, FIFO or device)",
        ));
    }
    if meta.len() > MAX_DOCUMENT_BYTES {
        return Err(too_large());
    }
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    std::fs::File::open(path)?
        .take(MAX_DOCUMENT_BYTES + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_DOCUMENT_BYTES {
        return Err(too_large()); // it grew while being read
    }
    Ok(bytes)
}

/// The bytes of a study or vehicle file (`what`) as text: a file that is not UTF-8 is a bad
/// study file (naming the line and byte), not an I/O error.
pub(crate) fn utf8(bytes: Vec<u8>, path: &Path, what: &'static str) -> Result<String, StudyError> {
    String::from_utf8(bytes).map_err(|e| {
        let offset = e.utf8_error().valid_up_to();
        let line = 1 + e.as_bytes()[..offset]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        StudyError::NotUtf8 {
            file: path.to_owned(),
            what,
            line,
            offset,
        }
    })
}

/// The text without a leading UTF-8 byte-order mark.
pub fn without_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

/// 1-based line and column (in characters) of byte `offset` of `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[start..].chars().count() + 1)
}

/// The key path (`sweep[0].grid.speed_kmh[1]`) and value of the first float of `table` that
/// is not finite, in file order.
fn first_non_finite(table: &toml::Table, prefix: &str) -> Option<(String, f64)> {
    fn walk(v: &toml::Value, at: String) -> Option<(String, f64)> {
        match v {
            toml::Value::Float(f) if !f.is_finite() => Some((at, *f)),
            toml::Value::Table(t) => first_non_finite(t, &at),
            toml::Value::Array(a) => a
                .iter()
                .enumerate()
                .find_map(|(i, v)| walk(v, format!("{at}[{i}]"))),
            _ => None,
        }
    }
    table.iter().find_map(|(k, v)| {
        let at = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        walk(v, at)
    })
}

/// Parses the text of a study file of `format` (BOM already removed) into a tree.
pub fn parse(text: &str, format: Format, file: &Path) -> Result<Tree, StudyError> {
    let tree = match format {
        Format::Json => {
            let mut de = serde_json::Deserializer::from_str(text);
            let tree = Tree::deserialize(&mut de).and_then(|t| de.end().map(|()| t));
            tree.map_err(|e| StudyError::Syntax {
                file: file.to_owned(),
                format: format.name(),
                line: e.line(),
                column: e.column(),
                message: without_position(e.to_string(), e.line(), e.column()),
            })?
        }
        Format::Toml => toml::from_str::<Tree>(text).map_err(|e| {
            // Valid TOML with a value JSON cannot hold (`nan`, `inf`): name its key, it is
            // no syntax error.
            if let Some((key, v)) = toml::from_str::<toml::Table>(text)
                .ok()
                .and_then(|t| first_non_finite(&t, ""))
            {
                return StudyError::Shape {
                    file: file.to_owned(),
                    key,
                    message: format!("{v} is not a finite number: give a finite one"),
                };
            }
            let (line, column) = line_column(text, e.span().map_or(0, |s| s.start));
            StudyError::Syntax {
                file: file.to_owned(),
                format: format.name(),
                line,
                column,
                message: e.message().trim_end().to_owned(),
            }
        })?,
    };
    if let Some((key, what)) = tree.first_foreign("") {
        let expected = expected_at(&key);
        return Err(StudyError::Shape {
            file: file.to_owned(),
            key,
            message: format!("invalid type: {what}, expected {expected}"),
        });
    }
    Ok(tree)
}

/// What the value at key path `key` must be, in words: the range of a number a run sets
/// (`t_max_s`, `road.amplitude_m`, `vehicle.k_tf`, ...), text for a text-valued key, and any
/// value a study file holds where the path says nothing.
fn expected_at(key: &str) -> String {
    use crate::definition::path::Target;
    use crate::definition::spec::limits;
    let range = match Target::parse(key) {
        Some(Target::SpeedKmh) => limits::run_setting("speed_kmh"),
        Some(Target::SpeedMS) => limits::run_setting("speed_m_s"),
        Some(Target::TMax) => limits::run_setting("t_max_s"),
        Some(Target::Road(at)) => limits::road_setting(at.field.name()),
        Some(Target::Vehicle(name)) => limits::vehicle_parameter(name).map(|(r, _)| r),
        Some(Target::Ride(key)) => limits::ride_setting(key.key()),
        Some(Target::Text(_)) => return "a text in quotes, e.g. \"...\"".to_owned(),
        Some(Target::TyreLength | Target::Solver(_)) => return "a number".to_owned(),
        None => return "a number, a string, a list or a table".to_owned(),
    };
    match range {
        Some(r) => format!("a number: {}", r.expected),
        None => "a number".to_owned(),
    }
}

/// serde_json appends ` at line L column C`; the study error says it once, in its own words.
pub(crate) fn without_position(message: String, line: usize, column: usize) -> String {
    let suffix = format!(" at line {line} column {column}");
    match message.strip_suffix(&suffix) {
        Some(stripped) => stripped.to_owned(),
        None => message,
    }
}

/// `message` without a trailing ` at line L column C` (whatever L and C).
pub(crate) fn without_any_position(message: &str) -> String {
    if let Some(at) = message.rfind(" at line ") {
        let rest = &message[at + " at line ".len()..];
        if let Some((l, c)) = rest.split_once(" column ")
            && !l.is_empty()
            && !c.is_empty()
            && l.chars().chain(c.chars()).all(|ch| ch.is_ascii_digit())
        {
            return message[..at].to_owned();
        }
    }
    message.to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toml(text: &str) -> Result<Tree, StudyError> {
        parse(text, Format::Toml, Path::new("s.toml"))
    }

    #[test]
    fn a_date_where_a_number_belongs_says_which_number() {
        let e = toml("t_max_s = 1979-05-27\n").unwrap_err().to_string();
        assert_eq!(
            e,
            "s.toml: t_max_s: invalid type: a TOML date-time, expected a number: a finite duration greater than zero and at most 86400 s (one day)"
        );
        let e = toml("[road]\nclass = 1979-05-27\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.ends_with("expected a text in quotes, e.g. \"...\""),
            "{e}"
        );
        let e = toml("when = 1979-05-27\n").unwrap_err().to_string();
        assert!(
            e.ends_with("expected a number, a string, a list or a table"),
            "{e}"
        );
    }

    #[test]
    fn toml_keeps_file_order_and_the_json_number_kinds() {
        let t = toml("z = 1\na = 2.0\n[m]\ny = \"s\"\nb = [1, 2.5]\n").unwrap();
        assert_eq!(t.to_json(), r#"{"z":1,"a":2.0,"m":{"y":"s","b":[1,2.5]}}"#);
        let j = parse(
            r#"{"z": 1, "a": 2.0, "m": {"y": "s", "b": [1, 2.5]}}"#,
            Format::Json,
            Path::new("s.json"),
        )
        .unwrap();
        assert_eq!(j, t);
    }

    #[test]
    fn toml_syntax_errors_give_line_and_column() {
        let e = toml("name = \"x\"\n\nt_max_s = = 3\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("s.toml: invalid TOML at line 3 column 11: "),
            "{e}"
        );
        let e = toml("a = 1\n  b = [1,\n").unwrap_err().to_string();
        assert!(e.contains("invalid TOML at line 2"), "{e}");
    }

    #[test]
    fn values_json_cannot_hold_are_refused_with_their_key() {
        let e = toml("[road]\nwhen = 1979-05-27\n").unwrap_err().to_string();
        assert!(
            e.contains("road.when: invalid type: a TOML date-time"),
            "{e}"
        );
        // `nan` and `inf` are TOML: the key is named, not "fix the TOML syntax".
        let e = toml("[road]\nheight_m = [0.1, nan]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("road.height_m[1]: NaN is not a finite number") && !e.contains("syntax"),
            "{e}"
        );
        let e = toml("name = \"x\"\nt_max_s = -inf\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t_max_s: -inf is not a finite number"), "{e}");
    }

    #[test]
    fn overrides_set_typed_values_and_replace_the_other_spelling() {
        let mut t = parse(
            r#"{"speed_m_s": 5, "vehicle": {"preset": "gaz66"}, "sweep": [{"grid": {"a": [1]}}]}"#,
            Format::Json,
            Path::new("s.json"),
        )
        .unwrap();
        for given in [
            "vehicle.c_tf=2000",
            "speed_kmh=40.5",
            "road.class=C",
            "sweep[0].grid.b=[1, 2]",
            "name=\"x=y\"",
        ] {
            Override::parse(given).unwrap().apply(&mut t).unwrap();
        }
        assert_eq!(
            t.to_json(),
            r#"{"vehicle":{"preset":"gaz66","c_tf":2000},"sweep":[{"grid":{"a":[1],"b":[1,2]}}],"speed_kmh":40.5,"road":{"class":"C"},"name":"x=y"}"#
        );
        let o = Override::parse("sweep[3].grid.a=1").unwrap();
        assert_eq!(o.path(), "sweep[3].grid.a");
        assert!(o.covers("sweep[3].grid.a[0]") && !o.covers("sweep[3].grid.ab"));
        let e = o.apply(&mut t).unwrap_err();
        assert_eq!(e, "`sweep` has 1 entries (indices 0 to 0): no entry [3]");
        let e = Override::parse("vehicle.c_tf.x=1")
            .unwrap()
            .apply(&mut t)
            .unwrap_err();
        assert!(e.contains("`vehicle.c_tf` is not a table"), "{e}");
        assert!(
            Override::parse("vehicle.c_tf")
                .unwrap_err()
                .contains("no `=`")
        );
        assert!(
            Override::parse("a..b=1")
                .unwrap_err()
                .contains("not a key path")
        );
        assert!(Override::parse("a[x]=1").unwrap_err().contains("[i]"));
        // An axis key holds dots: it is written in double quotes (no way to set it before).
        let mut t = parse(
            r#"{"sweep": [{"grid": {"road.amplitude_m": [0.01], "speed_kmh": [40]}}]}"#,
            Format::Json,
            Path::new("s.json"),
        )
        .unwrap();
        let o = Override::parse(r#"sweep[0].grid."road.amplitude_m"=[0.02, 0.03]"#).unwrap();
        assert_eq!(o.path(), "sweep[0].grid.road.amplitude_m");
        o.apply(&mut t).unwrap();
        assert_eq!(
            t.to_json(),
            r#"{"sweep":[{"grid":{"road.amplitude_m":[0.02,0.03],"speed_kmh":[40]}}]}"#
        );
        for bad in [
            r#"sweep[0].grid."road.amplitude_m=1"#,
            r#"a."b"c=1"#,
            r#"a.""=1"#,
        ] {
            assert!(
                Override::parse(bad).unwrap_err().contains("not a key path"),
                "{bad}"
            );
        }
    }

    #[test]
    fn format_follows_the_extension_and_the_bom_is_skipped() {
        assert_eq!(Format::of(Path::new("a/b.TOML")), Format::Toml);
        assert_eq!(Format::of(Path::new("a/b.json")), Format::Json);
        assert_eq!(Format::of(Path::new("b")), Format::Json);
        assert_eq!(without_bom("\u{feff}{}"), "{}");
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
    }
}
