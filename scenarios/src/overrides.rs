//! The scenario document as text with spans, and `--set path=value` overrides.
//!
//! Why not `ron::Value`: it has no enum variants (`Delay(delay_s: 0.1)` becomes an anonymous
//! map and `Some(x)` an option), so a document edited through it no longer deserializes into
//! a typed struct with enums. Instead the file is parsed into a light tree that records where
//! every value and field sits in the text ([`Doc`]); an override replaces the text of the
//! value at its path (or inserts the field into its struct when the file leaves it to its
//! default), and the typed struct is then deserialized from the edited text by `ron` itself.
//! The same tree maps field paths to lines (for [`crate::Validate`] issues) and positions
//! back to the original file or to the override that put the text there.
//!
//! Paths are dot-separated: struct field names, list or tuple indices (`sections.0.span_m`),
//! map keys. Newtype wrappers such as `Some(..)` and `Variant(..)` are transparent, so
//! `controller.leading.gain` reaches the field of the active variant in
//! `controller: AmplitudePhase((leading: Some((gain: ..))))`; the variant's name may also be
//! written (`controller.AmplitudePhase.leading.gain`). A value is RON text
//! (`mass_kg=21.5`, `name="run 1"`, `timing=Delay(delay_s: 0.05)`).
//!
//! All overrides are located in the original document and applied in one pass; two overrides
//! whose targets overlap (`a=..` and `a.b=..`) are rejected.
//!
//! A path through a struct the file leaves to its default (`run.engine.integrator=LinearExact`
//! in a file without `engine`) inserts that struct written in full: its default value, as
//! the typed document deserializes it, serialized back to RON, with the override applied
//! inside it. The loader supplies the default (see [`Materialize`]); without one, such a
//! path is an error naming the missing field.

use std::str::FromStr;

use crate::{Diagnostic, ScenarioError};

/// One `--set path=value` override.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Override {
    /// The override as written (`structure.mass_kg=20`).
    pub spec: String,
    /// The path, split at dots.
    pub path: Vec<String>,
    /// The value, RON text.
    pub value: String,
}

impl Override {
    /// Parse `path=value` (the value in RON).
    pub fn parse(spec: &str) -> Result<Override, ScenarioError> {
        let bad = |why: String| {
            ScenarioError::Override(Box::new(Diagnostic::for_override(spec, None, why)))
        };
        let Some((path, value)) = spec.split_once('=') else {
            return Err(bad("expected `path=value`".into()));
        };
        let path_s = path.trim();
        let value = value.trim();
        let segs: Vec<String> = path_s.split('.').map(|s| s.trim().to_string()).collect();
        if path_s.is_empty() || segs.iter().any(|s| s.is_empty()) {
            return Err(bad(format!(
                "path `{path_s}` must be dot-separated names or indices, e.g. `structure.mass_kg`"
            )));
        }
        if let Some(s) = segs
            .iter()
            .find(|s| !s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
        {
            return Err(bad(format!("path segment `{s}` is not a name or an index")));
        }
        if value.is_empty() {
            return Err(bad("empty value".into()));
        }
        if let Err(e) = parse_value_only(value) {
            return Err(bad(format!(
                "value `{value}` is not a RON value: {}",
                e.msg
            )));
        }
        Ok(Override {
            spec: spec.trim().to_string(),
            path: segs,
            value: value.to_string(),
        })
    }
}

impl FromStr for Override {
    type Err = ScenarioError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Override::parse(s)
    }
}

/// A parsed value with its byte span in the text.
#[derive(Clone, Debug)]
pub(crate) struct Node {
    pub start: usize,
    pub end: usize,
    pub kind: Kind,
}

#[derive(Clone, Debug)]
pub(crate) enum Kind {
    /// Number, string, char, bool, unit variant, `None`, ...
    Atom,
    /// `Name(a: .., b: ..)` or `(a: ..)`; also `()` (empty). `close` is the `)`.
    Fields {
        name: Option<String>,
        fields: Vec<Field>,
        close: usize,
    },
    /// `Name(x, y)`, `(x, y)` or `[x, y]`.
    Items {
        name: Option<String>,
        items: Vec<Node>,
        bracket: bool,
    },
    /// `{k: v, ..}`.
    Map { entries: Vec<(Node, Node)> },
}

#[derive(Clone, Debug)]
pub(crate) struct Field {
    pub name: String,
    pub name_start: usize,
    pub value: Node,
}

/// Where and why the span parser stopped.
#[derive(Debug, thiserror::Error)]
#[error("{msg}")]
pub(crate) struct SyntaxError {
    pub pos: usize,
    pub msg: String,
}

struct Parser<'a> {
    s: &'a [u8],
    text: &'a str,
    pos: usize,
    /// Values open around `pos` (see [`MAX_DEPTH`]).
    depth: usize,
}

/// Deepest nesting of values the span parser follows. It recurses per level, so without a
/// bound a deeply nested file (fuzzing: 20 000 `[`) overflowed the stack and aborted the
/// process; ron itself stops at 128 levels, so no document ron accepts is refused here.
pub(crate) const MAX_DEPTH: usize = 256;

fn is_ident_start(c: u8) -> bool {
    c.is_ascii_alphabetic() || c == b'_'
}
fn is_ident_char(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

impl<'a> Parser<'a> {
    fn new(text: &'a str) -> Self {
        Self {
            s: text.as_bytes(),
            text,
            pos: 0,
            depth: 0,
        }
    }
    fn err<T>(&self, msg: impl Into<String>) -> Result<T, SyntaxError> {
        Err(SyntaxError {
            pos: self.pos,
            msg: msg.into(),
        })
    }
    fn peek(&self) -> Option<u8> {
        self.s.get(self.pos).copied()
    }
    fn peek_at(&self, k: usize) -> Option<u8> {
        self.s.get(self.pos + k).copied()
    }
    fn skip_ws(&mut self) -> Result<(), SyntaxError> {
        loop {
            match (self.peek(), self.peek_at(1)) {
                (Some(c), _) if c.is_ascii_whitespace() => self.pos += 1,
                (Some(b'/'), Some(b'/')) => {
                    while let Some(c) = self.peek() {
                        self.pos += 1;
                        if c == b'\n' {
                            break;
                        }
                    }
                }
                (Some(b'/'), Some(b'*')) => {
                    let start = self.pos;
                    self.pos += 2;
                    let mut depth = 1;
                    while depth > 0 {
                        match (self.peek(), self.peek_at(1)) {
                            (Some(b'*'), Some(b'/')) => {
                                depth -= 1;
                                self.pos += 2;
                            }
                            (Some(b'/'), Some(b'*')) => {
                                depth += 1;
                                self.pos += 2;
                            }
                            (Some(_), _) => self.pos += 1,
                            (None, _) => {
                                self.pos = start;
                                return self.err("unterminated block comment");
                            }
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }
    fn expect(&mut self, c: u8) -> Result<(), SyntaxError> {
        if self.peek() == Some(c) {
            self.pos += 1;
            Ok(())
        } else {
            self.err(format!("expected `{}`", c as char))
        }
    }
    /// Skip `#![enable(..)]` attributes.
    fn skip_attributes(&mut self) -> Result<(), SyntaxError> {
        self.skip_ws()?;
        while self.peek() == Some(b'#') && self.peek_at(1) == Some(b'!') {
            self.pos += 2;
            self.skip_ws()?;
            self.expect(b'[')?;
            let mut depth = 1;
            while depth > 0 {
                match self.peek() {
                    Some(b'[') => depth += 1,
                    Some(b']') => depth -= 1,
                    Some(_) => {}
                    None => return self.err("unterminated attribute"),
                }
                self.pos += 1;
            }
            self.skip_ws()?;
        }
        Ok(())
    }
    fn ident(&mut self) -> Result<String, SyntaxError> {
        let start = self.pos;
        if self.peek() == Some(b'r') && self.peek_at(1) == Some(b'#') {
            self.pos += 2;
        }
        match self.peek() {
            Some(c) if is_ident_start(c) => {}
            _ => return self.err("expected a name"),
        }
        while self.peek().is_some_and(is_ident_char) {
            self.pos += 1;
        }
        let raw = &self.text[start..self.pos];
        Ok(raw.strip_prefix("r#").unwrap_or(raw).to_string())
    }
    fn string(&mut self) -> Result<(), SyntaxError> {
        // at the opening quote
        let start = self.pos;
        self.pos += 1;
        loop {
            match self.peek() {
                Some(b'\\') => self.pos += 2,
                Some(b'"') => {
                    self.pos += 1;
                    return Ok(());
                }
                Some(_) => self.pos += 1,
                None => {
                    self.pos = start;
                    return self.err("unterminated string");
                }
            }
        }
    }
    fn raw_string(&mut self) -> Result<(), SyntaxError> {
        // at `r`
        let start = self.pos;
        self.pos += 1;
        let mut hashes = 0;
        while self.peek() == Some(b'#') {
            hashes += 1;
            self.pos += 1;
        }
        self.expect(b'"')?;
        let close: Vec<u8> = std::iter::once(b'"')
            .chain(std::iter::repeat_n(b'#', hashes))
            .collect();
        while self.pos < self.s.len() {
            if self.s[self.pos..].starts_with(&close) {
                self.pos += close.len();
                return Ok(());
            }
            self.pos += 1;
        }
        self.pos = start;
        self.err("unterminated raw string")
    }
    fn char_lit(&mut self) -> Result<(), SyntaxError> {
        let start = self.pos;
        self.pos += 1;
        loop {
            match self.peek() {
                Some(b'\\') => self.pos += 2,
                Some(b'\'') => {
                    self.pos += 1;
                    return Ok(());
                }
                Some(_) => self.pos += 1,
                None => {
                    self.pos = start;
                    return self.err("unterminated character");
                }
            }
        }
    }
    fn number(&mut self) -> Result<(), SyntaxError> {
        if matches!(self.peek(), Some(b'+' | b'-')) {
            self.pos += 1;
        }
        let start = self.pos;
        let hex = self.peek() == Some(b'0') && matches!(self.peek_at(1), Some(b'x' | b'X'));
        while let Some(c) = self.peek() {
            let prev = self.pos.checked_sub(1).map(|p| self.s[p]);
            let exp_sign = !hex && matches!(c, b'+' | b'-') && matches!(prev, Some(b'e' | b'E'));
            if is_ident_char(c) || c == b'.' || exp_sign {
                self.pos += 1;
            } else {
                break;
            }
        }
        if self.pos == start {
            return self.err("expected a number");
        }
        Ok(())
    }
    fn value(&mut self) -> Result<Node, SyntaxError> {
        if self.depth >= MAX_DEPTH {
            self.skip_ws()?;
            return self.err(format!("values nested deeper than {MAX_DEPTH} levels"));
        }
        self.depth += 1;
        let v = self.value_inner();
        self.depth -= 1;
        v
    }
    fn value_inner(&mut self) -> Result<Node, SyntaxError> {
        self.skip_ws()?;
        let start = self.pos;
        let Some(c) = self.peek() else {
            return self.err("expected a value, found the end of the text");
        };
        match c {
            b'(' => self.group(None, start),
            b'[' => {
                self.pos += 1;
                let items = self.items(b']')?;
                Ok(Node {
                    start,
                    end: self.pos,
                    kind: Kind::Items {
                        name: None,
                        items,
                        bracket: true,
                    },
                })
            }
            b'{' => {
                self.pos += 1;
                let mut entries = Vec::new();
                loop {
                    self.skip_ws()?;
                    if self.peek() == Some(b'}') {
                        self.pos += 1;
                        break;
                    }
                    let k = self.value()?;
                    self.skip_ws()?;
                    self.expect(b':')?;
                    let v = self.value()?;
                    entries.push((k, v));
                    self.skip_ws()?;
                    match self.peek() {
                        Some(b',') => self.pos += 1,
                        Some(b'}') => {}
                        _ => return self.err("expected `,` or `}`"),
                    }
                }
                Ok(Node {
                    start,
                    end: self.pos,
                    kind: Kind::Map { entries },
                })
            }
            b'"' => {
                self.string()?;
                Ok(self.atom(start))
            }
            b'\'' => {
                self.char_lit()?;
                Ok(self.atom(start))
            }
            b'r' if matches!(self.peek_at(1), Some(b'"'))
                || (self.peek_at(1) == Some(b'#')
                    && matches!(self.peek_at(2), Some(b'"' | b'#'))) =>
            {
                self.raw_string()?;
                Ok(self.atom(start))
            }
            b'b' if matches!(self.peek_at(1), Some(b'"')) => {
                self.pos += 1;
                self.string()?;
                Ok(self.atom(start))
            }
            b'b' if matches!(self.peek_at(1), Some(b'\'')) => {
                self.pos += 1;
                self.char_lit()?;
                Ok(self.atom(start))
            }
            b'0'..=b'9' | b'+' | b'-' | b'.' => {
                self.number()?;
                Ok(self.atom(start))
            }
            c if is_ident_start(c) => {
                let name = self.ident()?;
                let after = self.pos;
                self.skip_ws()?;
                if self.peek() == Some(b'(') {
                    self.group(Some(name), start)
                } else {
                    self.pos = after;
                    Ok(self.atom(start))
                }
            }
            _ => self.err(format!("unexpected `{}`", c as char)),
        }
    }
    fn atom(&self, start: usize) -> Node {
        Node {
            start,
            end: self.pos,
            kind: Kind::Atom,
        }
    }
    fn items(&mut self, close: u8) -> Result<Vec<Node>, SyntaxError> {
        let mut items = Vec::new();
        loop {
            self.skip_ws()?;
            if self.peek() == Some(close) {
                self.pos += 1;
                return Ok(items);
            }
            items.push(self.value()?);
            self.skip_ws()?;
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(c) if c == close => {}
                _ => return self.err(format!("expected `,` or `{}`", close as char)),
            }
        }
    }
    /// At `(`: named fields or positional items.
    fn group(&mut self, name: Option<String>, start: usize) -> Result<Node, SyntaxError> {
        self.pos += 1;
        self.skip_ws()?;
        if self.peek() == Some(b')') {
            let close = self.pos;
            self.pos += 1;
            return Ok(Node {
                start,
                end: self.pos,
                kind: Kind::Fields {
                    name,
                    fields: Vec::new(),
                    close,
                },
            });
        }
        // Named fields if the group starts with `ident :`.
        let save = self.pos;
        let is_fields = self.ident().is_ok() && {
            self.skip_ws()?;
            self.peek() == Some(b':')
        };
        self.pos = save;
        if !is_fields {
            let items = self.items(b')')?;
            return Ok(Node {
                start,
                end: self.pos,
                kind: Kind::Items {
                    name,
                    items,
                    bracket: false,
                },
            });
        }
        let mut fields = Vec::new();
        loop {
            self.skip_ws()?;
            if self.peek() == Some(b')') {
                let close = self.pos;
                self.pos += 1;
                return Ok(Node {
                    start,
                    end: self.pos,
                    kind: Kind::Fields {
                        name,
                        fields,
                        close,
                    },
                });
            }
            let name_start = self.pos;
            let fname = self.ident()?;
            self.skip_ws()?;
            self.expect(b':')?;
            let value = self.value()?;
            fields.push(Field {
                name: fname,
                name_start,
                value,
            });
            self.skip_ws()?;
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b')') => {}
                _ => return self.err("expected `,` or `)`"),
            }
        }
    }
}

/// The first offset at or after `offset` that is not whitespace or a comment.
pub(crate) fn next_token(text: &str, offset: usize) -> usize {
    let mut p = Parser::new(text);
    p.pos = offset.min(text.len());
    match p.skip_ws() {
        Ok(()) => p.pos,
        Err(_) => offset,
    }
}

fn parse_value_only(text: &str) -> Result<Node, SyntaxError> {
    let mut p = Parser::new(text);
    let v = p.value()?;
    p.skip_ws()?;
    if p.pos != text.len() {
        return p.err("unexpected text after the value");
    }
    Ok(v)
}

/// A RON document with its span tree.
pub(crate) struct Doc<'a> {
    pub text: &'a str,
    pub root: Node,
}

impl<'a> Doc<'a> {
    pub fn parse(text: &'a str) -> Result<Doc<'a>, SyntaxError> {
        let mut p = Parser::new(text);
        p.skip_attributes()?;
        let root = p.value()?;
        p.skip_ws()?;
        if p.pos != text.len() {
            return p.err("unexpected text after the document");
        }
        Ok(Doc { text, root })
    }
}

/// Where a path leads in a document.
pub(crate) enum Target<'n> {
    /// The value at the path.
    Value(&'n Node),
    /// The last segment names a field the struct `parent` does not write (default used).
    Missing { parent: &'n Node, name: String },
    /// Segment `depth` names a field the struct `parent` (at `segs[..depth]`) does not
    /// write, and the path goes on inside it.
    MissingPrefix { parent: &'n Node, depth: usize },
}

/// Why a path leads to no value of a document, or why the default of a struct the file
/// leaves out cannot be written out. Its text becomes the message of the override's
/// diagnostic.
#[derive(Debug, thiserror::Error)]
pub(crate) enum PathError {
    /// An index past the end of a list or tuple.
    #[error("index {index} is out of range: {here} has {len} elements")]
    OutOfRange {
        index: usize,
        here: String,
        len: usize,
    },
    /// A segment that is not a number, inside a list or tuple.
    #[error("{here} is a list or tuple; `{seg}` is not an index")]
    NotAnIndex { here: String, seg: String },
    /// A key the map does not have.
    #[error("{here} is a map without the key `{seg}`")]
    NoKey { here: String, seg: String },
    /// A segment below a plain value.
    #[error("{here} is `{value}`, which has no field `{seg}` (set the whole value instead)")]
    BelowValue {
        here: String,
        value: String,
        seg: String,
    },
    /// A field the struct `parent` does not have even with its defaults filled in.
    #[error("`{parent}` has no field `{name}` (it has: {fields})")]
    NoField {
        parent: String,
        name: String,
        fields: String,
    },
    /// The document does not deserialize.
    #[error(transparent)]
    Document(#[from] ScenarioError),
    /// The deserialized document cannot be written back as RON.
    #[error(transparent)]
    Serialize(#[from] ron::Error),
    /// The written-back document does not parse.
    #[error(transparent)]
    Syntax(#[from] SyntaxError),
}

/// The RON text of the value at a path of the document as deserialized with every default
/// filled in (e.g. `run.engine` → `(base_step_s: 0.001, …)`); `Err` says why not.
pub(crate) type Materialize<'m> = &'m dyn Fn(&[String]) -> Result<String, PathError>;

fn seg_index(seg: &str) -> Option<usize> {
    seg.parse().ok()
}

/// `seg` names the variant `name`, as written (`WakeShadowing`) or in snake case
/// (`wake_shadowing`, as effect validation names it).
fn names_variant(name: Option<&str>, seg: &str) -> bool {
    let Some(name) = name else { return false };
    if name == seg {
        return true;
    }
    let mut snake = String::with_capacity(name.len() + 4);
    for (k, c) in name.chars().enumerate() {
        if c.is_ascii_uppercase() && k > 0 {
            snake.push('_');
        }
        snake.push(c.to_ascii_lowercase());
    }
    snake == seg
}

/// Follow `segs` from `node`; errors say which prefix of the path failed and why.
pub(crate) fn locate<'n>(
    text: &str,
    node: &'n Node,
    segs: &[String],
) -> Result<Target<'n>, PathError> {
    let mut node = node;
    let mut i = 0;
    loop {
        if i == segs.len() {
            return Ok(Target::Value(node));
        }
        let seg = segs[i].as_str();
        let here = if i == 0 {
            "the document".to_string()
        } else {
            format!("`{}`", segs[..i].join("."))
        };
        match &node.kind {
            Kind::Fields { name, fields, .. } => {
                if let Some(f) = fields.iter().find(|f| f.name == seg) {
                    node = &f.value;
                    i += 1;
                } else if names_variant(name.as_deref(), seg) {
                    i += 1;
                } else if i + 1 == segs.len() {
                    return Ok(Target::Missing {
                        parent: node,
                        name: seg.to_string(),
                    });
                } else {
                    return Ok(Target::MissingPrefix {
                        parent: node,
                        depth: i,
                    });
                }
            }
            Kind::Items {
                name,
                items,
                bracket,
            } => {
                if names_variant(name.as_deref(), seg) {
                    i += 1;
                } else if name.is_some() && !bracket && items.len() == 1 {
                    node = &items[0]; // newtype wrapper: transparent
                } else if let Some(k) = seg_index(seg) {
                    match items.get(k) {
                        Some(n) => {
                            node = n;
                            i += 1;
                        }
                        None => {
                            return Err(PathError::OutOfRange {
                                index: k,
                                here,
                                len: items.len(),
                            });
                        }
                    }
                } else {
                    return Err(PathError::NotAnIndex {
                        here,
                        seg: seg.to_string(),
                    });
                }
            }
            Kind::Map { entries } => {
                let key_is = |k: &Node| text[k.start..k.end].trim_matches('"') == seg;
                match entries.iter().find(|(k, _)| key_is(k)) {
                    Some((_, v)) => {
                        node = v;
                        i += 1;
                    }
                    None => {
                        return Err(PathError::NoKey {
                            here,
                            seg: seg.to_string(),
                        });
                    }
                }
            }
            Kind::Atom => {
                return Err(PathError::BelowValue {
                    here,
                    value: text[node.start..node.end].to_string(),
                    seg: seg.to_string(),
                });
            }
        }
    }
}

/// The path of the innermost value containing byte `offset` (indices as numbers, newtype
/// wrappers skipped).
pub(crate) fn path_at(text: &str, node: &Node, offset: usize) -> Vec<String> {
    let mut path = Vec::new();
    let mut node = node;
    'outer: loop {
        match &node.kind {
            Kind::Fields { fields, .. } => {
                for f in fields {
                    if (f.name_start..f.value.end.max(f.name_start + 1)).contains(&offset) {
                        path.push(f.name.clone());
                        node = &f.value;
                        continue 'outer;
                    }
                }
                return path;
            }
            Kind::Items {
                name,
                items,
                bracket,
            } => {
                let newtype = name.is_some() && !bracket && items.len() == 1;
                for (k, it) in items.iter().enumerate() {
                    if (it.start..it.end.max(it.start + 1)).contains(&offset) {
                        if !newtype {
                            path.push(k.to_string());
                        }
                        node = it;
                        continue 'outer;
                    }
                }
                return path;
            }
            Kind::Map { entries } => {
                for (k, v) in entries {
                    if (k.start..v.end).contains(&offset) {
                        path.push(text[k.start..k.end].trim_matches('"').to_string());
                        node = v;
                        continue 'outer;
                    }
                }
                return path;
            }
            Kind::Atom => return path,
        }
    }
}

/// The innermost node containing `offset`.
pub(crate) fn node_at(node: &Node, offset: usize) -> &Node {
    let children: Vec<&Node> = match &node.kind {
        Kind::Fields { fields, .. } => fields.iter().map(|f| &f.value).collect(),
        Kind::Items { items, .. } => items.iter().collect(),
        Kind::Map { entries } => entries.iter().flat_map(|(k, v)| [k, v]).collect(),
        Kind::Atom => Vec::new(),
    };
    children
        .into_iter()
        .find(|c| (c.start..c.end).contains(&offset))
        .map_or(node, |c| node_at(c, offset))
}

/// One applied edit: original byte range `orig`, replaced by the text at `new` in the
/// edited document, put there by override number `by`.
#[derive(Clone, Debug)]
pub(crate) struct Edit {
    pub orig: (usize, usize),
    pub new: (usize, usize),
    pub by: usize,
}

/// The edited document and how its positions map back.
pub(crate) struct Edited {
    pub text: String,
    pub edits: Vec<Edit>,
}

/// Where a byte of the edited text came from.
pub(crate) enum Origin {
    File(usize),
    Override(usize),
}

impl Edited {
    pub fn origin(&self, offset: usize) -> Origin {
        let mut delta: isize = 0;
        for e in &self.edits {
            if offset < e.new.0 {
                break;
            }
            if offset < e.new.1 {
                return Origin::Override(e.by);
            }
            delta = e.new.1 as isize - e.orig.1 as isize;
        }
        Origin::File((offset as isize - delta).max(0) as usize)
    }
}

/// The insertion of field `name: value` into the struct `parent`: (at, text).
fn insertion(parent: &Node, name: &str, value: &str) -> (usize, String) {
    let Kind::Fields { fields, close, .. } = &parent.kind else {
        unreachable!("Missing is only returned for structs")
    };
    match fields.last() {
        Some(last) => (last.value.end, format!(", {name}: {value}")),
        None => (*close, format!("{name}: {value}")),
    }
}

/// One planned edit: (start, end) in the original text, the replacement, the override's index.
type PlannedEdit = (usize, usize, String, usize);

/// The edit that writes the struct at `prefix`, absent from the file, under `parent`: its
/// default (`materialize`) with the overrides `list` (index, path inside the struct) applied.
fn materialized(
    overrides: &[Override],
    prefix: &[String],
    parent: &Node,
    list: &[(usize, Vec<String>)],
    materialize: Option<Materialize<'_>>,
) -> Result<PlannedEdit, ScenarioError> {
    let first = list[0].0;
    let fail = |why: String| {
        ScenarioError::Override(Box::new(Diagnostic::for_override(
            &overrides[first].spec,
            None,
            why,
        )))
    };
    let here = prefix[..prefix.len() - 1].join(".");
    let name = prefix.last().expect("a prefix of one segment or more");
    let Some(materialize) = materialize else {
        let names: Vec<&str> = match &parent.kind {
            Kind::Fields { fields, .. } => fields.iter().map(|f| f.name.as_str()).collect(),
            _ => Vec::new(),
        };
        return Err(fail(format!(
            "{} has no field `{name}` in the file (it has: {})",
            if here.is_empty() {
                "the document".to_string()
            } else {
                format!("`{here}`")
            },
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            }
        )));
    };
    let default = materialize(prefix).map_err(|e| fail(e.to_string()))?;
    if default.trim() == "None" {
        return Err(fail(format!(
            "`{0}` is not in the file and defaults to None; set it whole (`{0}=Some(...)`)",
            prefix.join(".")
        )));
    }
    let sub = Doc::parse(&default).map_err(|e| {
        fail(format!(
            "the default of `{}` is not RON text: {}",
            prefix.join("."),
            e.msg
        ))
    })?;
    let inner: Vec<Override> = list
        .iter()
        .map(|(k, path)| Override {
            spec: overrides[*k].spec.clone(),
            path: path.clone(),
            value: overrides[*k].value.clone(),
        })
        .collect();
    let edited = apply(&sub, &inner, None)?;
    let (at, rep) = insertion(parent, name, &edited.text);
    Ok((at, at, rep, first))
}

/// Two planned edits that overlap (an override inside another's value) are an error naming
/// both overrides; `plan` is sorted by position.
fn check_overlaps(plan: &[PlannedEdit], overrides: &[Override]) -> Result<(), ScenarioError> {
    for w in plan.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let overlap = b.0 < a.1 || (a.0 == b.0 && (a.1 > a.0 || b.1 > b.0));
        if overlap {
            return Err(ScenarioError::Override(Box::new(Diagnostic::for_override(
                &overrides[b.3].spec,
                None,
                format!(
                    "overlaps the override `{}`; set either the whole value or its fields",
                    overrides[a.3].spec
                ),
            ))));
        }
    }
    Ok(())
}

/// Apply `overrides` to `text` (parsed as `doc`). Errors name the override.
pub(crate) fn apply(
    doc: &Doc<'_>,
    overrides: &[Override],
    materialize: Option<Materialize<'_>>,
) -> Result<Edited, ScenarioError> {
    let text = doc.text;
    let mut plan: Vec<PlannedEdit> = Vec::new();
    // Overrides inside structs the file does not write, by the struct's path: the parent
    // node and the overrides (index, path inside the struct).
    let mut absent: Vec<(Vec<String>, &Node, Vec<(usize, Vec<String>)>)> = Vec::new();
    for (k, o) in overrides.iter().enumerate() {
        let fail = |why: String| {
            ScenarioError::Override(Box::new(Diagnostic::for_override(&o.spec, None, why)))
        };
        match locate(text, &doc.root, &o.path).map_err(|e| fail(e.to_string()))? {
            Target::Value(n) => plan.push((n.start, n.end, o.value.clone(), k)),
            Target::Missing { parent, name } => {
                let (at, rep) = insertion(parent, &name, &o.value);
                plan.push((at, at, rep, k));
            }
            Target::MissingPrefix { parent, depth } => {
                let prefix = o.path[..=depth].to_vec();
                let inner = o.path[depth + 1..].to_vec();
                match absent.iter_mut().find(|(p, _, _)| *p == prefix) {
                    Some((_, _, list)) => list.push((k, inner)),
                    None => absent.push((prefix, parent, vec![(k, inner)])),
                }
            }
        }
    }
    for (prefix, parent, list) in absent {
        plan.push(materialized(
            overrides,
            &prefix,
            parent,
            &list,
            materialize,
        )?);
    }
    plan.sort_by_key(|p| (p.0, p.1));
    check_overlaps(&plan, overrides)?;
    let mut out = String::with_capacity(text.len() + 64);
    let mut edits = Vec::new();
    let mut cursor = 0;
    for (s, e, rep, by) in plan {
        out.push_str(&text[cursor..s]);
        let new_start = out.len();
        out.push_str(&rep);
        edits.push(Edit {
            orig: (s, e),
            new: (new_start, out.len()),
            by,
        });
        cursor = e;
    }
    out.push_str(&text[cursor..]);
    Ok(Edited { text: out, edits })
}
