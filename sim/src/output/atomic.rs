//! Atomic file writes: a temporary file in the same directory, then a rename, so a reader
//! never sees a half-written result and an interrupted run leaves the old file intact.

use std::io::Write;
use std::path::Path;

/// Name prefix of the temporary files, so that those a killed process left are known.
pub const TMP_PREFIX: &str = ".fluidbed-tmp-";

/// Removes temporaries a killed writer left in `dir` (absent `dir`: nothing to do).
pub fn remove_stale_temporaries(dir: &Path) -> std::io::Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries {
        let e = e?;
        if e.file_name().to_string_lossy().starts_with(TMP_PREFIX) {
            std::fs::remove_file(e.path())?;
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or_else(|| Path::new("."));
    let mut tmp = tempfile::Builder::new()
        .prefix(TMP_PREFIX)
        .tempfile_in(dir)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_data()?;
    // tempfile creates 0600; results are for sharing like any other file (0644 on unix).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}
