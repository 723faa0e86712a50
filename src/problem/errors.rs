//! Placing errors: a message about a key becomes `FILE:LINE:COLUMN: key `K`: message`.

use super::checks::Invalid;
use super::keypath::KeyPath;
use super::vehicle::CoefTable;
use serde::Deserialize;
use std::ops::Range;

/// Everything that can be wrong with a problem file.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    #[error("{file}: cannot read the file: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}{}: {}{message}", at(*.line, *.column), key.as_ref().map(|k| format!("key `{k}`: ")).unwrap_or_default())]
    Invalid {
        file: String,
        key: Option<String>,
        line: Option<usize>,
        column: Option<usize>,
        message: String,
    },
    /// Something wrong in a table's CSV file: the problem file and the `csv` key that named it
    /// (its line and column), then where in the CSV file and what.
    #[error("{file}{}: key `{key}`: {at_csv}", at(*.line, *.column))]
    Csv {
        file: String,
        key: String,
        line: Option<usize>,
        column: Option<usize>,
        at_csv: Box<CsvPlace>,
    },
}

/// A place in a table's CSV file, and what is wrong there.
#[derive(Debug)]
pub struct CsvPlace {
    /// The CSV file, as found from the problem file's folder.
    pub csv: String,
    /// The row: the line of the file (the header is row 1 when nothing precedes it).
    pub row: Option<u64>,
    /// The column: its number (from 1) and its header name.
    pub column: Option<(usize, String)>,
    pub message: String,
}

impl std::fmt::Display for CsvPlace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.csv)?;
        if let Some(row) = self.row {
            write!(f, ", row {row}")?;
        }
        if let Some((n, name)) = &self.column {
            write!(f, ", column {n} (`{name}`)")?;
        }
        write!(f, ": {}", self.message)
    }
}

fn at(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(":{l}:{c}"),
        (Some(l), None) => format!(":{l}"),
        _ => String::new(),
    }
}

/// An error at a place in the source, with the key when known.
pub(crate) fn located(
    source: &str,
    file: &str,
    span: Option<Range<usize>>,
    key: Option<String>,
    message: String,
) -> ProblemError {
    let (line, column) = span
        .map(|s| line_column(source, s.start))
        .map_or((None, None), |(l, c)| (Some(l), Some(c)));
    ProblemError::Invalid {
        file: file.to_string(),
        key,
        line,
        column,
        message,
    }
}

/// A serde error in words a user can act on: the dotted key, its place, what is wrong.
pub(crate) fn deserialize_error(source: &str, file: &str, e: &toml::de::Error) -> ProblemError {
    let message = e.message().trim().to_string();
    let Some(span) = e.span() else {
        return located(source, file, None, None, message);
    };
    // Not TOML at all: there is no key to name, only the place.
    if toml::de::DeTable::parse(source).is_err() {
        return located(
            source,
            file,
            Some(span),
            None,
            format!("invalid TOML: {message}"),
        );
    }
    let quoted = |prefix: &str| {
        message
            .strip_prefix(prefix)
            .and_then(|m| m.split('`').next())
            .map(str::to_string)
    };
    let (unknown, missing) = (quoted("unknown field `"), quoted("missing field `"));
    let Some((mut key, mut span)) = key_at(source, span.start, unknown.as_deref()) else {
        // A top-level key is missing: name it.
        if let Some(field) = &missing {
            let message = format!("missing required key `{field}`");
            return located(source, file, Some(span), Some(field.clone()), message);
        }
        return located(source, file, Some(span), None, message);
    };
    let mut message = message
        .replacen("unknown field", "unknown key", 1)
        .replace("expected f64", "expected a number");
    // The file as values, parsed once, for the keys the message leads to.
    let root: Option<toml::Value> = toml::from_str(source).ok();
    let value_at = |k: &str| KeyPath::parse(k)?.lookup(root.as_ref()?);
    if let Some(field) = missing {
        // A misspelt required key: name the misspelling where it is written.
        let near = value_at(&key).and_then(|t| t.as_table()).and_then(|t| {
            t.keys()
                .find(|k| *k != &field && strsim::levenshtein(k, &field) <= 2)
                .cloned()
        });
        match near {
            Some(written) => {
                key = format!("{key}.{written}");
                span = span_of(source, &key).unwrap_or(span);
                message =
                    format!("unknown key `{written}`; did you mean `{field}`, which is required?");
            }
            None => {
                key = format!("{key}.{field}");
                message = format!("missing required key `{field}`");
            }
        }
    }
    // serde's "data did not match any variant of untagged enum X" says nothing useful: explain.
    if let Some(name) = message
        .strip_prefix("data did not match any variant of untagged enum ")
        .map(str::to_string)
    {
        let values_help = "`values` must be a list of numbers (a table against mach or alpha_deg), \
                           or a list of rows of numbers (one row per mach value, one number per alpha_deg value)";
        message = match name.as_str() {
            "CoefConfig" => match value_at(&key) {
                Some(v @ toml::Value::Table(_)) => match CoefTable::deserialize(v.clone()) {
                    Err(inner) => {
                        let inner = inner.message().trim().to_string();
                        if let Some(field) = inner.strip_prefix("unknown field `").and_then(|m| m.split('`').next()) {
                            key = format!("{key}.{field}");
                            span = span_of(source, &key).unwrap_or(span);
                            inner.replacen("unknown field", "unknown key", 1)
                        } else if let Some(field) = inner.strip_prefix("missing field `").and_then(|m| m.split('`').next()) {
                            format!("a coefficient table is missing required key `{field}`")
                        } else if inner.contains("untagged enum TableValues") {
                            key = format!("{key}.values");
                            key.push_str(&value_at(&key).and_then(odd_value).unwrap_or_default());
                            span = span_of(source, &key).unwrap_or(span);
                            values_help.to_string()
                        } else {
                            inner
                        }
                    }
                    Ok(_) => "must be a number or a coefficient table".to_string(),
                },
                other => format!(
                    "must be a number or a table {{ mach = [...], alpha_deg = [...], values = [...] }}, got {}",
                    other.map_or("nothing", |v| v.type_str())
                ),
            },
            "TableValues" => {
                if let Some(odd) = value_at(&key).and_then(odd_value) {
                    key.push_str(&odd);
                    span = span_of(source, &key).unwrap_or(span);
                }
                values_help.to_string()
            }
            "PerElement" => "must be a number, or a list of numbers (one per table element)".to_string(),
            _ => message,
        };
    }
    // In a table chosen by a tag (`kind`, `law`) serde reports a wrong type, or a string that
    // names no variant, at the table: find the key inside it whose value it names.
    let found = message
        .strip_prefix("invalid type: ")
        .and_then(|m| m.split(", expected").next())
        .map(str::to_string)
        .or_else(|| quoted("unknown variant `").map(|v| format!("string {v:?}")));
    if let Some(found) = found.as_deref() {
        let table_at = |k: &str| value_at(k)?.as_table().map(|t| (k.to_string(), t));
        // serde may place it at another key of the tagged table: then search that table.
        let parent = key.rfind(['.', '[']).map(|i| &key[..i]);
        let tagged = parent
            .and_then(table_at)
            .filter(|(_, t)| t.contains_key("law") || t.contains_key("kind"));
        let child = table_at(&key)
            .and_then(|(k, t)| child_of_type(&k, t, found))
            .or_else(|| tagged.and_then(|(k, t)| child_of_type(&k, t, found)));
        if let Some(child) = child {
            key = child;
            span = span_of(source, &key).unwrap_or(span);
        }
    }
    located(source, file, Some(span), Some(key), message)
}

/// The first key inside `table` (at `key`), or inside its lists, whose value serde would
/// describe as `found` (`string "text"`, `boolean `true``, `integer `3``, `sequence`, `map`):
/// first among the lists' elements (a list inside a list of numbers), then among the values.
fn child_of_type(key: &str, table: &toml::Table, found: &str) -> Option<String> {
    fn search(v: &toml::Value, path: String, found: &str, elements_only: bool) -> Option<String> {
        let hit = match v {
            toml::Value::String(s) => found == format!("string {s:?}"),
            toml::Value::Boolean(b) => found == format!("boolean `{b}`"),
            toml::Value::Integer(i) => found == format!("integer `{i}`"),
            toml::Value::Array(_) => found == "sequence",
            toml::Value::Table(_) => found == "map",
            _ => false,
        };
        if hit && !elements_only {
            return Some(path);
        }
        match v {
            toml::Value::Array(a) => a
                .iter()
                .enumerate()
                .find_map(|(i, e)| search(e, format!("{path}[{i}]"), found, false)),
            _ => None,
        }
    }
    [true, false].into_iter().find_map(|elements_only| {
        table
            .iter()
            .find_map(|(k, v)| search(v, format!("{key}.{k}"), found, elements_only))
    })
}

/// A file that is not UTF-8 text, placed at its first bad byte.
pub(crate) fn not_utf8(bytes: &[u8], file: &str, e: &std::str::Utf8Error) -> ProblemError {
    let good = &bytes[..e.valid_up_to()];
    let text = String::from_utf8_lossy(good);
    let (line, column) = line_column(&text, text.len());
    ProblemError::Invalid {
        file: file.to_string(),
        key: None,
        line: Some(line),
        column: Some(column),
        message: format!(
            "the file is not UTF-8 text (byte 0x{:02x})",
            bytes[e.valid_up_to()]
        ),
    }
}

fn line_column(source: &str, offset: usize) -> (usize, usize) {
    let before = &source[..offset.min(source.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rfind('\n')
        .map_or(before.len(), |i| before.len() - i - 1)
        + 1;
    (line, column)
}

/// Source span of a dotted key's value (or of its deepest part in the file).
pub(crate) fn span_of(source: &str, key: &str) -> Option<Range<usize>> {
    KeyPath::parse(key)?.span(source)
}

/// An error in the CSV file `csv` of the table whose `csv` key is `key`, placed at that key.
pub(crate) fn csv_error(
    source: &str,
    file: &str,
    key: &str,
    csv: &str,
    row: Option<u64>,
    csv_column: Option<(usize, String)>,
    message: String,
) -> ProblemError {
    let (line, column) = span_of(source, key)
        .map(|s| line_column(source, s.start))
        .map_or((None, None), |(l, c)| (Some(l), Some(c)));
    ProblemError::Csv {
        file: file.to_string(),
        key: key.to_string(),
        line,
        column,
        at_csv: Box::new(CsvPlace {
            csv: csv.to_string(),
            row,
            column: csv_column,
            message,
        }),
    }
}

/// A validation error placed in the source.
pub(crate) fn place(source: &str, file: &str, inv: Invalid) -> ProblemError {
    located(
        source,
        file,
        span_of(source, &inv.key),
        Some(inv.key),
        inv.message,
    )
}

/// The dotted key at a byte offset: the innermost key or value whose span contains it, with that
/// span. Header tables (`[a.b]`, `[[a]]`) span only their header line, so every node is searched.
/// With `child`, that key inside the found table is returned instead (it names an unknown key).
fn key_at(source: &str, offset: usize, child: Option<&str>) -> Option<(String, Range<usize>)> {
    use toml::de::{DeTable, DeValue};
    type Span = Range<usize>;
    fn walk(v: &DeValue, path: &str, out: &mut Vec<(String, Span, Span)>) {
        match v {
            DeValue::Table(t) => {
                for (k, v) in t.iter() {
                    let p = if path.is_empty() {
                        k.get_ref().to_string()
                    } else {
                        format!("{path}.{}", k.get_ref())
                    };
                    out.push((p.clone(), k.span(), v.span()));
                    walk(v.get_ref(), &p, out);
                }
            }
            DeValue::Array(a) => {
                for (i, v) in a.iter().enumerate() {
                    let p = format!("{path}[{i}]");
                    out.push((p.clone(), v.span(), v.span()));
                    walk(v.get_ref(), &p, out);
                }
            }
            _ => {}
        }
    }
    let root = DeTable::parse(source).ok()?;
    let mut nodes = Vec::new();
    walk(&DeValue::Table(root.get_ref().clone()), "", &mut nodes);
    // Smallest span containing the offset; on a tie the deeper key (`[[a]]` is both `a` and `a[0]`).
    let (key, span) = nodes
        .iter()
        .flat_map(|(p, ks, vs)| [(p, ks), (p, vs)])
        .filter(|(_, s)| s.start <= offset && offset <= s.end)
        .min_by_key(|(p, s)| (s.end - s.start, usize::MAX - p.len()))
        .map(|(p, s)| (p.clone(), s.clone()))?;
    if let Some(c) = child {
        let want = format!("{key}.{c}");
        if let Some((p, ks, _)) = nodes.iter().find(|(p, ..)| *p == want) {
            return Some((p.clone(), ks.clone()));
        }
    }
    Some((key, span))
}

/// Where a `values` array breaks its form (a list of numbers, or a list of rows of numbers, as
/// its first element says): the index of its first element that does not fit (`[i]` or
/// `[i][j]`), if any.
fn odd_value(values: &toml::Value) -> Option<String> {
    let number = |v: &toml::Value| v.is_integer() || v.is_float();
    let a = values.as_array()?;
    if !a.first().is_some_and(toml::Value::is_array) {
        return a.iter().position(|v| !number(v)).map(|i| format!("[{i}]"));
    }
    a.iter()
        .enumerate()
        .find_map(|(i, row)| match row.as_array() {
            None => Some(format!("[{i}]")),
            Some(r) => r
                .iter()
                .position(|v| !number(v))
                .map(|j| format!("[{i}][{j}]")),
        })
}
