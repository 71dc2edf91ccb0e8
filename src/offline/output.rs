//! No partial output pretending to be whole: a file is written as
//! `NAME.partial` and renamed to `NAME` only when complete. On failure (or
//! if the [`PartialFile`] is dropped without [`PartialFile::commit`]) the
//! `.partial` file is removed, and an existing `NAME` is left untouched.

use std::path::{Path, PathBuf};

use super::OfflineError;

/// An output file being written under a temporary name.
#[derive(Debug)]
pub struct PartialFile {
    target: PathBuf,
    partial: PathBuf,
    done: bool,
}

impl PartialFile {
    /// Prepares to write `target` (its directory must exist).
    pub fn new(target: impl AsRef<Path>) -> Result<PartialFile, OfflineError> {
        let target = target.as_ref().to_path_buf();
        let name = target.file_name().ok_or_else(|| {
            OfflineError::Input(format!("{} is not a file name", target.display()))
        })?;
        let mut partial_name = name.to_os_string();
        partial_name.push(".partial");
        let partial = target.with_file_name(partial_name);
        if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty()) {
            if !dir.is_dir() {
                return Err(OfflineError::Input(format!(
                    "cannot write {}: directory {} does not exist",
                    target.display(),
                    dir.display()
                )));
            }
        }
        Ok(PartialFile {
            target,
            partial,
            done: false,
        })
    }

    /// Where to write now.
    pub fn path(&self) -> &Path {
        &self.partial
    }

    /// The final name.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The final file name, for records that name the file (rosbag2
    /// metadata).
    pub fn target_name(&self) -> String {
        self.target
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default()
    }

    /// Renames the finished file to its final name.
    pub fn commit(mut self) -> Result<PathBuf, OfflineError> {
        std::fs::rename(&self.partial, &self.target).map_err(|source| OfflineError::Io {
            path: self.target.clone(),
            what: "cannot rename the finished .partial file",
            source,
        })?;
        self.done = true;
        Ok(self.target.clone())
    }
}

impl Drop for PartialFile {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// Creates `file` for writing text (buffered).
pub fn create_text(p: &PartialFile) -> Result<std::io::BufWriter<std::fs::File>, OfflineError> {
    let f = std::fs::File::create(p.path()).map_err(|source| OfflineError::Io {
        path: p.path().to_path_buf(),
        what: "cannot create",
        source,
    })?;
    Ok(std::io::BufWriter::new(f))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renamed_only_on_commit() {
        let dir = std::env::temp_dir().join(format!("pulsar-nav-partial-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let t = dir.join("a.csv");
        {
            let p = PartialFile::new(&t).unwrap();
            assert_eq!(p.path(), dir.join("a.csv.partial"));
            std::fs::write(p.path(), "x").unwrap();
        }
        assert!(!t.exists() && !dir.join("a.csv.partial").exists());
        let p = PartialFile::new(&t).unwrap();
        std::fs::write(p.path(), "y").unwrap();
        p.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&t).unwrap(), "y");
        assert!(PartialFile::new(dir.join("no/such/dir/x")).is_err());
        std::fs::remove_dir_all(dir).ok();
    }
}
