//! Reading case files: TOML text → [`Case`], with `--set key.path=value` overrides, unknown
//! keys rejected by name ("did you mean"), and the physical checks of [`crate::case_check`].
//!
//! The schema is the serialised `Case::default()`: a key the default does not have is unknown.

use crate::case::Case;
use crate::case_check;
use std::fmt;
use std::path::Path;
use toml::{Table, Value};

/// A problem with a case file or an override, with where it is.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseError {
    /// File (or `--set`) the problem is in.
    pub source: String,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// Dotted key, where known.
    pub key: Option<String>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for CaseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.source)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": key `{k}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for CaseError {}

/// Reads a case file and applies `overrides` (each `a.b=value`), then checks it.
pub fn load_case(path: &Path, overrides: &[String]) -> Result<Case, CaseError> {
    let source = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| CaseError {
        source: source.clone(),
        line: None,
        key: None,
        message: format!("cannot read case file: {e}"),
    })?;
    parse_case(&text, &source, overrides)
}

/// Parses case text (named `source` in errors), applies overrides, checks the result.
pub fn parse_case(text: &str, source: &str, overrides: &[String]) -> Result<Case, CaseError> {
    let user: Table = text.parse::<Table>().map_err(|e| {
        let line = e.span().map(|s| line_of_offset(text, s.start));
        CaseError {
            source: source.into(),
            line,
            key: None,
            message: format!("not valid TOML: {}", e.message()),
        }
    })?;
    let schema = schema();
    let mut merged = schema.clone();
    merge_checked(&mut merged, &user, &schema, "", text, source)?;
    for ov in overrides {
        apply_override(&mut merged, &schema, ov)?;
    }
    let case: Case = Value::Table(merged.clone())
        .try_into()
        .map_err(|e: toml::de::Error| {
            let key = culprit_key(&merged, &schema);
            CaseError {
                source: source.into(),
                line: key.as_deref().and_then(|k| line_of_key(text, k)),
                key,
                message: e.message().to_string(),
            }
        })?;
    case_check::check(&case).map_err(|(key, message)| CaseError {
        source: source.into(),
        line: line_of_key(text, &key),
        key: Some(key),
        message,
    })?;
    Ok(case)
}

/// The case as TOML text (what `simulate` writes as RUN/case.toml).
pub fn to_toml(case: &Case) -> String {
    toml::to_string_pretty(case).unwrap_or_default()
}

fn schema() -> Table {
    match Value::try_from(Case::default()) {
        Ok(Value::Table(t)) => t,
        _ => Table::new(),
    }
}

fn merge_checked(
    into: &mut Table,
    user: &Table,
    schema: &Table,
    prefix: &str,
    text: &str,
    source: &str,
) -> Result<(), CaseError> {
    for (k, v) in user {
        let dotted = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let Some(expected) = schema.get(k) else {
            return Err(unknown_key(
                &dotted,
                k,
                schema,
                line_of_key(text, &dotted),
                source,
            ));
        };
        match (expected, v) {
            (Value::Table(s), Value::Table(u)) => {
                if let Some(Value::Table(dst)) = into.get_mut(k) {
                    merge_checked(dst, u, s, &dotted, text, source)?;
                }
            }
            (Value::Table(_), _) => {
                return Err(CaseError {
                    source: source.into(),
                    line: line_of_key(text, &dotted),
                    key: Some(dotted),
                    message: "expected a section (table), got a value".into(),
                })
            }
            (Value::Float(_), Value::Integer(i)) => {
                // `length_m = 1` means 1.0.
                into.insert(k.clone(), Value::Float(*i as f64));
            }
            _ => {
                into.insert(k.clone(), v.clone());
            }
        }
    }
    Ok(())
}

fn unknown_key(
    dotted: &str,
    k: &str,
    schema: &Table,
    line: Option<usize>,
    source: &str,
) -> CaseError {
    let best = schema
        .keys()
        .map(|c| (strsim::jaro_winkler(k, c), c))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let hint = match best {
        Some((score, c)) if score > 0.8 => format!(" (did you mean `{c}`?)"),
        _ => {
            let known: Vec<&str> = schema.keys().map(String::as_str).collect();
            format!(" (known keys here: {})", known.join(", "))
        }
    };
    CaseError {
        source: source.into(),
        line,
        key: Some(dotted.into()),
        message: format!("unknown key{hint}"),
    }
}

/// Applies one `a.b=value` override; the value is TOML (a bare word is taken as a string).
fn apply_override(merged: &mut Table, schema: &Table, ov: &str) -> Result<(), CaseError> {
    let err = |key: Option<String>, message: String| CaseError {
        source: format!("--set {ov}"),
        line: None,
        key,
        message,
    };
    let Some((path, raw)) = ov.split_once('=') else {
        return Err(err(None, "expected KEY.PATH=VALUE".into()));
    };
    let path = path.trim();
    let parts: Vec<&str> = path.split('.').collect();
    let mut table = merged;
    let mut sch = schema;
    for (i, part) in parts.iter().enumerate() {
        let Some(expected) = sch.get(*part) else {
            let e = unknown_key(path, part, sch, None, &format!("--set {ov}"));
            return Err(e);
        };
        if i + 1 == parts.len() {
            if expected.is_table() {
                return Err(err(Some(path.into()), "is a section, not a value".into()));
            }
            let value = match (expected, parse_value(raw.trim())) {
                (Value::Float(_), Value::Integer(i)) => Value::Float(i as f64),
                (_, v) => v,
            };
            table.insert((*part).to_string(), value);
            return Ok(());
        }
        let (Value::Table(s), Some(Value::Table(t))) = (expected, table.get_mut(*part)) else {
            return Err(err(
                Some(path.into()),
                format!("`{part}` is a value, not a section"),
            ));
        };
        sch = s;
        table = t;
    }
    Err(err(None, "expected KEY.PATH=VALUE".into()))
}

fn parse_value(raw: &str) -> Value {
    format!("v = {raw}")
        .parse::<Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(raw.to_string()))
}

fn line_of_offset(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Line of `section.key` (or a top-level `key`) in the text, by a plain scan of `[section]`
/// headers and `key =` lines.
fn line_of_key(text: &str, dotted: &str) -> Option<usize> {
    let (section, key) = match dotted.rsplit_once('.') {
        Some((s, k)) => (s, k),
        None => ("", dotted),
    };
    let mut current = String::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if let Some(h) = l.strip_prefix('[') {
            current = h.trim_end_matches(']').trim().to_string();
            if current == dotted {
                return Some(i + 1);
            }
            continue;
        }
        if current == section {
            if let Some((k, _)) = l.split_once('=') {
                if k.trim() == key {
                    return Some(i + 1);
                }
            }
        }
    }
    None
}

/// The dotted key whose value fails to deserialise: each leaf of `merged` is tried alone on
/// top of the defaults.
fn culprit_key(merged: &Table, schema: &Table) -> Option<String> {
    let mut leaves = Vec::new();
    collect_leaves(merged, "", &mut leaves);
    leaves.into_iter().find_map(|(path, value)| {
        let mut trial = schema.clone();
        set_path(&mut trial, &path, value);
        let ok = Value::Table(trial).try_into::<Case>().is_ok();
        (!ok).then(|| path.join("."))
    })
}

fn collect_leaves(t: &Table, prefix: &str, out: &mut Vec<(Vec<String>, Value)>) {
    for (k, v) in t {
        let path: Vec<String> = if prefix.is_empty() {
            vec![k.clone()]
        } else {
            prefix
                .split('.')
                .map(String::from)
                .chain([k.clone()])
                .collect()
        };
        match v {
            Value::Table(sub) => collect_leaves(sub, &path.join("."), out),
            _ => out.push((path, v.clone())),
        }
    }
}

fn set_path(t: &mut Table, path: &[String], value: Value) {
    match path {
        [last] => {
            t.insert(last.clone(), value);
        }
        [first, rest @ ..] => {
            if let Some(Value::Table(sub)) = t.get_mut(first) {
                set_path(sub, rest, value);
            }
        }
        [] => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_paper_default() {
        assert_eq!(parse_case("", "t", &[]).unwrap(), Case::default());
    }

    #[test]
    fn unknown_key_suggests_the_close_one() {
        let e = parse_case("[particles]\ndensty = 2500\n", "t.toml", &[]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("particles.densty"));
        assert_eq!(e.line, Some(2));
        assert!(e.message.contains("did you mean `density`"), "{e}");
    }

    #[test]
    fn overrides_set_nested_keys() {
        let c = parse_case(
            "",
            "t",
            &["particles.count=150".into(), "particles.shape=trio".into()],
        )
        .unwrap();
        assert_eq!(c.particles.count, 150);
        assert_eq!(c.particles.shape, crate::case::Shape::Trio);
    }

    #[test]
    fn wrong_type_names_the_key() {
        let e = parse_case("[pipe]\nlength_m = \"long\"\n", "t", &[]).unwrap_err();
        assert!(e.to_string().contains("length_m"), "{e}");
    }
}
