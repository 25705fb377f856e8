//! The `--out` directory rule of every subcommand (ARCHITECTURE.md §3): never write into a
//! non-empty directory unless `--force`.

use crate::error::CliError;
use std::path::Path;

/// Creates `dir` (and parents) or accepts it when empty; refuses a non-empty one without
/// `force`.
pub fn prepare_out_dir(dir: &Path, force: bool) -> Result<(), CliError> {
    check_out_dir(dir, force)?;
    std::fs::create_dir_all(dir).map_err(|e| CliError::Failed(format!("{}: {e}", dir.display())))
}

/// Accepts an absent or empty `dir`, or any directory with `force`; creates nothing.
pub fn check_out_dir(dir: &Path, force: bool) -> Result<(), CliError> {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(CliError::Input(format!(
                "{}: --out must be a directory, and this is a file",
                dir.display()
            )));
        }
        let non_empty = std::fs::read_dir(dir)
            .map_err(|e| CliError::Failed(format!("{}: {e}", dir.display())))?
            .next()
            .is_some();
        if non_empty && !force {
            return Err(CliError::Input(format!(
                "{}: output directory is not empty (use --force to overwrite)",
                dir.display()
            )));
        }
    }
    Ok(())
}
