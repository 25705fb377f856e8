//! `truth.csv` (ARCHITECTURE.md §4), written by `fluidbed render`: the `tracks.csv` columns
//! `frame,time_s,particle,x,y,axial_mm,transverse_mm,u_m_s,v_m_s,mass` plus
//! `visible_fraction`, one row per sphere whose projected centre is in the picture, sorted by
//! frame, then particle.
//!
//! Meaning of the columns here: `frame` is the movie frame (0-based), `time_s` the
//! simulation time, `particle` the sphere id `element · 16 + sphere`, `x`, `y` the projected
//! centre (px), `axial_mm` = 1000·z and `transverse_mm` = 1000·x the true centre,
//! `u_m_s` = v_z (axial, positive with the flow) and `v_m_s` = v_x (transverse) the true
//! velocity, `mass` the visible area (px²) and `visible_fraction` the share of the bead's
//! projected area that is seen (0–1).

use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::{Path, PathBuf};

/// One row of `truth.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthRow {
    pub frame: u64,
    pub time_s: f64,
    pub particle: u64,
    /// Projected centre, column (px).
    pub x: f64,
    /// Projected centre, row (px).
    pub y: f64,
    pub axial_mm: f64,
    pub transverse_mm: f64,
    /// Axial velocity (m/s), positive with the flow.
    pub u_m_s: f64,
    /// Transverse velocity (m/s).
    pub v_m_s: f64,
    /// Visible area (px²).
    pub mass: f64,
    pub visible_fraction: f64,
}

/// An error reading or writing `truth.csv`.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct TruthError {
    pub path: PathBuf,
    pub message: String,
}

fn err(path: &Path, e: impl std::fmt::Display) -> TruthError {
    TruthError {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes `truth.csv` row by row into a temporary file next to `path`, renamed onto it by
/// [`TruthWriter::finish`] (an interrupted run leaves no partial file).
pub struct TruthWriter {
    path: PathBuf,
    writer: csv::Writer<BufWriter<tempfile::NamedTempFile>>,
}

impl TruthWriter {
    pub fn create(path: &Path) -> Result<Self, TruthError> {
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or_else(|| Path::new("."));
        let tmp = tempfile::NamedTempFile::new_in(dir).map_err(|e| err(path, e))?;
        world_readable(tmp.as_file()).map_err(|e| err(path, e))?;
        Ok(TruthWriter {
            path: path.to_path_buf(),
            writer: csv::Writer::from_writer(BufWriter::new(tmp)),
        })
    }

    /// Writes the rows of one frame, sorting them by particle.
    pub fn write_frame(&mut self, rows: &mut [TruthRow]) -> Result<(), TruthError> {
        rows.sort_by_key(|r| r.particle);
        for r in rows.iter() {
            self.writer.serialize(r).map_err(|e| err(&self.path, e))?;
        }
        Ok(())
    }

    /// Flushes and moves the file into place.
    pub fn finish(self) -> Result<(), TruthError> {
        let path = self.path;
        let buf = self
            .writer
            .into_inner()
            .map_err(|e| err(&path, e.error()))?;
        let tmp = buf.into_inner().map_err(|e| err(&path, e.error()))?;
        tmp.persist(&path).map_err(|e| err(&path, e.error))?;
        Ok(())
    }
}

/// Gives a temporary file (created 0600) the usual 0644 permissions of a result file.
pub(crate) fn world_readable(f: &File) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        f.set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    #[cfg(not(unix))]
    let _ = f;
    Ok(())
}

/// Reads a whole `truth.csv`.
pub fn read(path: &Path) -> Result<Vec<TruthRow>, TruthError> {
    let file = File::open(path).map_err(|e| err(path, e))?;
    let mut r = csv::Reader::from_reader(BufReader::new(file));
    r.deserialize()
        .map(|row| row.map_err(|e| err(path, e)))
        .collect()
}
