//! Atomic sample folders: every file of a sample is written into a hidden temporary folder beside
//! the destination, which replaces the destination only once all files are complete. A failure
//! (full disk, unwritable folder, interrupted render) leaves no partial sample behind.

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
            .with_context(|| format!("{} has no folder name", target.display()))?
            .to_string_lossy()
            .into_owned();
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

    /// Moves the finished sample into place. An existing folder is replaced file by file (each
    /// rename is atomic); files of an earlier render that this one does not write are kept.
    pub fn commit(mut self) -> Result<PathBuf> {
        if !self.target.exists() {
            fs::rename(&self.temp, &self.target).with_context(|| {
                format!("cannot move the sample into {}", self.target.display())
            })?;
        } else {
            for entry in fs::read_dir(&self.temp)? {
                let entry = entry?;
                let dest = self.target.join(entry.file_name());
                fs::rename(entry.path(), &dest)
                    .with_context(|| format!("cannot write {}", dest.display()))?;
            }
            fs::remove_dir(&self.temp).ok();
        }
        self.committed = true;
        Ok(self.target.clone())
    }
}

impl Drop for SampleDir {
    fn drop(&mut self) {
        if !self.committed {
            fs::remove_dir_all(&self.temp).ok();
        }
    }
}
