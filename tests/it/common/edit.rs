//! Checked edits of scene and sweep text.

/// `text` with the one occurrence of `from` replaced by `to`; panics when `from` occurs zero or
/// several times, so that an edit of a scene can never silently miss (and the test then check the
/// unedited scene).
#[track_caller]
pub fn edit(text: &str, from: &str, to: &str) -> String {
    let n = text.matches(from).count();
    assert!(
        n == 1,
        "edit: {from:?} occurs {n} times in the text (exactly once expected):\n{text}"
    );
    text.replacen(from, to, 1)
}
