//! Files the library writes: atomically (a temporary file in the same directory, then a
//! rename), and never over one of the inputs. Shared by the command line and the servers.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The cause of an I/O error in words, without Rust's "(os error N)" suffix.
pub fn io_cause(e: &std::io::Error) -> String {
    use std::io::ErrorKind as K;
    match e.kind() {
        K::NotFound => "no such file or directory".to_string(),
        K::PermissionDenied => "permission denied".to_string(),
        K::IsADirectory => "is a directory".to_string(),
        K::NotADirectory => "a parent is not a directory".to_string(),
        K::AlreadyExists => "already exists".to_string(),
        K::StorageFull => "no space left on the device".to_string(),
        K::ReadOnlyFilesystem => "the file system is read-only".to_string(),
        K::InvalidData => "the file is not valid UTF-8 text".to_string(),
        K::UnexpectedEof => "the file ends too early".to_string(),
        _ => {
            let s = e.to_string();
            match s.find(" (os error") {
                Some(i) => s[..i].to_string(),
                None => s,
            }
        }
    }
}

/// `path` made absolute without requiring it to exist: its canonical form when it exists,
/// otherwise its canonical parent joined with its name.
fn resolved(path: &Path) -> Option<PathBuf> {
    if let Ok(c) = path.canonicalize() {
        return Some(c);
    }
    let parent = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.canonicalize().ok()?,
        _ => std::env::current_dir().ok()?,
    };
    Some(parent.join(path.file_name()?))
}

/// True when `a` and `b` name the same file, whether or not it exists yet (links and `..`
/// resolved).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (resolved(a), resolved(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// Refuse an output path that names one of the inputs.
pub fn refuse_overwriting_inputs(out: &Path, inputs: &[&Path]) -> Result<()> {
    if inputs.iter().any(|i| same_file(out, i)) {
        return Err(Error::Io {
            file: out.display().to_string(),
            cause: "is also an input; refusing to overwrite it".into(),
        });
    }
    Ok(())
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Write `bytes` to `path` through a temporary file in the same directory and a rename: an
/// existing file is replaced only by a complete one, and a failed write leaves it as it was.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let err = |e: std::io::Error| Error::io(path.display().to_string(), &e);
    if path.is_dir() {
        return Err(Error::Io {
            file: path.display().to_string(),
            cause: "is a directory".into(),
        });
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let tmp = dir.join(format!(
        ".{name}.elum-{}-{}.tmp",
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .and_then(|mut f| {
            f.write_all(bytes)?;
            f.sync_all()
        })
        .and_then(|_| std::fs::rename(&tmp, path));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(e));
    }
    Ok(())
}

/// Read a whole file, with a human error naming it.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path.display().to_string(), &e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("elum-files-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn atomic_write_replaces_whole_files_and_leaves_no_temporaries() {
        let d = temp_dir("atomic");
        let p = d.join("out.txt");
        write_atomically(&p, b"first, longer content").unwrap();
        write_atomically(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert_eq!(names.len(), 1, "a temporary file was left behind");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_failed_write_names_the_file_without_os_error_numbers() {
        let d = temp_dir("fail");
        let p = d.join("missing").join("x.fis");
        let e = write_atomically(&p, b"x").unwrap_err().to_string();
        assert!(e.starts_with(&p.display().to_string()), "{e}");
        assert!(e.ends_with("no such file or directory"), "{e}");
        assert!(!e.contains("os error"), "{e}");
        let e = write_atomically(&d, b"x").unwrap_err().to_string();
        assert!(e.ends_with("is a directory"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn same_file_sees_through_dot_dot_and_missing_outputs() {
        let d = temp_dir("same");
        let a = d.join("a.xml");
        std::fs::write(&a, "x").unwrap();
        let via = d.join("sub").join("..").join("a.xml");
        std::fs::create_dir_all(d.join("sub")).unwrap();
        assert!(same_file(&a, &via));
        assert!(!same_file(&a, &d.join("b.xml")));
        assert!(same_file(&d.join("new.xml"), &d.join("sub/../new.xml")));
        assert!(refuse_overwriting_inputs(&via, &[a.as_path()]).is_err());
        assert!(refuse_overwriting_inputs(&d.join("b.xml"), &[a.as_path()]).is_ok());
        let _ = std::fs::remove_dir_all(&d);
    }
}
