//! A run's sphere snapshots: its spheres.csv, or the spheres.csv.part of a run still writing
//! (a long run is analysed while it goes on), read up to the last complete frame.

use crate::error::CliError;
use crate::progress::bar;
use fluidbed_sim::case::Case;
use fluidbed_tracking::spheres::{Snapshot, SpheresReader};
use std::path::Path;

/// Calls `each` with every snapshot of `run`'s spheres.csv in time order, or of its
/// spheres.csv.part when the run is still writing: there a malformed line ends the reading and
/// the last frame (the one being written) is dropped. Returns a note when a .part was cut so.
/// `quiet` hides the progress bar.
pub fn for_each_snapshot(
    run: &Path,
    case: &Case,
    quiet: bool,
    mut each: impl FnMut(&Snapshot),
) -> Result<Option<String>, CliError> {
    let (path, partial) = match (run.join("spheres.csv"), run.join("spheres.csv.part")) {
        (p, _) if p.is_file() => (p, false),
        (_, p) if p.is_file() => (p, true),
        (p, _) => {
            return Err(CliError::Input(format!(
                "{}: not found: expected a run directory written by `fluidbed simulate` with output.spheres_csv = true",
                p.display()
            )))
        }
    };
    let mut reader = SpheresReader::open(&path).map_err(|e| CliError::Input(e.to_string()))?;
    let t = &case.time;
    let expected =
        (t.output_interval_s > 0.0).then(|| (t.end_s / t.output_interval_s).round() as u64 + 1);
    let pb = bar(
        expected,
        "reading spheres [{bar:40}] {pos}/{len} frames ({elapsed})",
        quiet,
    );
    // A frame is handed on once the next one has begun, so the last one can be checked.
    let mut pending: Option<Snapshot> = None;
    let mut handed = 0usize;
    let mut note = None;
    loop {
        match reader.next_snapshot() {
            Ok(Some(s)) => {
                if let Some(p) = pending.replace(s) {
                    each(&p);
                    handed += 1;
                    pb.inc(1);
                }
            }
            Ok(None) => break,
            Err(e) if partial && (pending.is_some() || handed > 0) => {
                note = Some(format!("stopped at the frame being written: {e}"));
                pending = None;
                break;
            }
            Err(e) => return Err(CliError::Input(e.to_string())),
        }
    }
    if let Some(p) = pending {
        if partial && handed > 0 {
            // A frame being written may be cut anywhere, even inside a number.
            note = Some(format!(
                "dropped the last frame, at {} s: the run is still writing it",
                p.time_s
            ));
        } else {
            each(&p);
        }
    }
    pb.finish_and_clear();
    Ok(note)
}
