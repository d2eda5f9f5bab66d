//! Scenario files: loading RON documents into typed configuration with errors that name the
//! file, line, column and field, physical validation located the same way, and
//! `--set path=value` overrides.
//!
//! * [`load_ron`], [`from_str_named`]: parse a document into any `T: DeserializeOwned`.
//!   Target types use `#[serde(deny_unknown_fields)]`, so a misspelt field is an error that
//!   lists the valid names.
//! * [`Validate`]: physical checks (negative mass, zero stiffness, ...) returning
//!   [`FieldIssue`]s with field paths; [`load_validated`] / [`from_str_validated`] map each
//!   path to the line of that field in the file.
//! * [`Override`]: `a.b.c=value`, applied to the document text before the typed
//!   deserialization (see [`overrides`] for the path syntax).
//!
//! Messages look like `scenarios/x.ron:12:5: field structure.mass_kg: Expected float`, or
//! `override `structure.mass_kg=-1` (on scenarios/x.ron): field structure.mass_kg: must be > 0`.

#![warn(missing_docs)]

mod load;
pub mod overrides;
pub mod schema;

pub use load::{
    from_str_named, from_str_named_with, from_str_validated, load_ron, load_ron_with,
    load_validated, read_text,
};
pub use overrides::Override;

use std::fmt;

/// A located message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// The file (or document name) the message is about.
    pub file: String,
    /// 1-based line in the file, when known (not for text that came from an override).
    pub line: Option<usize>,
    /// 1-based column (characters), when known.
    pub col: Option<usize>,
    /// Dot-separated field path (`sections.0.span_m`), when known.
    pub field: Option<String>,
    /// What is wrong.
    pub message: String,
    /// The override (`path=value`) the located text came from, if any.
    pub override_spec: Option<String>,
}

impl Diagnostic {
    pub(crate) fn file_only(file: &str) -> Self {
        Diagnostic {
            file: file.to_string(),
            line: None,
            col: None,
            field: None,
            message: String::new(),
            override_spec: None,
        }
    }
    pub(crate) fn for_override(spec: &str, file: Option<&str>, message: String) -> Self {
        Diagnostic {
            file: file.unwrap_or_default().to_string(),
            line: None,
            col: None,
            field: None,
            message,
            override_spec: Some(spec.to_string()),
        }
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.override_spec, self.line) {
            (Some(spec), _) if self.file.is_empty() => write!(f, "override `{spec}`: ")?,
            (Some(spec), _) => write!(f, "override `{spec}` (on {}): ", self.file)?,
            (None, Some(line)) => {
                write!(f, "{}:{line}:", self.file)?;
                if let Some(col) = self.col {
                    write!(f, "{col}:")?;
                }
                f.write_str(" ")?;
            }
            (None, None) => write!(f, "{}: ", self.file)?,
        }
        if let Some(field) = &self.field {
            write!(f, "field {field}: ")?;
        }
        f.write_str(&self.message)
    }
}

/// Errors of scenario loading.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file cannot be read (the I/O error is the source).
    #[error("{file}: cannot read")]
    Io {
        /// The file.
        file: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The document does not parse into the target type.
    #[error("{0}")]
    Parse(Box<Diagnostic>),
    /// The document parsed but failed [`Validate`]; one diagnostic per issue.
    #[error("{}", join_lines(.0))]
    Invalid(Vec<Diagnostic>),
    /// A malformed override, or one whose path does not exist.
    #[error("{0}")]
    Override(Box<Diagnostic>),
}

impl ScenarioError {
    /// The diagnostics carried (empty for I/O errors).
    pub fn diagnostics(&self) -> Vec<&Diagnostic> {
        match self {
            ScenarioError::Io { .. } => Vec::new(),
            ScenarioError::Parse(d) | ScenarioError::Override(d) => vec![d.as_ref()],
            ScenarioError::Invalid(v) => v.iter().collect(),
        }
    }
}

fn join_lines(d: &[Diagnostic]) -> String {
    d.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\n")
}

/// A physically or logically invalid value, with the dot-separated path of its field from
/// the document root (`structure.mass_kg`, `sections.2.span_m`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldIssue {
    /// The field's dot-separated path.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl FieldIssue {
    /// An issue of `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
    /// The same issue under `prefix` (`mass_kg` → `structure.mass_kg`).
    pub fn prefixed(mut self, prefix: &str) -> Self {
        self.field = if self.field.is_empty() {
            prefix.to_string()
        } else {
            format!("{prefix}.{}", self.field)
        };
        self
    }
}

impl From<controllers::ConfigIssue> for FieldIssue {
    fn from(i: controllers::ConfigIssue) -> Self {
        FieldIssue::new(i.field, i.message)
    }
}

/// Checks a deserialized configuration beyond what its types say.
pub trait Validate {
    /// `Err` with every issue found (paths relative to `self`).
    fn validate(&self) -> Result<(), Vec<FieldIssue>>;
}

impl Validate for controllers::ControllerConfig {
    fn validate(&self) -> Result<(), Vec<FieldIssue>> {
        let issues: Vec<FieldIssue> = self.check().into_iter().map(Into::into).collect();
        if issues.is_empty() {
            Ok(())
        } else {
            Err(issues)
        }
    }
}

/// A collector for [`Validate`] implementations.
#[derive(Clone, Debug, Default)]
pub struct Issues(pub Vec<FieldIssue>);

impl Issues {
    /// No issues yet.
    pub fn new() -> Self {
        Self::default()
    }
    /// Record an issue of `field`.
    pub fn push(&mut self, field: impl Into<String>, message: impl Into<String>) {
        self.0.push(FieldIssue::new(field, message));
    }
    /// `value` must be finite and > 0.
    pub fn positive(&mut self, field: &str, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.push(field, format!("must be > 0, found {value}"));
        }
    }
    /// `value` must be finite and >= 0.
    pub fn non_negative(&mut self, field: &str, value: f64) {
        if !(value.is_finite() && value >= 0.0) {
            self.push(field, format!("must be >= 0, found {value}"));
        }
    }
    /// `value` must be finite.
    pub fn finite(&mut self, field: &str, value: f64) {
        if !value.is_finite() {
            self.push(field, format!("must be finite, found {value}"));
        }
    }
    /// `value` must lie in `[lo, hi]`.
    pub fn within(&mut self, field: &str, value: f64, lo: f64, hi: f64) {
        if !(value.is_finite() && (lo..=hi).contains(&value)) {
            self.push(field, format!("must be within [{lo}, {hi}], found {value}"));
        }
    }
    /// Validate a nested value and record its issues under `prefix`.
    pub fn nested(&mut self, prefix: &str, v: &impl Validate) {
        if let Err(issues) = v.validate() {
            self.0
                .extend(issues.into_iter().map(|i| i.prefixed(prefix)));
        }
    }
    /// `Ok` without issues, else all of them.
    pub fn finish(self) -> Result<(), Vec<FieldIssue>> {
        if self.0.is_empty() {
            Ok(())
        } else {
            Err(self.0)
        }
    }
}
