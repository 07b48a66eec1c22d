//! Output folders that never harm a user's files.
//!
//! Every folder liquidsim writes (a sample, a sequence, an eval report, the asset folder) carries a
//! marker file, [`MARKER`], that records the output's kind, the format version and every file
//! liquidsim wrote into it. That marker is the proof of ownership the rules below rely on:
//!
//! - A new folder is written into a hidden temporary folder beside the destination and renamed into
//!   place only when all files are complete, so a failure (full disk, interrupted render) leaves no
//!   partial output.
//! - An existing folder is replaced only when its marker names the same kind and everything inside
//!   it is listed in the marker; then it is swapped out whole (atomically) and only the files the
//!   marker lists are deleted. A folder holding anything else (a foreign file, a folder liquidsim did
//!   not create) is refused and left exactly as it was.
//! - An existing empty folder is kept (not renamed or replaced): the finished files are moved into
//!   it, the marker last.
//! - Paths that name no folder of their own (`.`, `..`, `/`), the home folder, the current folder
//!   and its ancestors are refused outright.

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// Name of the ownership marker inside every output folder liquidsim writes.
pub const MARKER: &str = ".liquidsim-output.json";

/// Version of the output folder layout recorded in the marker.
pub const OUTPUT_FORMAT_VERSION: u32 = 1;

/// Foreign entries named in a refusal (the rest are counted).
const NAMED_FOREIGN: usize = 3;

/// What an output folder holds (a closed set: the marker records it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum OutputKind {
    /// One rendered sample (`render`, or a dataset's `samples/NNNNNN`).
    Sample,
    /// A pushed-liquid sequence (`sequence`, or a sequence dataset's sample).
    Sequence,
    /// `eval fill`'s report folder.
    EvalFill,
    /// `eval viscosity`'s report folder.
    EvalViscosity,
    /// `assets`' glTF containers.
    Assets,
    /// `export`'s TUM RGB-D folder or MCAP recording(s).
    Export,
}

impl OutputKind {
    /// Human name for messages.
    pub fn describe(self) -> &'static str {
        match self {
            OutputKind::Sample => "sample",
            OutputKind::Sequence => "sequence",
            OutputKind::EvalFill => "fill evaluation report",
            OutputKind::EvalViscosity => "viscosity evaluation report",
            OutputKind::Assets => "asset folder",
            OutputKind::Export => "export",
        }
    }
}

/// The marker's content (`docs/schema/output-marker.schema.json`).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Marker {
    /// What the folder is.
    pub kind: OutputKind,
    /// [`OUTPUT_FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// Version of the liquidsim that wrote it.
    pub liquidsim_version: String,
    /// Every file liquidsim wrote, relative to the folder, `/`-separated (the marker excluded).
    pub files: Vec<String>,
}

impl Marker {
    fn new(kind: OutputKind, files: Vec<String>) -> Marker {
        Marker {
            kind,
            format_version: OUTPUT_FORMAT_VERSION,
            liquidsim_version: env!("CARGO_PKG_VERSION").to_string(),
            files,
        }
    }
}

/// Reads the marker of `dir`: `Ok(None)` when there is none.
pub fn read_marker(dir: &Path) -> Result<Option<Marker>> {
    let path = dir.join(MARKER);
    let text = match fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    let marker: Marker = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a liquidsim output marker", path.display()))?;
    Ok(Some(marker))
}

fn write_marker(dir: &Path, marker: &Marker) -> Result<()> {
    let path = dir.join(MARKER);
    let text = serde_json::to_string_pretty(marker).expect("a marker always serialises") + "\n";
    super::write_atomically(&path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Records `name` (relative to `dir`) as liquidsim's in the marker of `dir`, when `dir` is a marked
/// output; a no-op elsewhere. Used by commands that add a file to an existing output (`preview`).
pub fn adopt_file(dir: &Path, name: &str) -> Result<()> {
    if let Some(mut marker) = read_marker(dir)? {
        if !marker.files.iter().any(|f| f == name) {
            marker.files.push(name.to_string());
            marker.files.sort();
            write_marker(dir, &marker)?;
        }
    }
    Ok(())
}

/// Refuses destinations that name no folder of their own or that hold the user's world: the
/// file-system root, the home folder, the current folder and its ancestors.
pub fn check_destination(target: &Path) -> Result<()> {
    if target.as_os_str().is_empty() {
        bail!("the output folder is empty: give a folder name");
    }
    if target.file_name().is_none() {
        bail!(
            "{}: names no folder of its own (give a new folder, e.g. {})",
            target.display(),
            Path::new(target).join("out").display()
        );
    }
    if fs::symlink_metadata(target).is_ok_and(|m| m.file_type().is_symlink()) {
        bail!(
            "{} is a symbolic link: give the folder itself",
            target.display()
        );
    }
    let Ok(real) = fs::canonicalize(target) else {
        return Ok(()); // does not exist yet
    };
    if real.parent().is_none() {
        bail!(
            "{}: refusing to write into the file-system root",
            target.display()
        );
    }
    if let Some(home) = std::env::var_os("HOME").and_then(|h| fs::canonicalize(h).ok()) {
        if real == home {
            bail!(
                "{}: refusing to write into the home folder",
                target.display()
            );
        }
    }
    if let Ok(cwd) = std::env::current_dir().and_then(fs::canonicalize) {
        if cwd.starts_with(&real) {
            bail!(
                "{}: refusing to write into the current folder or one that contains it",
                target.display()
            );
        }
    }
    Ok(())
}

/// Every file and folder under `dir`, relative and `/`-separated: (files, folders, other entries
/// such as symbolic links). The marker itself is left out.
fn walk(dir: &Path) -> Result<(Vec<String>, Vec<String>, Vec<String>)> {
    let (mut files, mut dirs, mut other) = (Vec::new(), Vec::new(), Vec::new());
    let mut stack = vec![(dir.to_path_buf(), String::new())];
    while let Some((path, rel)) = stack.pop() {
        let entries =
            fs::read_dir(&path).with_context(|| format!("cannot read {}", path.display()))?;
        for entry in entries {
            let entry = entry.with_context(|| format!("cannot read {}", path.display()))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let r = if rel.is_empty() {
                name.clone()
            } else {
                format!("{rel}/{name}")
            };
            if rel.is_empty() && name == MARKER {
                continue;
            }
            let ty = entry
                .file_type()
                .with_context(|| format!("cannot read {}", entry.path().display()))?;
            if ty.is_dir() {
                dirs.push(r.clone());
                stack.push((entry.path(), r));
            } else if ty.is_file() {
                files.push(r);
            } else {
                other.push(r);
            }
        }
    }
    files.sort();
    dirs.sort();
    Ok((files, dirs, other))
}

/// Entries of `dir` that its marker does not list as liquidsim's: files not in `marker.files`,
/// folders that hold none of them, anything that is neither a file nor a folder.
fn foreign_entries(dir: &Path, marker: &Marker) -> Result<Vec<String>> {
    let listed: BTreeSet<&str> = marker.files.iter().map(String::as_str).collect();
    let (files, dirs, other) = walk(dir)?;
    let mut foreign: Vec<String> = files
        .into_iter()
        .filter(|f| !listed.contains(f.as_str()))
        .collect();
    for d in dirs {
        let prefix = format!("{d}/");
        if !listed.iter().any(|f| f.starts_with(&prefix)) {
            foreign.push(format!("{d}/"));
        }
    }
    foreign.extend(other);
    foreign.sort();
    Ok(foreign)
}

/// Whether the existing folder `target` may be replaced by a new output of `kind`; `Ok(true)` for
/// an empty folder (filled in place), `Ok(false)` for a replaceable liquidsim output, an error
/// otherwise.
fn check_replaceable(target: &Path, kind: OutputKind) -> Result<bool> {
    let meta = fs::symlink_metadata(target)
        .with_context(|| format!("cannot read {}", target.display()))?;
    if !meta.is_dir() {
        bail!("{} exists and is not a folder", target.display());
    }
    let marker = match read_marker(target)? {
        Some(m) => m,
        None => {
            let empty = fs::read_dir(target)
                .with_context(|| format!("cannot read {}", target.display()))?
                .next()
                .is_none();
            if empty {
                return Ok(true);
            }
            bail!(
                "{} is not empty and is not a liquidsim output (no {MARKER}): choose a new or empty folder; nothing was changed",
                target.display()
            );
        }
    };
    if marker.kind != kind {
        bail!(
            "{} holds a liquidsim {}, not a {}: choose another folder; nothing was changed",
            target.display(),
            marker.kind.describe(),
            kind.describe()
        );
    }
    let foreign = foreign_entries(target, &marker)?;
    if !foreign.is_empty() {
        let named: Vec<&str> = foreign
            .iter()
            .take(NAMED_FOREIGN)
            .map(String::as_str)
            .collect();
        let more = foreign.len().saturating_sub(NAMED_FOREIGN);
        let more = if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        };
        bail!(
            "{} is a liquidsim {} but also holds files liquidsim did not write ({}{more}): move them away or choose another folder; nothing was changed",
            target.display(),
            kind.describe(),
            named.join(", ")
        );
    }
    Ok(false)
}

/// An output being written. Dropped without [`OutputDir::commit`], it removes its temporary folder.
pub struct OutputDir {
    target: PathBuf,
    temp: PathBuf,
    kind: OutputKind,
    committed: bool,
}

impl OutputDir {
    /// Starts an output of `kind` that will end up at `target`, refusing (before any work) a
    /// destination it may not replace.
    pub fn create(target: &Path, kind: OutputKind) -> Result<OutputDir> {
        check_destination(target)?;
        if fs::symlink_metadata(target).is_ok() {
            check_replaceable(target, kind)?;
        }
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&parent)
            .with_context(|| format!("cannot create folder {}", parent.display()))?;
        let name = target
            .file_name()
            .context("an output folder needs a name")?
            .to_string_lossy()
            .into_owned();
        remove_stale(&parent, &name);
        let temp = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if fs::symlink_metadata(&temp).is_ok() && matches!(read_marker(&temp), Ok(Some(_))) {
            fs::remove_dir_all(&temp).ok(); // left by an earlier process with this id
        }
        if fs::symlink_metadata(&temp).is_ok() {
            bail!(
                "{} already exists (another liquidsim with this process id?): remove it or choose another folder",
                temp.display()
            );
        }
        fs::create_dir(&temp)
            .with_context(|| format!("cannot write to folder {}", parent.display()))?;
        let dir = OutputDir {
            target: target.to_path_buf(),
            temp,
            kind,
            committed: false,
        };
        // The marker first: a temporary folder left by a killed process is provably ours.
        write_marker(&dir.temp, &Marker::new(kind, Vec::new()))?;
        Ok(dir)
    }

    /// Path of file `name` inside the temporary folder (`""`: the folder itself).
    pub fn file(&self, name: &str) -> PathBuf {
        self.temp.join(name)
    }

    /// Moves the finished output into place (see the module's rules) and returns its path.
    pub fn commit(mut self) -> Result<PathBuf> {
        let (files, _, other) = walk(&self.temp)?;
        if let Some(o) = other.first() {
            bail!("{}: an output must hold only files and folders", o);
        }
        let marker = Marker::new(self.kind, files.clone());
        write_marker(&self.temp, &marker)?;
        // Checked again: the destination may have changed during a long render.
        let exists = fs::symlink_metadata(&self.target).is_ok();
        let fill_in_place = exists && check_replaceable(&self.target, self.kind)?;
        if !exists {
            fs::rename(&self.temp, &self.target).with_context(|| {
                format!("cannot move the output into {}", self.target.display())
            })?;
        } else if fill_in_place {
            self.move_into_empty(&files)?;
        } else {
            let aside = self.temp.with_extension("old");
            fs::rename(&self.target, &aside)
                .with_context(|| format!("cannot replace {}", self.target.display()))?;
            if let Err(e) = fs::rename(&self.temp, &self.target) {
                fs::rename(&aside, &self.target).ok();
                return Err(e).with_context(|| {
                    format!("cannot move the output into {}", self.target.display())
                });
            }
            remove_owned(&aside);
        }
        self.committed = true;
        Ok(self.target.clone())
    }

    /// Moves the files of the temporary folder into the existing empty target, the marker last; on
    /// failure the files already moved are taken out again.
    fn move_into_empty(&self, files: &[String]) -> Result<()> {
        let mut moved: Vec<PathBuf> = Vec::new();
        let mut made: Vec<PathBuf> = Vec::new();
        let result = (|| -> Result<()> {
            for f in files.iter().map(String::as_str).chain([MARKER]) {
                let to = self.target.join(f);
                if let Some(p) = to.parent() {
                    if !p.exists() {
                        fs::create_dir_all(p)
                            .with_context(|| format!("cannot create {}", p.display()))?;
                        made.push(p.to_path_buf());
                    }
                }
                // rename() would replace a file that appeared since the check: never a user's.
                if fs::symlink_metadata(&to).is_ok() {
                    bail!(
                        "{} appeared during the render; nothing of it was changed",
                        to.display()
                    );
                }
                fs::rename(self.temp.join(f), &to)
                    .with_context(|| format!("cannot move the output into {}", to.display()))?;
                moved.push(to);
            }
            Ok(())
        })();
        if result.is_err() {
            for f in &moved {
                fs::remove_file(f).ok();
            }
            for d in made.iter().rev() {
                fs::remove_dir(d).ok();
            }
        }
        result
    }
}

/// Deletes a folder that was liquidsim's output: only the files its marker lists, then the folders
/// they leave empty. Anything else (a file that appeared during the swap) stays, with a warning.
fn remove_owned(dir: &Path) {
    let Ok(Some(marker)) = read_marker(dir) else {
        eprintln!(
            "warning: {} was left in place: its marker could not be read",
            dir.display()
        );
        return;
    };
    for f in &marker.files {
        fs::remove_file(dir.join(f)).ok();
    }
    if let Ok((_, mut dirs, _)) = walk(dir) {
        dirs.sort_by_key(|d| std::cmp::Reverse(d.matches('/').count()));
        for d in dirs {
            fs::remove_dir(dir.join(d)).ok();
        }
    }
    fs::remove_file(dir.join(MARKER)).ok();
    if fs::remove_dir(dir).is_err() {
        eprintln!(
            "warning: {} holds files liquidsim did not write and was left in place",
            dir.display()
        );
    }
}

/// Removes `.NAME.partial-PID` (and `.old`) folders left by processes that no longer run (a
/// render killed by a signal cannot clean up after itself), and only those that carry liquidsim's
/// marker (written first into every temporary folder). Where process liveness cannot be told (no `/proc`), nothing is removed.
fn remove_stale(parent: &Path, name: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let prefix = format!(".{name}.partial-");
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = file.strip_prefix(&prefix) else {
            continue;
        };
        let pid = rest.trim_end_matches(".old");
        let dead = pid.parse::<u32>().is_ok() && !Path::new("/proc").join(pid).exists();
        let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        if dead && is_dir && matches!(read_marker(&entry.path()), Ok(Some(_))) {
            if file.ends_with(".old") {
                remove_owned(&entry.path()); // a replaced output: its marker lists its files
            } else {
                fs::remove_dir_all(entry.path()).ok(); // a temporary folder: all of it ours
            }
        }
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            // This process made the temporary folder and wrote everything in it.
            fs::remove_dir_all(&self.temp).ok();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn commit_one(target: &Path, name: &str, text: &str) -> Result<PathBuf> {
        let dir = OutputDir::create(target, OutputKind::Sample)?;
        fs::write(dir.file(name), text).unwrap();
        dir.commit()
    }

    #[test]
    fn a_sample_replaces_its_own_old_folder_whole_and_cleans_up() {
        let tmp = tempfile::tempdir().unwrap();
        let target = tmp.path().join("s");
        commit_one(&target, "old.txt", "old").unwrap();
        // A leftover of a killed render (no process has this pid), marked as ours.
        let stale = tmp.path().join(".s.partial-4000000000");
        fs::create_dir(&stale).unwrap();
        write_marker(&stale, &Marker::new(OutputKind::Sample, vec![])).unwrap();
        // An unmarked folder with the same pattern is not ours and stays.
        let lookalike = tmp.path().join(".s.partial-4000000001");
        fs::create_dir(&lookalike).unwrap();
        fs::write(lookalike.join("mine.txt"), "user").unwrap();
        commit_one(&target, "new.txt", "new").unwrap();
        assert!(!stale.exists(), "stale partial folder removed");
        assert!(
            lookalike.join("mine.txt").exists(),
            "unmarked look-alike kept"
        );
        assert!(target.join("new.txt").exists());
        assert!(!target.join("old.txt").exists(), "replaced as a whole");
        let marker = read_marker(&target).unwrap().unwrap();
        assert_eq!(marker.files, vec!["new.txt".to_string()]);
        assert_eq!(marker.kind, OutputKind::Sample);
        assert_eq!(fs::read_dir(tmp.path()).unwrap().count(), 2);
        // Dropped without commit: the temporary folder goes, the target stays as it was.
        let dir = OutputDir::create(&target, OutputKind::Sample).unwrap();
        fs::write(dir.file("half.txt"), "x").unwrap();
        drop(dir);
        assert!(target.join("new.txt").exists() && !target.join("half.txt").exists());
        assert_eq!(fs::read_dir(tmp.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_folder_liquidsim_did_not_write_is_refused_and_untouched() {
        let tmp = tempfile::tempdir().unwrap();
        // A user's folder with files: refused before any work.
        let user = tmp.path().join("photos");
        fs::create_dir(&user).unwrap();
        fs::write(user.join("cat.jpg"), "meow").unwrap();
        let e = commit_one(&user, "rgb.png", "x").unwrap_err().to_string();
        assert!(e.contains("not a liquidsim output"), "{e}");
        assert_eq!(fs::read_to_string(user.join("cat.jpg")).unwrap(), "meow");
        assert_eq!(fs::read_dir(&user).unwrap().count(), 1);
        // Our own output with a foreign file added: refused, both kept.
        let ours = tmp.path().join("sample");
        commit_one(&ours, "rgb.png", "1").unwrap();
        fs::write(ours.join("notes.txt"), "keep me").unwrap();
        fs::create_dir(ours.join("extra")).unwrap();
        let e = commit_one(&ours, "rgb.png", "2").unwrap_err().to_string();
        assert!(e.contains("notes.txt") && e.contains("extra/"), "{e}");
        assert_eq!(fs::read_to_string(ours.join("rgb.png")).unwrap(), "1");
        assert_eq!(
            fs::read_to_string(ours.join("notes.txt")).unwrap(),
            "keep me"
        );
        // A foreign file that appears during the render is caught at commit.
        let later = tmp.path().join("later");
        commit_one(&later, "rgb.png", "1").unwrap();
        let dir = OutputDir::create(&later, OutputKind::Sample).unwrap();
        fs::write(dir.file("rgb.png"), "2").unwrap();
        fs::write(later.join("arrived.txt"), "user").unwrap();
        assert!(dir.commit().is_err());
        assert_eq!(fs::read_to_string(later.join("rgb.png")).unwrap(), "1");
        assert!(later.join("arrived.txt").exists());
        // Another kind of output is not replaced by a sample.
        let seq = tmp.path().join("seq");
        let dir = OutputDir::create(&seq, OutputKind::Sequence).unwrap();
        fs::write(dir.file("sequence.json"), "{}").unwrap();
        dir.commit().unwrap();
        let e = commit_one(&seq, "rgb.png", "x").unwrap_err().to_string();
        assert!(e.contains("holds a liquidsim sequence"), "{e}");
        // Nothing but the outputs themselves was left beside them.
        let names: BTreeSet<String> = fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 4, "{names:?}");
    }

    #[test]
    fn an_empty_folder_is_filled_in_place_not_replaced() {
        let tmp = tempfile::tempdir().unwrap();
        let target = tmp.path().join("empty");
        fs::create_dir(&target).unwrap();
        #[cfg(unix)]
        let inode = {
            use std::os::unix::fs::MetadataExt;
            fs::metadata(&target).unwrap().ino()
        };
        let dir = OutputDir::create(&target, OutputKind::Sequence).unwrap();
        fs::create_dir(dir.file("frames")).unwrap();
        fs::write(dir.file("frames/a.txt"), "a").unwrap();
        dir.commit().unwrap();
        assert_eq!(
            fs::read_to_string(target.join("frames/a.txt")).unwrap(),
            "a"
        );
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            assert_eq!(fs::metadata(&target).unwrap().ino(), inode, "same folder");
        }
        let marker = read_marker(&target).unwrap().unwrap();
        assert_eq!(marker.files, vec!["frames/a.txt".to_string()]);
    }

    #[test]
    fn destinations_that_are_not_a_folder_of_their_own_are_refused() {
        for bad in [".", "..", "/", "", "a/.."] {
            assert!(
                OutputDir::create(Path::new(bad), OutputKind::Sample).is_err(),
                "{bad:?} accepted"
            );
        }
        let cwd = std::env::current_dir().unwrap();
        let e = check_destination(&cwd).unwrap_err().to_string();
        assert!(e.contains("current folder"), "{e}");
        if let Some(parent) = cwd.parent() {
            assert!(check_destination(parent).is_err());
        }
        if let Some(home) = std::env::var_os("HOME") {
            assert!(check_destination(Path::new(&home)).is_err());
        }
    }
}
