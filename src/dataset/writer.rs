//! Atomic sample folders: every file of a sample is written into a hidden temporary folder beside
//! the destination, which replaces the destination only once all files are complete. A failure
//! (full disk, unwritable folder, interrupted render) leaves no partial sample behind, and an
//! existing sample folder is only ever replaced whole.

use anyhow::{bail, Context, Result};
use std::fs;
use std::path::{Path, PathBuf};

/// A sample being written. Dropped without [`SampleDir::commit`], it removes its temporary folder.
pub struct SampleDir {
    target: PathBuf,
    temp: PathBuf,
    committed: bool,
}

impl SampleDir {
    /// Starts a sample that will end up at `target`.
    pub fn create(target: &Path) -> Result<SampleDir> {
        if target.exists() && !target.is_dir() {
            bail!("{} exists and is not a folder", target.display());
        }
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&parent)
            .with_context(|| format!("cannot create folder {}", parent.display()))?;
        let name = target
            .file_name()
            .with_context(|| format!("{}: give the sample a folder name", target.display()))?
            .to_string_lossy()
            .into_owned();
        remove_stale(&parent, &name);
        let temp = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if temp.exists() {
            fs::remove_dir_all(&temp).ok();
        }
        fs::create_dir(&temp)
            .with_context(|| format!("cannot write to folder {}", parent.display()))?;
        Ok(SampleDir {
            target: target.to_path_buf(),
            temp,
            committed: false,
        })
    }

    /// Path of file `name` inside the temporary folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.temp.join(name)
    }

    /// Moves the finished sample into place. An existing folder is replaced as a whole: it is
    /// renamed aside, the new one renamed in, and only then the old one removed; if the swap
    /// fails, the old folder is put back.
    pub fn commit(mut self) -> Result<PathBuf> {
        if self.target.exists() {
            let aside = self.temp.with_extension("old");
            fs::rename(&self.target, &aside)
                .with_context(|| format!("cannot replace {}", self.target.display()))?;
            if let Err(e) = fs::rename(&self.temp, &self.target) {
                fs::rename(&aside, &self.target).ok();
                return Err(e).with_context(|| {
                    format!("cannot move the sample into {}", self.target.display())
                });
            }
            fs::remove_dir_all(&aside).ok();
        } else {
            fs::rename(&self.temp, &self.target).with_context(|| {
                format!("cannot move the sample into {}", self.target.display())
            })?;
        }
        self.committed = true;
        Ok(self.target.clone())
    }
}

/// Removes `.NAME.partial-PID` (and `.old`) folders left by processes that no longer run (a
/// render killed by a signal cannot clean up after itself). Where process liveness cannot be
/// told (no `/proc`), nothing is removed.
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
        if pid.parse::<u32>().is_ok() && !Path::new("/proc").join(pid).exists() {
            fs::remove_dir_all(entry.path()).ok();
        }
    }
}

impl Drop for SampleDir {
    fn drop(&mut self) {
        if !self.committed {
            fs::remove_dir_all(&self.temp).ok();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_replaces_the_old_folder_whole_and_cleans_up() {
        let tmp = tempfile::tempdir().unwrap();
        let target = tmp.path().join("s");
        // A leftover of a killed render (no process has this pid) and an older sample.
        let stale = tmp.path().join(".s.partial-4000000000");
        fs::create_dir(&stale).unwrap();
        fs::create_dir(&target).unwrap();
        fs::write(target.join("old.txt"), "old").unwrap();
        let dir = SampleDir::create(&target).unwrap();
        assert!(!stale.exists(), "stale partial folder removed");
        fs::write(dir.file("new.txt"), "new").unwrap();
        dir.commit().unwrap();
        assert!(target.join("new.txt").exists());
        assert!(!target.join("old.txt").exists(), "replaced as a whole");
        assert_eq!(
            fs::read_dir(tmp.path()).unwrap().count(),
            1,
            "nothing else left"
        );
        // Dropped without commit: the temporary folder goes, the target stays as it was.
        let dir = SampleDir::create(&target).unwrap();
        fs::write(dir.file("half.txt"), "x").unwrap();
        drop(dir);
        assert!(target.join("new.txt").exists() && !target.join("half.txt").exists());
        assert_eq!(fs::read_dir(tmp.path()).unwrap().count(), 1);
    }
}
