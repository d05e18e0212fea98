//! Reading input files whole: the one place that turns a path into bytes, with the loader's
//! errors for a missing file, a folder and any other I/O failure.

use super::error::{LoadError, LoadErrorKind};
use std::path::Path;

/// Reads a whole file, mapping "not found" and other I/O errors.
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, LoadError> {
    if path.is_dir() {
        return Err(LoadError::new(
            path,
            LoadErrorKind::Io(std::io::Error::other("is a folder, not a file")),
        ));
    }
    std::fs::read(path).map_err(|e| {
        let kind = if e.kind() == std::io::ErrorKind::NotFound {
            LoadErrorKind::NotFound
        } else {
            LoadErrorKind::Io(e)
        };
        LoadError::new(path, kind)
    })
}
