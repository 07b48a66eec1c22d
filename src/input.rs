//! Reading what users hand us, safely: files (including pipes, devices and standard input)
//! read through a byte limit, and user text echoed in messages shortened and made harmless.
//!
//! [`read_limited`] is the one bounded reader of every file a user hands liquidsim (scene and
//! sweep files, the projector's pattern PNG, glTF files and buffers, recordings read by the
//! estimators); [`user_text`] is the one way messages quote a user's string. A leaf module: it
//! depends on nothing in the crate, so every layer may use it.

use std::fmt;
use std::io::Read;
use std::path::Path;

/// Why a file could not be read.
#[derive(Debug)]
pub enum ReadError {
    /// The operating system refused (missing file, permissions, a folder...).
    Io(std::io::Error),
    /// More than `limit` bytes: refused before reading the rest.
    TooLarge {
        /// The limit, bytes.
        limit: u64,
    },
    /// The bytes are not UTF-8 text (from [`read_text_limited`]).
    NotText {
        /// Byte offset of the first invalid sequence.
        offset: usize,
    },
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReadError::Io(e) => write!(f, "cannot read: {e}"),
            ReadError::TooLarge { limit } => write!(
                f,
                "larger than the limit of {limit} bytes (read stopped there; pipes and devices count too)"
            ),
            ReadError::NotText { offset } => {
                write!(f, "not UTF-8 text (invalid byte at offset {offset})")
            }
        }
    }
}

impl std::error::Error for ReadError {}

/// The bytes of `path`, at most `limit` of them: reads through `Read::take(limit + 1)`, so a
/// regular file, a pipe, `/dev/stdin` or `/dev/zero` alike cost at most `limit + 1` bytes of
/// memory before being refused.
pub fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>, ReadError> {
    let file = std::fs::File::open(path).map_err(ReadError::Io)?;
    // A regular file's size is known: refuse at once, without reading.
    if let Ok(meta) = file.metadata() {
        if meta.is_file() && meta.len() > limit {
            return Err(ReadError::TooLarge { limit });
        }
    }
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(ReadError::Io)?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge { limit });
    }
    Ok(bytes)
}

/// [`read_limited`] as UTF-8 text.
pub fn read_text_limited(path: &Path, limit: u64) -> Result<String, ReadError> {
    let bytes = read_limited(path, limit)?;
    String::from_utf8(bytes).map_err(|e| ReadError::NotText {
        offset: e.utf8_error().valid_up_to(),
    })
}

/// Longest user string quoted whole in a message, characters.
pub const MAX_QUOTED_CHARS: usize = 60;

/// Whether `c` reorders or hides text on a terminal: the Unicode bidirectional controls and
/// marks (a right-to-left override can make a message read backwards).
fn is_bidi_control(c: char) -> bool {
    matches!(c,
        '\u{061C}' | '\u{200E}' | '\u{200F}' | '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
}

/// Pushes `c` to `out`, escaped as `\u{..}` when it is a control or bidi character.
fn push_escaped(out: &mut String, c: char) {
    if c.is_control() || is_bidi_control(c) || c == '\u{FEFF}' {
        out.push_str(&format!("\\u{{{:x}}}", c as u32));
    } else {
        out.push(c);
    }
}

/// `s` as a message may quote it: at most [`MAX_QUOTED_CHARS`] characters (then "…" and the
/// total length), control and bidi characters escaped as `\u{..}`.
pub fn user_text(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars().take(MAX_QUOTED_CHARS) {
        push_escaped(&mut out, c);
    }
    let n = s.chars().count();
    if n > MAX_QUOTED_CHARS {
        out.push_str(&format!("… ({n} characters)"));
    }
    out
}

/// A parser's message made safe to print: every backtick-quoted part (where serde and toml put
/// the user's keys and values) shortened as [`user_text`] does, and control and bidi characters
/// escaped everywhere.
pub fn sanitize_message(message: &str) -> String {
    let mut out = String::new();
    let mut parts = message.split('`');
    let mut inside = false;
    let mut first = true;
    for part in parts.by_ref() {
        if !first {
            out.push('`');
        }
        first = false;
        if inside {
            out.push_str(&user_text(part));
        } else {
            for c in part.chars() {
                if c == '\n' {
                    out.push(c);
                } else {
                    push_escaped(&mut out, c);
                }
            }
        }
        inside = !inside;
    }
    out
}

/// An error and its causes joined by ": ", each message once, as the CLI prints it after
/// `error: ` (and the Python bindings raise it): a cause whose text its parent already ends with
/// (an image or EXR error that wraps an I/O error and prints it too) is left out.
pub fn error_message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let msg = cause.to_string();
        if msg.is_empty() || out.ends_with(&msg) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&msg);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn user_text_truncates_and_escapes() {
        let long = "a".repeat(900_000);
        let q = user_text(&long);
        assert!(q.starts_with(&"a".repeat(60)));
        assert!(q.ends_with("… (900000 characters)"), "{q}");
        assert!(q.chars().count() < 90);
        assert_eq!(user_text("wa\u{202E}ter\n"), "wa\\u{202e}ter\\u{a}");
        assert_eq!(user_text("milk"), "milk");
    }

    #[test]
    fn sanitize_message_shortens_quoted_parts_only() {
        let m = format!("unknown variant `{}`, expected `mug`", "x".repeat(100));
        let s = sanitize_message(&m);
        assert!(s.starts_with(&format!("unknown variant `{}…", "x".repeat(60))));
        assert!(s.ends_with("expected `mug`"), "{s}");
        assert_eq!(sanitize_message("a\u{1b}[31m b"), "a\\u{1b}[31m b");
    }

    #[test]
    fn read_limited_stops_at_the_limit_on_a_device() {
        // /dev/zero never ends: the reader must stop after limit + 1 bytes.
        let e = read_limited(Path::new("/dev/zero"), 1000).unwrap_err();
        assert!(matches!(e, ReadError::TooLarge { limit: 1000 }), "{e}");
        assert!(e.to_string().contains("limit of 1000 bytes"));
    }
}
