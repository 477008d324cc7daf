//! File output that is atomic and safe under concurrency: every file the crate writes (the
//! model files of the surrogate and the predictor) goes through [`write_atomic`].

use std::fs::{self, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Distinguishes the temporary files of one process's threads.
static NEXT_TEMPORARY: AtomicU64 = AtomicU64::new(0);

/// Writes `contents` to `path` atomically: into a new, uniquely named temporary file in the
/// target's directory (created exclusively, so two writers never share one), flushed to disk,
/// then renamed over `path`. A reader sees the old file or the complete new one, never a part;
/// of concurrent writers the last rename wins and each result is one writer's whole file. On an
/// error the temporary file is removed and `path` is left as it was.
///
/// # Errors
/// The I/O error of creating, writing or renaming the temporary file (e.g. a missing
/// directory or no permission), or `InvalidInput` for a path without a file name.
///
/// # Examples
/// ```
/// let dir = std::env::temp_dir().join(format!("safegap-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir)?;
/// let path = dir.join("model.json");
/// _core::io::write_atomic(&path, b"{}")?;
/// assert_eq!(std::fs::read(&path)?, b"{}");
/// # std::fs::remove_dir_all(&dir)?;
/// # Ok::<(), std::io::Error>(())
/// ```
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{} has no file name", path.display()),
        )
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let (tmp, mut file) = create_temporary(dir, &name.to_string_lossy())?;
    let written = file
        .write_all(contents)
        .and_then(|()| file.sync_all())
        .and_then(|()| {
            drop(file);
            fs::rename(&tmp, path)
        });
    if written.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    written
}

/// A new file `.{name}.{pid}.{n}.tmp` in `dir`, created exclusively (`create_new`), with `n`
/// counting up until a name is free.
fn create_temporary(dir: &Path, name: &str) -> io::Result<(PathBuf, fs::File)> {
    let pid = std::process::id();
    loop {
        let n = NEXT_TEMPORARY.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.{pid}.{n}.tmp"));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(file) => return Ok((tmp, file)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("safegap-io-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn concurrent_writers_to_one_path_all_succeed_and_leave_one_complete_file() {
        let dir = scratch("concurrent");
        let path = dir.join("model.json");
        // Large enough that interleaved writes into one shared temporary would be visible.
        let payloads: Vec<Vec<u8>> = (0..8u8).map(|i| vec![b'a' + i; 1 << 20]).collect();
        std::thread::scope(|s| {
            let handles: Vec<_> = payloads
                .iter()
                .map(|p| {
                    let path = &path;
                    s.spawn(move || {
                        for _ in 0..4 {
                            write_atomic(path, p)?;
                        }
                        Ok::<(), io::Error>(())
                    })
                })
                .collect();
            for h in handles {
                h.join().unwrap().unwrap();
            }
        });
        let result = fs::read(&path).unwrap();
        assert!(
            payloads.contains(&result),
            "the file is not one writer's whole payload ({} bytes)",
            result.len()
        );
        let left: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, vec![std::ffi::OsString::from("model.json")]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = scratch("failed");
        let path = dir.join("model.json");
        write_atomic(&path, b"old").unwrap();
        // Renaming a file over a directory fails after the temporary was written.
        let blocked = dir.join("blocked");
        fs::create_dir(blocked.join("")).unwrap();
        fs::write(blocked.join("inner"), b"x").unwrap();
        assert!(write_atomic(&blocked, b"new").is_err());
        assert_eq!(fs::read(&path).unwrap(), b"old");
        let mut left: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, ["blocked", "model.json"]);
        assert!(write_atomic(Path::new("/"), b"x").is_err());
        fs::remove_dir_all(&dir).unwrap();
    }
}
