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

/// `RUN/checkpoint/summary.toml`: the simulated time and steps of the checkpoint beside it,
/// for readers that need no more than that (a few bytes instead of the whole state).
pub fn summary_path(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoint").join("summary.toml")
}

/// What `summary.toml` holds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Simulated time of the checkpoint (s).
    pub time_s: f64,
    /// DEM steps done since the start of the run.
    pub done_steps: u64,
}

/// Writes the checkpoint of `sim` atomically, replacing the previous one, then its summary.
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
    write_atomic(&path, &bytes)?;
    let summary = Summary {
        time_s: sim.dem.time_s,
        done_steps,
    };
    let text = toml::to_string(&summary)
        .map_err(|e| std::io::Error::other(format!("encoding the checkpoint summary: {e}")))?;
    write_atomic(&summary_path(run_dir), text.as_bytes())
}

/// Simulated time of a run's checkpoint (s): from `summary.toml` when it is there and
/// readable, else (runs checkpointed before summaries existed) by decoding the checkpoint.
/// `Ok(None)` when the run has no checkpoint.
pub fn saved_time_s(run_dir: &Path) -> Result<Option<f64>, String> {
    if !checkpoint_path(run_dir).exists() {
        return Ok(None);
    }
    let summary = std::fs::read_to_string(summary_path(run_dir))
        .ok()
        .and_then(|t| toml::from_str::<Summary>(&t).ok());
    match summary {
        Some(s) => Ok(Some(s.time_s)),
        None => Ok(load(run_dir)?.map(|ck| ck.sim.dem.time_s)),
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case_file::parse_case;

    #[test]
    fn the_summary_gives_the_checkpoint_time_and_its_absence_falls_back_to_the_state() {
        let case = parse_case(
            "[fluid]\nenabled = false\n[particles]\nshape = \"duo\"\ncount = 4\n",
            "tiny.toml",
            &[],
        )
        .unwrap();
        let mut sim = Simulation::new(&case, 1).unwrap();
        sim.advance(1234);
        let writer = WriterState {
            frame: 3,
            elements_bytes: 0,
            spheres_bytes: None,
            bed_bytes: 0,
            pvd: vec![],
            fluid_pvd: vec![],
        };
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(saved_time_s(dir.path()).unwrap(), None);
        save(dir.path(), &sim, 1234, &writer).unwrap();
        let t = sim.dem.time_s;
        assert!(t > 0.0);
        assert_eq!(saved_time_s(dir.path()).unwrap(), Some(t));
        std::fs::remove_file(summary_path(dir.path())).unwrap();
        assert_eq!(saved_time_s(dir.path()).unwrap(), Some(t));
    }
}
