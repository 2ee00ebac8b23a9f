//! Files the library writes: atomically (a temporary file in the same directory, then a
//! rename), and never over one of the inputs. Shared by the command line and the servers.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A file that could not be read or written, or that may not be written: the file and a
/// human cause ("no such file or directory", "is also an input; ..."). The front door's
/// [`crate::Error::Io`] carries the same two.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}: {cause}")]
pub struct FileError {
    /// The path as given.
    pub file: String,
    /// Why, in words.
    pub cause: String,
}

impl FileError {
    /// An I/O failure on `file`.
    pub fn io(file: impl Into<String>, e: &std::io::Error) -> Self {
        FileError {
            file: file.into(),
            cause: crate::common::io_cause::io_cause(e),
        }
    }
}

type Result<T> = std::result::Result<T, FileError>;

/// `path`'s extension in lower case (`None` without one, or when it is not UTF-8): what the
/// output formats are chosen by.
pub fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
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
        return Err(FileError {
            file: out.display().to_string(),
            cause: "is also an input; refusing to overwrite it".into(),
        });
    }
    Ok(())
}

/// Refuse, before any work, an output path whose folder does not exist (or is a file), or
/// that is itself a folder: the write at the end would fail after the work was done.
pub fn refuse_unwritable(out: &Path) -> Result<()> {
    let refuse = |cause: String| {
        Err(FileError {
            file: out.display().to_string(),
            cause,
        })
    };
    if out.is_dir() {
        return refuse("is a directory".into());
    }
    match out.parent() {
        Some(d) if !d.as_os_str().is_empty() && !d.is_dir() => {
            if d.exists() {
                refuse(format!("{} is not a folder", d.display()))
            } else {
                refuse(format!("no such folder: {}", d.display()))
            }
        }
        _ => Ok(()),
    }
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Write `bytes` to `path` through a temporary file in the same directory and a rename: an
/// existing file is replaced only by a complete one, and a failed write leaves it as it was.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let err = |e: std::io::Error| FileError::io(path.display().to_string(), &e);
    if path.is_dir() {
        return Err(FileError {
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
    std::fs::read(path).map_err(|e| FileError::io(path.display().to_string(), &e))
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

/// Why a path a document names is not read ([`confine`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Confined {
    /// Resolved (`..` and symbolic links followed), it is not under the directory.
    #[error("'{0}' is outside the directory files are read from")]
    Outside(String),
    /// `C:\…`, `\\server\…` or any backslash: not a path of this system's kind.
    #[error("'{0}' is a Windows-style path (drive letter or backslash); paths use '/'")]
    Windows(String),
    /// `%2e%2e%2f…` or `file://…`: paths are read as written, never decoded.
    #[error("'{0}' is URL-encoded or a URL; paths are read as written, never decoded")]
    Encoded(String),
    /// The path holds a control character (a newline, a NUL, ...).
    #[error("'{0}' holds a control character")]
    Control(String),
    /// Under the directory, but no such file.
    #[error("'{0}' does not exist")]
    Missing(String),
}

impl Confined {
    /// Whether the path was refused (rather than merely missing).
    pub fn is_refusal(&self) -> bool {
        !matches!(self, Confined::Missing(_))
    }
}

/// The file `path` names, when it lies under `root` (a canonical directory): a relative
/// `path` is taken from `root`; `..` and symbolic links are resolved before the check, so
/// neither leads out. Windows-style paths, URL-encoded paths and URLs, and control
/// characters are refused as they are, and a path that does not exist is
/// [`Confined::Missing`] only when it would lie under `root` (an outside path is
/// [`Confined::Outside`] whether or not it exists: the answer tells nothing about files
/// outside).
pub fn confine(root: &Path, path: &str) -> std::result::Result<PathBuf, Confined> {
    let owned = || path.to_string();
    if path.chars().any(char::is_control) {
        return Err(Confined::Control(owned()));
    }
    let bytes = path.as_bytes();
    let drive = bytes.len() >= 2 && bytes[0].is_ascii_alphabetic() && bytes[1] == b':';
    if drive || path.contains('\\') {
        return Err(Confined::Windows(owned()));
    }
    let escaped = bytes
        .windows(3)
        .any(|w| w[0] == b'%' && w[1].is_ascii_hexdigit() && w[2].is_ascii_hexdigit());
    if escaped || path.contains("://") || path.starts_with("file:") {
        return Err(Confined::Encoded(owned()));
    }
    if path.is_empty() {
        return Err(Confined::Missing(owned()));
    }
    let joined = root.join(path);
    match joined.canonicalize() {
        Ok(real) if real.starts_with(root) => Ok(real),
        Ok(_) => Err(Confined::Outside(owned())),
        Err(_) => {
            // Not there (or not readable): say so only for a path that stays inside.
            let mut lexical = PathBuf::new();
            for part in joined.components() {
                match part {
                    std::path::Component::ParentDir => {
                        lexical.pop();
                    }
                    std::path::Component::CurDir => {}
                    other => lexical.push(other),
                }
            }
            if lexical.starts_with(root) {
                Err(Confined::Missing(owned()))
            } else {
                Err(Confined::Outside(owned()))
            }
        }
    }
}

#[cfg(test)]
mod confine_tests {
    use super::*;

    #[test]
    fn paths_stay_under_the_root() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().canonicalize().unwrap();
        std::fs::create_dir(root.join("sub")).unwrap();
        std::fs::write(root.join("sub/clip.mp4"), b"x").unwrap();
        let outside = tempfile::NamedTempFile::new().unwrap();
        let inside = root.join("sub/clip.mp4");
        assert_eq!(confine(&root, "sub/clip.mp4").unwrap(), inside);
        assert_eq!(confine(&root, "./sub/../sub/clip.mp4").unwrap(), inside);
        assert_eq!(confine(&root, inside.to_str().unwrap()).unwrap(), inside);
        let out = outside.path().to_str().unwrap();
        assert!(matches!(confine(&root, out), Err(Confined::Outside(_))));
        assert!(matches!(
            confine(&root, "../../../../../../etc/passwd"),
            Err(Confined::Outside(_))
        ));
        assert!(matches!(
            confine(&root, "../../../../nowhere/at/all"),
            Err(Confined::Outside(_))
        ));
        assert!(matches!(
            confine(&root, "sub/none.mp4"),
            Err(Confined::Missing(_))
        ));
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(outside.path(), root.join("link.mp4")).unwrap();
            assert!(matches!(
                confine(&root, "link.mp4"),
                Err(Confined::Outside(_))
            ));
        }
        for (p, windows) in [
            ("C:\\Windows\\win.ini", true),
            ("..\\..\\etc\\passwd", true),
            ("\\\\server\\share\\a.mp4", true),
            ("c:/x.mp4", true),
            ("%2e%2e%2fetc%2fpasswd", false),
            ("sub%2Fclip.mp4", false),
            ("file:///etc/passwd", false),
        ] {
            let e = confine(&root, p).unwrap_err();
            assert!(e.is_refusal(), "{p}");
            assert_eq!(matches!(e, Confined::Windows(_)), windows, "{p}");
        }
        assert!(matches!(confine(&root, "a\nb"), Err(Confined::Control(_))));
    }
}
