//! Files that appear under their name only when complete: written to `NAME.partial`, renamed
//! to `NAME` by [`AtomicFile::commit`]. A writer dropped before it commits (an error on the
//! way, a panic) removes its `.partial`, so a failed write leaves neither a half-written file
//! nor a stray temporary, and whatever was at `NAME` before is untouched.

use super::{IoError, IoResult};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// `name.partial` beside `name`.
pub fn partial_path(final_path: &Path) -> PathBuf {
    let mut s = final_path.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

/// A file being written under its temporary name.
#[derive(Debug)]
pub struct AtomicFile {
    /// `None` once committed.
    out: Option<BufWriter<File>>,
    final_path: PathBuf,
    work_path: PathBuf,
}

impl AtomicFile {
    /// Creates `path.partial` (replacing one left over by a crash).
    pub fn create(path: impl AsRef<Path>) -> IoResult<AtomicFile> {
        let final_path = path.as_ref().to_path_buf();
        let work_path = partial_path(&final_path);
        let f = File::create(&work_path).map_err(|e| IoError::unwritable(&work_path, e))?;
        Ok(AtomicFile { out: Some(BufWriter::new(f)), final_path, work_path })
    }

    /// The name the file will have once committed.
    pub fn path(&self) -> &Path {
        &self.final_path
    }

    /// Appends bytes.
    pub fn put(&mut self, bytes: &[u8]) -> IoResult<()> {
        self.write_all(bytes).map_err(|e| self.error(e))
    }

    /// An error of writing this file (for a streaming encoder's [`std::io::Error`]).
    pub fn error(&self, reason: impl std::fmt::Display) -> IoError {
        IoError::unwritable(&self.work_path, reason)
    }

    /// Flushes, syncs and renames the file to its final name.
    pub fn commit(mut self) -> IoResult<PathBuf> {
        let out = self.out.take().ok_or_else(|| IoError::unwritable(&self.work_path, "already committed"))?;
        let f = out.into_inner().map_err(|e| IoError::unwritable(&self.work_path, e.error()))?;
        f.sync_all().map_err(|e| IoError::unwritable(&self.work_path, e))?;
        drop(f);
        std::fs::rename(&self.work_path, &self.final_path).map_err(|e| {
            let _ = std::fs::remove_file(&self.work_path);
            IoError::unwritable(&self.final_path, format!("renaming from the .partial file: {e}"))
        })?;
        Ok(self.final_path.clone())
    }
}

/// For encoders that stream into a [`Write`] (PNG, CBOR).
impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self.out.as_mut() {
            Some(out) => out.write(buf),
            None => Err(std::io::Error::other("already committed")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.as_mut().map_or(Ok(()), |out| out.flush())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.work_path);
        }
    }
}

/// Writes `bytes` to `path` through an [`AtomicFile`].
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> IoResult<()> {
    let mut f = AtomicFile::create(path)?;
    f.put(bytes)?;
    f.commit().map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dem-io-atomic-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn the_name_appears_only_at_commit() {
        let d = tmp_dir("commit");
        let p = d.join("a.txt");
        let mut f = AtomicFile::create(&p).unwrap();
        f.put(b"hello ").unwrap();
        f.write_all(b"world").unwrap();
        assert!(!p.exists() && d.join("a.txt.partial").exists());
        assert_eq!(f.commit().unwrap(), p);
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "hello world");
        assert!(!d.join("a.txt.partial").exists());
    }

    #[test]
    fn a_dropped_writer_leaves_the_old_file_and_no_partial() {
        let d = tmp_dir("drop");
        let p = d.join("b.txt");
        std::fs::write(&p, "old").unwrap();
        let mut f = AtomicFile::create(&p).unwrap();
        f.put(b"new, but never finished").unwrap();
        drop(f);
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
        assert!(!d.join("b.txt.partial").exists());
    }

    #[test]
    fn an_unwritable_place_names_the_file() {
        let d = tmp_dir("unwritable");
        let e = write_atomic(d.join("no/such/c.txt"), b"x").unwrap_err().to_string();
        assert!(e.contains("cannot write") && e.contains("c.txt.partial"), "{e}");
    }
}
