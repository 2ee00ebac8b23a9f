//! Standard output and output files, the same way for every subcommand.

use super::Stop;
use elumination::files;
use std::io::Write;
use std::path::Path;

/// Write `bytes` to standard output; a reader that closed it early (`| head`) stops the
/// command quietly with status 0.
pub fn stdout(bytes: &[u8]) -> Result<(), Stop> {
    let mut out = std::io::stdout().lock();
    match out.write_all(bytes).and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(Stop::PipeClosed),
        Err(e) => Err(Stop::Failed(elumination::Error::io("standard output", &e))),
    }
}

/// Write `bytes` to `path` atomically, or to standard output when `path` is `None`.
pub fn write(path: Option<&Path>, bytes: &[u8]) -> Result<(), Stop> {
    match path {
        Some(p) => Ok(files::write_atomically(p, bytes).map_err(elumination::Error::from)?),
        None => stdout(bytes),
    }
}

/// Refuse, before any work, an output path that names one of the inputs (status 2), or
/// that cannot be written: no such folder, or a folder itself (status 1).
pub fn refuse_inputs(out: Option<&Path>, inputs: &[&Path]) -> Result<(), Stop> {
    match out {
        Some(out) => {
            files::refuse_overwriting_inputs(out, inputs)
                .map_err(|e| Stop::Usage(e.to_string()))?;
            files::refuse_unwritable(out).map_err(|e| Stop::Failed(e.into()))
        }
        None => Ok(()),
    }
}
