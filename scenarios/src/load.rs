//! Loading typed RON documents with located errors.

use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::overrides::{self, Doc, Edited, Kind, Origin, Override, PathError, Target};
use crate::{Diagnostic, FieldIssue, ScenarioError, Validate};

/// 1-based line and column (in characters) of byte `offset` in `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = 1 + before.matches('\n').count();
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, 1 + before[line_start..].chars().count())
}

/// Byte offset of 1-based `line`, `col` (characters), clamped to the text.
pub(crate) fn offset_of(text: &str, line: usize, col: usize) -> usize {
    let mut off = 0;
    for _ in 1..line {
        match text[off..].find('\n') {
            Some(i) => off += i + 1,
            None => return text.len(),
        }
    }
    let rest = &text[off..];
    let line_len = rest.find('\n').unwrap_or(rest.len());
    off + rest[..line_len]
        .char_indices()
        .nth(col.saturating_sub(1))
        .map_or(line_len, |(i, _)| i)
}

/// Where the edited document's byte `offset` came from, as a diagnostic skeleton.
fn locate_offset(
    name: &str,
    original: &str,
    edited: &Edited,
    overrides: &[Override],
    offset: usize,
) -> Diagnostic {
    match edited.origin(offset) {
        Origin::File(o) => {
            let (line, col) = line_col(original, o);
            Diagnostic {
                file: name.to_string(),
                line: Some(line),
                col: Some(col),
                field: None,
                message: String::new(),
                override_spec: None,
            }
        }
        Origin::Override(k) => {
            Diagnostic::for_override(&overrides[k].spec, Some(name), String::new())
        }
    }
}

fn syntax_error(name: &str, text: &str, e: overrides::SyntaxError) -> ScenarioError {
    let (line, col) = line_col(text, e.pos);
    ScenarioError::Parse(Box::new(Diagnostic {
        file: name.to_string(),
        line: Some(line),
        col: Some(col),
        field: None,
        message: e.msg,
        override_spec: None,
    }))
}

fn path_string(p: &serde_path_to_error::Path) -> Option<Vec<String>> {
    use serde_path_to_error::Segment;
    let mut out = Vec::new();
    for s in p.iter() {
        match s {
            Segment::Seq { index } => out.push(index.to_string()),
            Segment::Map { key } => out.push(key.clone()),
            Segment::Enum { .. } => {} // variant names are not part of our paths
            Segment::Unknown => return None,
        }
    }
    Some(out)
}

/// Deserialize the edited text; errors located in the original file or the override.
fn deserialize<T: DeserializeOwned>(
    name: &str,
    original: &str,
    edited: &Edited,
    overrides: &[Override],
) -> Result<T, ScenarioError> {
    let text = edited.text.as_str();
    let opts = ron::Options::default();
    let mut de = match ron::Deserializer::from_str_with_options(text, &opts) {
        Ok(d) => d,
        Err(e) => return Err(ron_error(name, original, edited, overrides, e, None)),
    };
    let result: Result<T, _> = serde_path_to_error::deserialize(&mut de);
    match result {
        Ok(v) => {
            de.end().map_err(|e| {
                ron_error(name, original, edited, overrides, de.span_error(e), None)
            })?;
            Ok(v)
        }
        Err(e) => {
            let path = path_string(e.path());
            let spanned = de.span_error(e.into_inner());
            Err(ron_error(name, original, edited, overrides, spanned, path))
        }
    }
}

fn ron_error(
    name: &str,
    original: &str,
    edited: &Edited,
    overrides: &[Override],
    e: ron::error::SpannedError,
    path: Option<Vec<String>>,
) -> ScenarioError {
    let text = edited.text.as_str();
    // ron's position may sit on the whitespace before the offending token.
    let offset = overrides::next_token(text, offset_of(text, e.span.start.line, e.span.start.col));
    let doc = Doc::parse(text).ok();
    // Inside a literal (e.g. after the sign of `-3`), point at the literal's start.
    let offset = match &doc {
        Some(d) => {
            let n = overrides::node_at(&d.root, offset);
            if matches!(n.kind, Kind::Atom) {
                n.start
            } else {
                offset
            }
        }
        None => offset,
    };
    let mut d = locate_offset(name, original, edited, overrides, offset);
    // The path: serde_path_to_error's, or (when it could not tell, e.g. for syntax errors)
    // the innermost field around the error position.
    let mut path = path
        .or_else(|| {
            doc.as_ref()
                .map(|d| overrides::path_at(text, &d.root, offset))
        })
        .unwrap_or_default();
    let mut message = e.code.to_string();
    match &e.code {
        ron::Error::MissingStructField { field, .. } => path.push(field.to_string()),
        ron::Error::ExpectedComma => {
            // `2.5` in an integer field: ron stops at the `.` and asks for a comma.
            if let Some(doc) = &doc {
                let n = overrides::node_at(&doc.root, offset);
                let lit = &text[n.start..n.end];
                if matches!(n.kind, Kind::Atom)
                    && lit.contains('.')
                    && lit
                        .trim_start_matches(['+', '-'])
                        .starts_with(|c: char| c.is_ascii_digit())
                {
                    message = format!("expected an integer, found the fractional number `{lit}`");
                }
            }
        }
        _ => {}
    }
    d.field = (!path.is_empty()).then(|| path.join("."));
    d.message = message;
    ScenarioError::Parse(Box::new(d))
}

/// The value at `path` of the document `text` deserialized as `T` with every default filled
/// in, written back as RON (what an override inside a struct the file leaves out starts from).
fn default_at<T: DeserializeOwned + Serialize>(
    name: &str,
    text: &str,
    path: &[String],
) -> Result<String, PathError> {
    let plain = Edited {
        text: text.to_string(),
        edits: Vec::new(),
    };
    let v: T = deserialize(name, text, &plain, &[])?;
    let full = ron::ser::to_string(&v)?;
    let doc = Doc::parse(&full)?;
    let fields_of = |n: &overrides::Node| match &n.kind {
        Kind::Fields { fields, .. } => fields
            .iter()
            .map(|f| f.name.clone())
            .collect::<Vec<_>>()
            .join(", "),
        _ => String::new(),
    };
    match overrides::locate(&full, &doc.root, path)? {
        Target::Value(n) => Ok(full[n.start..n.end].to_string()),
        Target::Missing { parent, name } => Err(PathError::NoField {
            parent: path[..path.len() - 1].join("."),
            name,
            fields: fields_of(parent),
        }),
        Target::MissingPrefix { parent, depth } => Err(PathError::NoField {
            parent: path[..depth].join("."),
            name: path[depth].clone(),
            fields: fields_of(parent),
        }),
    }
}

fn run<T: DeserializeOwned>(
    text: &str,
    name: &str,
    overrides: &[Override],
    materialize: Option<overrides::Materialize<'_>>,
) -> Result<(T, Edited), ScenarioError> {
    let edited = if overrides.is_empty() {
        Edited {
            text: text.to_string(),
            edits: Vec::new(),
        }
    } else {
        // A file our span parser cannot read: prefer ron's own diagnosis of it.
        let doc = match Doc::parse(text) {
            Ok(d) => d,
            Err(e) => {
                let plain = Edited {
                    text: text.to_string(),
                    edits: Vec::new(),
                };
                deserialize::<T>(name, text, &plain, &[])?;
                return Err(syntax_error(name, text, e));
            }
        };
        overrides::apply(&doc, overrides, materialize)?
    };
    let v = deserialize(name, text, &edited, overrides)?;
    Ok((v, edited))
}

/// Deserialize `text` (named `name` in messages, e.g. its path) into `T`.
pub fn from_str_named<T: DeserializeOwned>(text: &str, name: &str) -> Result<T, ScenarioError> {
    run(text, name, &[], None).map(|(v, _)| v)
}

/// [`from_str_named`] after applying `overrides`. An override inside a struct the file
/// leaves to its default starts from that default written in full.
pub fn from_str_named_with<T: DeserializeOwned + Serialize>(
    text: &str,
    name: &str,
    overrides: &[Override],
) -> Result<T, ScenarioError> {
    let m = |p: &[String]| default_at::<T>(name, text, p);
    run(text, name, overrides, Some(&m)).map(|(v, _)| v)
}

/// [`from_str_named_with`], then [`Validate::validate`]; every issue is located in the file
/// (or in the override that set the field).
pub fn from_str_validated<T: DeserializeOwned + Serialize + Validate>(
    text: &str,
    name: &str,
    overrides: &[Override],
) -> Result<T, ScenarioError> {
    let m = |p: &[String]| default_at::<T>(name, text, p);
    let (v, edited) = run::<T>(text, name, overrides, Some(&m))?;
    match v.validate() {
        Ok(()) => Ok(v),
        Err(issues) => Err(ScenarioError::Invalid(locate_issues(
            name, text, &edited, overrides, &issues,
        ))),
    }
}

fn read(path: &Path) -> Result<(String, String), ScenarioError> {
    let name = path.display().to_string();
    read_text(path).map(|t| (t, name))
}

/// Reads a text file; bytes that are not UTF-8 are an error located at their line and
/// column (not only "stream did not contain valid UTF-8").
pub fn read_text(path: impl AsRef<Path>) -> Result<String, ScenarioError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| ScenarioError::Io {
        file: name.clone(),
        source,
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let at = e.utf8_error().valid_up_to();
        // The prefix before `at` is valid UTF-8.
        let before = std::str::from_utf8(&bytes[..at]).unwrap_or_default();
        let (line, col) = line_col(before, at);
        ScenarioError::Parse(Box::new(Diagnostic {
            line: Some(line),
            col: Some(col),
            message: format!(
                "the file is not UTF-8 text: byte 0x{:02x} cannot start or continue a character here",
                bytes[at]
            ),
            ..Diagnostic::file_only(&name)
        }))
    })
}

/// Read and deserialize a RON file.
pub fn load_ron<T: DeserializeOwned>(path: impl AsRef<Path>) -> Result<T, ScenarioError> {
    let (text, name) = read(path.as_ref())?;
    from_str_named(&text, &name)
}

/// Read a RON file, apply `overrides`, deserialize.
pub fn load_ron_with<T: DeserializeOwned + Serialize>(
    path: impl AsRef<Path>,
    overrides: &[Override],
) -> Result<T, ScenarioError> {
    let (text, name) = read(path.as_ref())?;
    from_str_named_with(&text, &name, overrides)
}

/// Read a RON file, apply `overrides`, deserialize, validate.
pub fn load_validated<T: DeserializeOwned + Serialize + Validate>(
    path: impl AsRef<Path>,
    overrides: &[Override],
) -> Result<T, ScenarioError> {
    let (text, name) = read(path.as_ref())?;
    from_str_validated(&text, &name, overrides)
}

/// Locate each issue's field in the document: the line of the field's value, or of its
/// struct when the file leaves the field to its default, or the override that set it. A
/// path the document does not contain (e.g. computed by the validator) falls back to the
/// first line writing its last segment as a field (`name:`), else to the innermost value
/// of the path that the document writes (or the override that wrote it), else to the file
/// alone.
fn locate_issues(
    name: &str,
    original: &str,
    edited: &Edited,
    overrides: &[Override],
    issues: &[FieldIssue],
) -> Vec<Diagnostic> {
    let doc = Doc::parse(&edited.text).ok();
    issues
        .iter()
        .map(|issue| {
            // Dots, and list indices also as `name[i]` (effect validation writes
            // `effects[0].wake_shadowing.strength`).
            let segs: Vec<String> = issue
                .field
                .split(['.', '['])
                .map(|s| s.strip_suffix(']').unwrap_or(s).to_string())
                .collect();
            let found = doc
                .as_ref()
                .and_then(|d| overrides::locate(&edited.text, &d.root, &segs).ok());
            let mut message = issue.message.clone();
            let mut d = match found {
                Some(Target::Value(n)) => locate_offset(name, original, edited, overrides, n.start),
                Some(Target::Missing { parent, .. }) => {
                    message.push_str(" (the field is not in the file: its default value)");
                    locate_offset(name, original, edited, overrides, parent.start)
                }
                Some(Target::MissingPrefix { .. }) | None => {
                    let last = segs.last().map(String::as_str).unwrap_or("");
                    // The innermost value of the path that the document does write.
                    let prefix = doc.as_ref().and_then(|d| {
                        (1..segs.len()).rev().find_map(|k| {
                            match overrides::locate(&edited.text, &d.root, &segs[..k]) {
                                Ok(Target::Value(n)) => Some(n.start),
                                _ => None,
                            }
                        })
                    });
                    match (find_field_text(original, last), prefix) {
                        (Some(o), _) => {
                            let (line, col) = line_col(original, o);
                            Diagnostic {
                                line: Some(line),
                                col: Some(col),
                                ..Diagnostic::file_only(name)
                            }
                        }
                        (None, Some(o)) => locate_offset(name, original, edited, overrides, o),
                        (None, None) => Diagnostic::file_only(name),
                    }
                }
            };
            d.field = Some(issue.field.clone());
            d.message = message;
            d
        })
        .collect()
}

/// First offset of `name` written as a field (`name:` at a word boundary).
fn find_field_text(text: &str, name: &str) -> Option<usize> {
    if name.is_empty() {
        return None;
    }
    let b = text.as_bytes();
    text.match_indices(name).map(|(i, _)| i).find(|&i| {
        let before_ok = i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        let after = text[i + name.len()..].trim_start();
        before_ok && after.starts_with(':')
    })
}

#[cfg(test)]
mod io_error_tests {
    #[test]
    fn an_unreadable_file_is_named_with_the_os_error_once() {
        let path = std::env::temp_dir().join("flutterlab-no-such-dir/missing.ron");
        let e = super::read_text(&path).unwrap_err();
        let os = std::fs::read(&path).unwrap_err().to_string();
        let text = smartbridge::chain_text(&e);
        assert_eq!(text, format!("{}: cannot read: {os}", path.display()));
        assert_eq!(text.matches(&os).count(), 1, "{text}");
    }
}
