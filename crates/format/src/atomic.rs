//! Atomic file output: write to a temporary file beside the target, then rename over it, so a crash
//! or a kill never leaves a half-written output and the previous output survives until the new one
//! is complete.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// A file being written; it appears at its final path only on [`AtomicFile::commit`]. Dropped without
/// commit, the temporary file is removed.
pub struct AtomicFile {
    target: PathBuf,
    /// `None` when writing straight into a target that is not a regular file (see `create`).
    temp: Option<PathBuf>,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Start writing `target` (its folder must exist).
    ///
    /// A target that exists and is not a regular file (`/dev/null`, a named pipe, a terminal) is
    /// written directly: renaming a temporary file over it would replace the device or pipe with a
    /// plain file (as root, `-o /dev/null` would destroy `/dev/null`), and such a target holds no
    /// previous output to protect. A symbolic link is followed, so the file it points to is
    /// replaced and the link survives.
    pub fn create(target: &Path) -> io::Result<Self> {
        let target = resolve_links(target)?;
        if let Ok(meta) = fs::metadata(&target) {
            if !meta.is_file() && !meta.is_dir() {
                let file = fs::OpenOptions::new().write(true).open(&target)?;
                return Ok(AtomicFile {
                    target,
                    temp: None,
                    writer: Some(BufWriter::new(file)),
                });
            }
        }
        let name = target.file_name().ok_or_else(|| {
            io::Error::new(io::ErrorKind::InvalidInput, "output path has no file name")
        })?;
        let mut temp_name = std::ffi::OsString::from(".");
        temp_name.push(name);
        temp_name.push(format!(".partial-{}", std::process::id()));
        let temp = target.with_file_name(temp_name);
        let file = File::create(&temp)?;
        Ok(AtomicFile {
            target,
            temp: Some(temp),
            writer: Some(BufWriter::new(file)),
        })
    }
    /// The temporary path being written (readable while writing: a killed writer leaves it
    /// behind); the target itself when it is not a regular file.
    pub fn temp_path(&self) -> &Path {
        self.temp.as_deref().unwrap_or(&self.target)
    }
    /// Flush, sync and rename into place.
    pub fn commit(mut self) -> io::Result<()> {
        let w = self.writer.take().expect("writer present until commit");
        let file = w.into_inner().map_err(|e| e.into_error())?;
        let Some(temp) = self.temp.take() else {
            // A device or pipe: nothing to rename, and fsync is meaningless (EINVAL on some).
            return Ok(());
        };
        file.sync_all()?;
        drop(file);
        fs::rename(&temp, &self.target)
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer
            .as_mut()
            .expect("writer present until commit")
            .write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.writer
            .as_mut()
            .expect("writer present until commit")
            .flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.take().is_some() {
            if let Some(temp) = &self.temp {
                let _ = fs::remove_file(temp);
            }
        }
    }
}

/// Follow symbolic links (a bounded number of hops, so a link loop is an error, not a hang) to the
/// path that will be written.
fn resolve_links(target: &Path) -> io::Result<PathBuf> {
    let mut path = target.to_path_buf();
    for _ in 0..40 {
        match fs::symlink_metadata(&path) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = fs::read_link(&path)?;
                path = match path.parent() {
                    Some(dir) => dir.join(link),
                    None => link,
                };
            }
            _ => return Ok(path),
        }
    }
    Err(io::Error::new(
        io::ErrorKind::InvalidInput,
        "too many levels of symbolic links",
    ))
}

/// Write a whole file atomically with `fill`.
pub fn write_atomic<F>(target: &Path, fill: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let mut f = AtomicFile::create(target)?;
    fill(&mut f)?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_content_survives_until_commit() {
        let dir = std::env::temp_dir().join(format!("articulate-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("out.bin");
        fs::write(&p, b"old").unwrap();
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.write_all(b"new but abandoned").unwrap();
            assert_eq!(fs::read(&p).unwrap(), b"old");
        }
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert_eq!(
            fs::read_dir(&dir).unwrap().count(),
            1,
            "temp file left behind"
        );
        write_atomic(&p, |w| w.write_all(b"new")).unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"new");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn links_are_followed_and_devices_written_in_place() {
        let dir =
            std::env::temp_dir().join(format!("articulate-atomic-dev-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let real = dir.join("real.bin");
        let link = dir.join("link.bin");
        fs::write(&real, b"old").unwrap();
        std::os::unix::fs::symlink("real.bin", &link).unwrap();
        write_atomic(&link, |w| w.write_all(b"new")).unwrap();
        assert!(fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(fs::read(&real).unwrap(), b"new");
        // /dev/null stays a device (renaming over it would replace it with a plain file).
        write_atomic(Path::new("/dev/null"), |w| w.write_all(b"discarded")).unwrap();
        assert!(!fs::metadata("/dev/null").unwrap().is_file());
        fs::remove_dir_all(&dir).unwrap();
    }
}
