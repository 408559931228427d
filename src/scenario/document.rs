//! Reading TOML documents (scenarios and material-point cases): built-in names or files,
//! `--set key.path=value` overrides, the refusal of non-finite numbers, and errors that name
//! the file, the field and the offending line.

use std::path::{Path, PathBuf};

use super::ScenarioError;

/// The text of the built-in document `name_or_file` names (`what` says what kind it is in
/// messages), or of the file at that path: (text, how messages name it, its name).
pub(crate) fn find_document(
    name_or_file: &str,
    built_in: &[(&str, &str)],
    what: &str,
) -> Result<(String, String, String), ScenarioError> {
    if let Some((name, text)) = built_in.iter().find(|(n, _)| *n == name_or_file) {
        return Ok((
            text.to_string(),
            format!("{what} '{name}'"),
            name.to_string(),
        ));
    }
    let path = PathBuf::from(name_or_file);
    if !path.exists() {
        return Err(ScenarioError::Unknown {
            name: name_or_file.into(),
            what: what.into(),
            known: built_in
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    read_file(&path)
}

/// A file's text, its path for messages, and its stem as its name.
pub(super) fn read_file(path: &Path) -> Result<(String, String, String), ScenarioError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Read {
        file: file.clone(),
        reason: e.to_string(),
    })?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scenario".into());
    Ok((text, file, stem))
}

/// Reads a TOML document of type `T` from `text` after applying `overrides`
/// ("key.path=value"); refuses non-finite numbers. Returns the document, its effective text
/// and the source as messages should name it (with the overrides).
pub(crate) fn read_document<T: serde::de::DeserializeOwned>(
    text: &str,
    source: &str,
    overrides: &[String],
) -> Result<(T, String, String), ScenarioError> {
    let mut table: toml::Table = deserialize(text, source, true)?;
    let (document, text, source) = if overrides.is_empty() {
        check_finite(&table, source)?;
        (
            deserialize(text, source, true)?,
            text.to_string(),
            source.to_string(),
        )
    } else {
        // Overrides apply to the document before it is read, so they can also supply a
        // missing field or replace a bad one.
        for o in overrides {
            apply_override(&mut table, o).map_err(|reason| {
                let (flag, field) = match o.strip_prefix(UNSET) {
                    Some(key) => ("--unset", key),
                    None => ("--set", o.as_str()),
                };
                ScenarioError::Invalid {
                    file: flag.into(),
                    field: field.to_string(),
                    reason,
                }
            })?;
        }
        let spelled: Vec<String> = overrides.iter().map(|o| spelled(o)).collect();
        let with = format!("{source} with {}", spelled.join(" "));
        check_finite(&table, &with)?;
        let effective = toml::to_string(&table).map_err(|e| invalid(&with, "", &e.to_string()))?;
        // Line numbers of the re-written document would not match the user's file.
        (deserialize(&effective, &with, false)?, effective, with)
    };
    Ok((document, text, source))
}

/// Refuses NaN and infinite numbers anywhere in the document (TOML allows `nan` and `inf`).
fn check_finite(table: &toml::Table, source: &str) -> Result<(), ScenarioError> {
    fn walk(value: &toml::Value, path: &str) -> Result<(), (String, f64)> {
        match value {
            toml::Value::Float(x) if !x.is_finite() => Err((path.to_string(), *x)),
            toml::Value::Array(items) => items
                .iter()
                .enumerate()
                .try_for_each(|(i, v)| walk(v, &format!("{path}[{i}]"))),
            toml::Value::Table(t) => t.iter().try_for_each(|(k, v)| {
                walk(
                    v,
                    &if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    },
                )
            }),
            _ => Ok(()),
        }
    }
    table
        .iter()
        .try_for_each(|(k, v)| walk(v, k))
        .map_err(|(field, x)| invalid(source, &field, &format!("must be a finite number, got {x}")))
}

pub(crate) fn invalid(file: &str, field: &str, reason: &str) -> ScenarioError {
    ScenarioError::Invalid {
        file: file.into(),
        field: if field.is_empty() {
            "(document)".into()
        } else {
            field.into()
        },
        reason: reason.into(),
    }
}

/// Deserializes with the path of the offending field and the line of the error (its number
/// too when `numbered`).
fn deserialize<T: serde::de::DeserializeOwned>(
    text: &str,
    source: &str,
    numbered: bool,
) -> Result<T, ScenarioError> {
    let de = toml::Deserializer::new(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = inner.message().trim().to_string();
        let line = inner
            .span()
            .map(|span| offending_line(text, span, &message, numbered))
            .unwrap_or_default();
        let field = if path == "." { String::new() } else { path };
        invalid(source, &field, &format!("{message}{line}"))
    })
}

/// " (line N: `text`)" for the line of `span` that the error is about: the line of the
/// unknown key or of the bad value when the message names one (serde reports an internally
/// tagged table's whole span), else the first line of the span; nothing for a missing field.
fn offending_line(
    text: &str,
    span: std::ops::Range<usize>,
    message: &str,
    numbered: bool,
) -> String {
    let start = span.start.min(text.len());
    let end = span.end.clamp(start, text.len());
    if message.starts_with("missing field") {
        return String::new();
    }
    let unknown = message
        .strip_prefix("unknown field `")
        .and_then(|rest| rest.split('`').next());
    let bad_value = ["invalid type: ", "invalid value: "]
        .iter()
        .find_map(|p| message.strip_prefix(p))
        .and_then(|rest| {
            let quoted = rest.split('"').nth(1).map(|v| format!("\"{v}\""));
            quoted.or_else(|| rest.split('`').nth(1).map(str::to_string))
        });
    let mut offset = start;
    for line in text[start..end].split_inclusive('\n') {
        let key = line.trim_start();
        let hit = match (unknown, &bad_value) {
            (Some(name), _) => key
                .strip_prefix(name)
                .is_some_and(|r| r.trim_start().starts_with('=')),
            (None, Some(value)) => key.contains(value.as_str()),
            (None, None) => !key.trim().is_empty(),
        };
        if hit {
            break;
        }
        offset += line.len();
    }
    if offset >= end {
        offset = start;
    }
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let number = text[..line_start].matches('\n').count() + 1;
    let content = text[line_start..].lines().next().unwrap_or("").trim();
    if numbered {
        format!(" (line {number}: `{content}`)")
    } else {
        format!(" (at `{content}`)")
    }
}

/// The prefix of an override that removes a field, as `--unset` writes it: `!fracture`
/// leaves the scenario without its fracture criteria.
pub const UNSET: char = '!';

/// An override as the command line spells it: `--set key.path=value` or `--unset key.path`.
fn spelled(o: &str) -> String {
    match o.strip_prefix(UNSET) {
        Some(key) => format!("--unset {key}"),
        None => format!("--set {o}"),
    }
}

/// Applies an override to a TOML table: `key.path=value` sets a field, `!key.path` removes
/// one (an error when it is not there); numeric path segments index arrays
/// (`material.0.density` or `material[0].density`).
fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), String> {
    if let Some(key) = assignment.strip_prefix(UNSET) {
        return remove_path(table, key.trim());
    }
    let (key, value) = assignment
        .split_once('=')
        .ok_or_else(|| "expected key.path=value".to_string())?;
    let value_text = value.trim();
    let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value_text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value_text.to_string()));
    let segments = key_segments(key)?;
    let segments: Vec<&str> = segments.iter().map(String::as_str).collect();
    let mut root = toml::Value::Table(std::mem::take(table));
    let result = set_path(&mut root, &segments, value);
    if let toml::Value::Table(t) = root {
        *table = t;
    }
    result
}

/// The segments of a key path: `material.0.density` or `material[0].density`.
fn key_segments(key: &str) -> Result<Vec<String>, String> {
    let key = key.trim().replace('[', ".").replace(']', "");
    let segments: Vec<String> = key.split('.').map(str::to_string).collect();
    if segments.iter().any(|s| s.is_empty()) {
        return Err("empty segment in the key path".into());
    }
    Ok(segments)
}

/// Removes the field at `key` (segments as for a set) from `table`.
fn remove_path(table: &mut toml::Table, key: &str) -> Result<(), String> {
    let segments = key_segments(key)?;
    let (last, parents) = segments.split_last().expect("split yields a segment");
    let mut node = table;
    for seg in parents {
        node = match node.get_mut(seg) {
            Some(toml::Value::Table(t)) => t,
            _ => return Err(format!("there is no table '{seg}' to remove '{last}' from")),
        };
    }
    node.remove(last)
        .map(|_| ())
        .ok_or_else(|| format!("there is no field '{last}' to remove"))
}

fn set_path(node: &mut toml::Value, segments: &[&str], value: toml::Value) -> Result<(), String> {
    let Some((seg, rest)) = segments.split_first() else {
        *node = value;
        return Ok(());
    };
    let child = match node {
        toml::Value::Table(t) => t
            .entry(seg.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default())),
        toml::Value::Array(a) => {
            let i: usize = seg
                .parse()
                .map_err(|_| format!("'{seg}' indexes an array: expected a number"))?;
            let len = a.len();
            a.get_mut(i)
                .ok_or_else(|| format!("index {i} is past the end of an array of {len}"))?
        }
        _ => return Err(format!("'{seg}' goes inside a value that is not a table")),
    };
    set_path(child, rest, value)
}
