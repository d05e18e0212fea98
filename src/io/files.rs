//! Reading input files whole (the one place that turns a path into bytes, with the loader's
//! errors for a missing file, a folder and any other I/O failure) and writing output files
//! atomically ([`write_atomic`]; [`temp_path`] and [`commit`] for a writer that needs a path),
//! so that an interrupted run never leaves a partial file; and the path of one shot of a
//! campaign, `campaign.toml#NAME` ([`shot_path`], [`split_shot_path`]).

use super::error::{LoadError, LoadErrorKind};
use std::path::{Path, PathBuf};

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

/// The separator between a campaign file and a shot's name in a path: `campaign.toml#NAME`.
pub const SHOT_SEPARATOR: char = '#';

/// How the shot `name` of the campaign at `campaign` is named among experiments
/// (`campaign.toml#NAME`): the path the commands print and [`super::load_manifest`] reads.
pub fn shot_path(campaign: &Path, name: &str) -> PathBuf {
    let mut s = campaign.as_os_str().to_owned();
    s.push(format!("{SHOT_SEPARATOR}{name}"));
    PathBuf::from(s)
}

/// `campaign.toml#NAME` split into the campaign file and the shot's name, when `path` is not
/// itself a file and the part before the last `#` is.
pub fn split_shot_path(path: &Path) -> Option<(PathBuf, String)> {
    if path.exists() {
        return None;
    }
    let text = path.to_str()?;
    let (file, name) = text.rsplit_once(SHOT_SEPARATOR)?;
    let file = PathBuf::from(file);
    file.is_file().then(|| (file, name.to_string()))
}

/// Where [`write_atomic`] writes before renaming: a hidden file beside `path` with the same
/// extension (a figure's backend picks its format from it), unique to this process and call.
pub fn temp_path(path: &Path) -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    let name = format!(".{stem}.partial-{}-{n}{ext}", std::process::id());
    path.with_file_name(name)
}

/// Makes the file written at `temp` (by [`temp_path`]) the file at `path`: flushes it to disk,
/// renames it over `path` and flushes the folder, so that `path` is either its old content or
/// the whole new one, never a part. The temporary file is removed on failure.
pub fn commit(temp: &Path, path: &Path) -> std::io::Result<()> {
    let done = std::fs::File::open(temp)
        .and_then(|f| f.sync_all())
        .and_then(|()| std::fs::rename(temp, path));
    if done.is_err() {
        let _ = std::fs::remove_file(temp);
    }
    done?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // Best effort: not every platform opens folders.
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, flushed, then renamed
/// (see [`commit`]). An interrupted write leaves `path` as it was.
pub fn write_atomic(path: &Path, bytes: impl AsRef<[u8]>) -> std::io::Result<()> {
    let temp = temp_path(path);
    if let Err(e) = std::fs::write(&temp, bytes) {
        let _ = std::fs::remove_file(&temp);
        return Err(e);
    }
    commit(&temp, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("granfit-files-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    /// An atomic write replaces the whole file and leaves nothing else behind; the temporary
    /// file keeps the extension and is hidden beside the target.
    #[test]
    fn writes_replace_whole_files() {
        let d = dir("replace");
        let p = d.join("out.csv");
        write_atomic(&p, "old\n").unwrap();
        write_atomic(&p, "new content\n").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new content\n");
        assert_eq!(names(&d), ["out.csv"]);
        let t = temp_path(&d.join("fig.png"));
        assert_eq!(t.parent(), Some(d.as_path()));
        let name = t.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.starts_with(".fig.partial-") && name.ends_with(".png"),
            "{name}"
        );
        assert_ne!(temp_path(&p), temp_path(&p));
    }

    /// A write that cannot finish leaves the old file as it was and no temporary file.
    #[test]
    fn a_failed_write_changes_nothing() {
        let d = dir("fail");
        let p = d.join("out.json");
        write_atomic(&p, "{}").unwrap();
        // Renaming a file over a folder fails after the temporary file was written.
        let folder = d.join("folder.json");
        std::fs::create_dir_all(folder.join("inside")).unwrap();
        assert!(write_atomic(&folder, "x").is_err());
        assert!(write_atomic(&d.join("missing/out.json"), "x").is_err());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "{}");
        assert_eq!(names(&d), ["folder.json", "out.json"]);
    }
}
