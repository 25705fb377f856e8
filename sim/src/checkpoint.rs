//! Checkpoints (ARCHITECTURE.md §8): the whole state of a run — the simulation, the steps
//! done and where the output tables stand — in `RUN/checkpoint/state.bin`, written atomically
//! (temporary file, then rename). A run killed at any moment resumes from the last one, and a
//! run of 2T equals a run of T resumed to 2T byte for byte (same thread count).

use crate::output::atomic::write_atomic;
use crate::output::WriterState;
use crate::run::Simulation;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// First bytes of a checkpoint file: format name and version (raised whenever the state
/// layout changes: 2 added `cfd.spread_porosity`, 3 the added mass and viscous force, 4 the
/// multigrid hierarchy of the pressure operator, 5 `cfd.fluid_sampling`).
const MAGIC: &[u8; 16] = b"fluidbed-ckpt-5\n";

/// What a checkpoint holds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    pub sim: Simulation,
    /// DEM steps done since the start of the run.
    pub done_steps: u64,
    pub writer: WriterState,
}

/// The same, borrowed, for writing without a copy of the state.
#[derive(Serialize)]
struct CheckpointRef<'a> {
    sim: &'a Simulation,
    done_steps: u64,
    writer: &'a WriterState,
}

/// `RUN/checkpoint/state.bin`.
pub fn checkpoint_path(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoint").join("state.bin")
}

/// Writes the checkpoint of `sim` atomically, replacing the previous one.
pub fn save(
    run_dir: &Path,
    sim: &Simulation,
    done_steps: u64,
    writer: &WriterState,
) -> std::io::Result<()> {
    let path = checkpoint_path(run_dir);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let body = bincode::serialize(&CheckpointRef {
        sim,
        done_steps,
        writer,
    })
    .map_err(|e| std::io::Error::other(format!("encoding the checkpoint: {e}")))?;
    let mut bytes = Vec::with_capacity(MAGIC.len() + body.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&body);
    write_atomic(&path, &bytes)
}

/// Reads the checkpoint of a run: `Ok(None)` when the run has none yet, `Err` with a
/// message naming the file when it is not a fluidbed checkpoint of this version.
pub fn load(run_dir: &Path) -> Result<Option<Checkpoint>, String> {
    let path = checkpoint_path(run_dir);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("{}: cannot read: {e}", path.display())),
    };
    let Some(body) = bytes.strip_prefix(MAGIC.as_slice()) else {
        return Err(format!(
            "{}: not a fluidbed checkpoint of this format (expected the header {:?}; a checkpoint is read only by a fluidbed of the same format)",
            path.display(),
            String::from_utf8_lossy(MAGIC).trim_end()
        ));
    };
    bincode::deserialize(body)
        .map(Some)
        .map_err(|e| format!("{}: damaged checkpoint: {e}", path.display()))
}
