//! Files on disk: the per-sample file formats ([`formats`]), the output folders liquidsim may
//! claim and replace ([`output_dir`]), and [`write_atomically`], the one way a single file is
//! written so that a reader never sees it half done.
//!
//! A leaf: it uses no other module of the crate, so every layer above (the pipeline, the dataset
//! generator, the evaluators) writes through it.

pub mod formats;
pub mod output_dir;

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` all or nothing: into a hidden temporary file beside it (same folder,
/// so the final rename never crosses file systems), synced to disk, then renamed over `path`. A
/// failure leaves `path` as it was and removes the temporary file. The file gets the permissions
/// a plain [`std::fs::write`] would give it (0o666 less the umask), not the temporary file's
/// owner-only default.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} names no file", path.display()),
        )
    })?;
    let prefix = format!(".{}.", name.to_string_lossy());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut file = builder.tempfile_in(folder)?;
    file.write_all(bytes)?;
    file.as_file().sync_all()?;
    file.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_is_replaced_whole_and_nothing_is_left_beside_it() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("manifest.jsonl");
        write_atomically(&path, b"one\n").unwrap();
        write_atomically(&path, b"two\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two\n");
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 1);
        // A folder in the way: the error is reported and no temporary file stays.
        let folder = tmp.path().join("taken");
        std::fs::create_dir(&folder).unwrap();
        std::fs::write(folder.join("x"), "x").unwrap();
        assert!(write_atomically(&folder, b"y").is_err());
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 2);
        assert!(write_atomically(Path::new("/"), b"y").is_err());
    }

    #[cfg(unix)]
    #[test]
    fn the_file_is_as_readable_as_a_plain_write_makes_it() {
        use std::os::unix::fs::PermissionsExt;
        let tmp = tempfile::tempdir().unwrap();
        let (atomic, plain) = (tmp.path().join("a"), tmp.path().join("b"));
        write_atomically(&atomic, b"x").unwrap();
        std::fs::write(&plain, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&atomic), mode(&plain));
    }
}
