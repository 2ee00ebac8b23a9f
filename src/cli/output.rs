//! Writing results: standard output or a file replaced atomically, never an input.

use elumination::protocol::{json, xml, Lighting};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Document format for `--format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// The light XML (docs/protocol.md).
    Xml,
    /// The same content as JSON.
    Json,
}

#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{path}: is one of the inputs; refusing to overwrite it")]
    WouldOverwriteInput { path: PathBuf },
    #[error("{path}: cannot write: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write to standard output: {0}")]
    Stdout(std::io::Error),
}

/// True when `a` and `b` name the same existing file (or the same path).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Refuse an output path that is one of the inputs.
pub fn refuse_overwriting_inputs(out: &Path, inputs: &[&Path]) -> Result<(), OutputError> {
    if inputs.iter().any(|i| same_file(out, i)) {
        return Err(OutputError::WouldOverwriteInput {
            path: out.to_path_buf(),
        });
    }
    Ok(())
}

/// Write `bytes` to `path` through a temporary file in the same directory and a rename, so
/// an existing file is replaced only by a complete one.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let err = |source| OutputError::Write {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let tmp = dir.join(format!(".{name}.elum-{}.tmp", std::process::id()));
    let result = std::fs::File::create(&tmp)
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

/// Write text to `path`, or to standard output when `path` is `None`.
pub fn write_text(text: &str, path: Option<&Path>) -> Result<(), OutputError> {
    match path {
        Some(p) => write_atomically(p, text.as_bytes()),
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(text.as_bytes())
                .and_then(|_| out.flush())
                .map_err(OutputError::Stdout)
        }
    }
}

/// Write a light document in the chosen format.
pub fn write_lighting(
    doc: &Lighting,
    format: Format,
    path: Option<&Path>,
) -> Result<(), OutputError> {
    let text = match format {
        Format::Xml => xml::to_string(doc),
        Format::Json => json::to_string(doc),
    };
    write_text(&text, path)
}
