//! Scenes: the TOML description ([`desc`]), the liquids library ([`liquids`]), and the compiled,
//! validated scene ([`build`]) that renderers take.
//!
//! Errors name the file, the line and column, and the field: `scenes/bad.toml:7:1:
//! container.wall_thickness_m: must be a positive finite length (got -0.004)`.
// Input reaches these modules: no panicking shortcuts outside tests (issue 23).
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod build;
pub mod desc;
pub mod liquids;
pub mod sloshing;
pub mod strict;
pub mod waterline;

/// The validation failure of a field, as `scene::Invalid` for the scene's callers.
pub use crate::validate::Invalid;
pub use build::{ContainerInfo, Fill, Overrides, Scene};
pub use desc::SceneDesc;
pub use liquids::Liquid;

use std::fmt;
use std::path::{Path, PathBuf};

/// Largest scene file accepted, bytes.
pub const MAX_SCENE_BYTES: u64 = 1 << 20;

/// A scene file that cannot be used, with where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    /// The scene file.
    pub file: PathBuf,
    /// 1-based line of the offending key, when known.
    pub line: Option<usize>,
    /// 1-based column, when known.
    pub column: Option<usize>,
    /// Dotted path of the field (`container.height_m`, `light[1].size_m`); empty when unknown.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(col) = self.column {
                write!(f, ":{col}")?;
            }
        }
        if !self.field.is_empty() {
            write!(f, ": {}", self.field)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SceneError {}

/// Reads, parses, validates and compiles the scene file at `path`.
pub fn load(path: &Path, overrides: &Overrides) -> Result<Scene, SceneError> {
    let fail = |line, column, field: String, message: String| SceneError {
        file: path.to_path_buf(),
        line,
        column,
        field,
        message,
    };
    let text = crate::input::read_text_limited(path, MAX_SCENE_BYTES)
        .map_err(|e| fail(None, None, String::new(), e.to_string()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    load_text(&text, path, dir, overrides)
}

/// Parses, validates and compiles scene `text`; errors name `origin` (a file or a generated
/// scene's label) and relative asset paths resolve against `asset_dir`.
pub fn load_text(
    text: &str,
    origin: &Path,
    asset_dir: &Path,
    overrides: &Overrides,
) -> Result<Scene, SceneError> {
    let fail = |line, column, field: String, message: String| SceneError {
        file: origin.to_path_buf(),
        line,
        column,
        field,
        message,
    };
    let text = text.to_string();
    let keys = KeyIndex::new(&text);
    let desc: SceneDesc = toml::from_str(&text).map_err(|e| {
        let raw = e.message().trim();
        let message = crate::input::sanitize_message(raw);
        let (line, col, field) = match (keys.unknown_key(raw, e.span()), e.span()) {
            (Some((path, offset)), _) => {
                let (l, c) = line_col(&text, offset);
                (Some(l), Some(c), path)
            }
            (None, Some(span)) => {
                let (l, c) = line_col(&text, span.start);
                (Some(l), Some(c), keys.path_at(span.start))
            }
            (None, None) => (None, None, String::new()),
        };
        fail(line, col, field, message)
    })?;
    let mut scene = build::compile(desc, asset_dir, overrides).map_err(|inv| {
        let (line, col) = keys.position(&text, &inv.field);
        fail(line, col, inv.field, inv.message)
    })?;
    scene.source = SourceMap {
        origin: origin.to_path_buf(),
        text,
        keys,
    };
    Ok(scene)
}

/// Where a loaded scene's keys stand in its text, to locate errors found after loading (a
/// `[slosh]` push that the liquid cannot follow, say).
#[derive(Clone, Debug, Default)]
pub struct SourceMap {
    origin: PathBuf,
    text: String,
    keys: KeyIndex,
}

impl SourceMap {
    /// An error at `field` (its key, or its closest given parent), in the scene's file.
    pub fn error(&self, field: &str, message: impl Into<String>) -> SceneError {
        let (line, column) = self.keys.position(&self.text, field);
        SceneError {
            file: self.origin.clone(),
            line,
            column,
            field: field.to_string(),
            message: message.into(),
        }
    }
}

/// 1-based line and column of byte `offset` in `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Byte spans of every key of a TOML document, by dotted path (`light[1].size_m`).
#[derive(Clone, Debug, Default)]
pub(crate) struct KeyIndex {
    entries: Vec<(String, std::ops::Range<usize>)>,
}

impl KeyIndex {
    pub(crate) fn new(text: &str) -> KeyIndex {
        let mut entries = Vec::new();
        if let Ok(doc) = toml_edit::ImDocument::parse(text.to_string()) {
            walk_table(doc.as_table(), "", &mut entries);
        }
        KeyIndex { entries }
    }

    /// Line and column in `text` of the key at `path` (or its closest existing parent).
    pub(crate) fn position(&self, text: &str, path: &str) -> (Option<usize>, Option<usize>) {
        self.locate(path)
            .map(|off| line_col(text, off))
            .map_or((None, None), |(l, c)| (Some(l), Some(c)))
    }

    /// Offset of the key at `path`, or of its closest existing parent.
    pub(crate) fn locate(&self, path: &str) -> Option<usize> {
        let mut p = path.to_string();
        loop {
            if let Some((_, span)) = self.entries.iter().find(|(k, _)| *k == p) {
                return Some(span.start);
            }
            let cut = p.rfind(['.', '['])?;
            p.truncate(cut);
        }
    }

    /// For "unknown field `x`" errors (whose span serde may report as the whole table), the
    /// path and offset of the key `x` inside the reported span.
    pub(crate) fn unknown_key(
        &self,
        message: &str,
        span: Option<std::ops::Range<usize>>,
    ) -> Option<(String, usize)> {
        // "unknown field `x`", "field `x` does not apply ..." name the key in backticks.
        if !(message.starts_with("unknown field `") || message.starts_with("field `")) {
            return None;
        }
        let rest = &message[message.find('`')? + 1..];
        let name = &rest[..rest.find('`')?];
        let span = span.unwrap_or(0..usize::MAX);
        self.entries
            .iter()
            .filter(|(k, s)| {
                let last = k.rsplit(['.', ']']).next().unwrap_or(k);
                last == name && s.start >= span.start && s.start <= span.end
            })
            .map(|(k, s)| (k.clone(), s.start))
            .next()
    }

    /// Dotted path of the innermost key whose span (key through value) contains `offset`.
    pub(crate) fn path_at(&self, offset: usize) -> String {
        self.entries
            .iter()
            .filter(|(_, span)| span.contains(&offset))
            .max_by_key(|(k, _)| k.len())
            .map(|(k, _)| k.clone())
            .unwrap_or_default()
    }
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

fn walk_table(
    table: &toml_edit::Table,
    prefix: &str,
    out: &mut Vec<(String, std::ops::Range<usize>)>,
) {
    for (key, item) in table.iter() {
        let path = join(prefix, key);
        let key_span = table.key(key).and_then(|k| k.span());
        match item {
            toml_edit::Item::Table(t) => {
                if let Some(s) = key_span.or_else(|| t.span()) {
                    out.push((path.clone(), s));
                }
                walk_table(t, &path, out);
            }
            toml_edit::Item::ArrayOfTables(a) => {
                for (i, t) in a.iter().enumerate() {
                    let p = format!("{path}[{i}]");
                    if let Some(s) = t.span() {
                        out.push((p.clone(), s));
                    }
                    walk_table(t, &p, out);
                }
            }
            toml_edit::Item::Value(v) => {
                let span = match (key_span, v.span()) {
                    (Some(k), Some(v)) => Some(k.start..v.end),
                    (k, v) => k.or(v),
                };
                if let Some(s) = span {
                    out.push((path.clone(), s));
                }
                walk_value(v, &path, out);
            }
            toml_edit::Item::None => {}
        }
    }
}

/// The keys inside a value: inline tables' keys and arrays' elements (`axes.containers[1].kind`),
/// at any depth.
fn walk_value(
    value: &toml_edit::Value,
    path: &str,
    out: &mut Vec<(String, std::ops::Range<usize>)>,
) {
    match value {
        toml_edit::Value::InlineTable(t) => {
            for (k, v) in t.iter() {
                let p = join(path, k);
                let span = match (t.key(k).and_then(|k| k.span()), v.span()) {
                    (Some(k), Some(v)) => Some(k.start..v.end),
                    (k, v) => k.or(v),
                };
                if let Some(s) = span {
                    out.push((p.clone(), s));
                }
                walk_value(v, &p, out);
            }
        }
        toml_edit::Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                let p = format!("{path}[{i}]");
                if let Some(s) = v.span() {
                    out.push((p.clone(), s));
                }
                walk_value(v, &p, out);
            }
        }
        _ => {}
    }
}
