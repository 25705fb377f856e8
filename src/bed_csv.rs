//! Reading a run's bed.csv (`time_s,bed_height_m,packing_fraction,pressure_drop_pa,…`, written
//! by `simulate`): the rows as numbers, with errors naming file, line and column. A run still
//! writing has bed.csv.part, whose last line may be cut: it is then dropped.

use crate::error::CliError;
use std::path::{Path, PathBuf};

/// One row of bed.csv.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BedRow {
    pub time_s: f64,
    pub bed_height_m: f64,
    pub packing_fraction: f64,
    /// Pressure drop over the pipe less hydrostatics (Pa); NaN in a dry run's empty cell.
    pub pressure_drop_pa: f64,
    /// Mean axial force of the tube wall plus the distributor on the spheres (N), in runs
    /// that write it (`wall_force_z_n`, `distributor_force_z_n`).
    pub walls_force_z_n: Option<f64>,
}

/// bed.csv of `run`, or bed.csv.part of a run still writing (flagged `true`).
pub fn bed_csv_path(run: &Path) -> Result<(PathBuf, bool), CliError> {
    match (run.join("bed.csv"), run.join("bed.csv.part")) {
        (p, _) if p.is_file() => Ok((p, false)),
        (_, p) if p.is_file() => Ok((p, true)),
        (p, _) => Err(CliError::Input(format!(
            "{}: not found: expected a run directory written by `fluidbed simulate`",
            p.display()
        ))),
    }
}

/// The rows of the run's bed.csv (or bed.csv.part).
pub fn read_bed_csv(run: &Path) -> Result<Vec<BedRow>, CliError> {
    let (path, partial) = bed_csv_path(run)?;
    let text = std::fs::read_to_string(&path)
        .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))?;
    let mut lines = text.lines().enumerate();
    let header: Vec<&str> = lines
        .next()
        .map(|(_, h)| h.split(',').collect())
        .unwrap_or_default();
    let col = |name: &str| -> Result<usize, CliError> {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            CliError::Input(format!(
                "{}:1: no column `{name}` in the header (expected bed.csv of `fluidbed simulate`)",
                path.display()
            ))
        })
    };
    let cols = [
        col("time_s")?,
        col("bed_height_m")?,
        col("packing_fraction")?,
        col("pressure_drop_pa")?,
    ];
    let wall_cols = [
        header.iter().position(|h| *h == "wall_force_z_n"),
        header.iter().position(|h| *h == "distributor_force_z_n"),
    ];
    let last = text.lines().count().saturating_sub(1);
    let mut rows = Vec::new();
    for (i, line) in lines {
        let f: Vec<&str> = line.split(',').collect();
        // A number, or None for the cut last line of a run still writing.
        let number = |k: usize| -> Result<Option<f64>, CliError> {
            match f.get(k).map(|s| s.trim().parse::<f64>()) {
                Some(Ok(x)) => Ok(Some(x)),
                _ if partial && i == last => Ok(None),
                _ => Err(CliError::Input(format!(
                    "{}:{}: column `{}` is not a number",
                    path.display(),
                    i + 1,
                    header[k]
                ))),
            }
        };
        let mut v = [0.0; 4];
        for (slot, &k) in v.iter_mut().zip(&cols) {
            match number(k)? {
                Some(x) => *slot = x,
                None => return Ok(rows),
            }
        }
        let walls = match wall_cols {
            [Some(a), Some(b)] => match (number(a)?, number(b)?) {
                (Some(x), Some(y)) => Some(x + y),
                _ => return Ok(rows),
            },
            _ => None,
        };
        rows.push(BedRow {
            time_s: v[0],
            bed_height_m: v[1],
            packing_fraction: v[2],
            pressure_drop_pa: v[3],
            walls_force_z_n: walls,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_rows_and_names_bad_cells() {
        let dir = tempfile::tempdir().unwrap();
        let head = "time_s,bed_height_m,packing_fraction,pressure_drop_pa,bulk_packing_fraction,kinetic_energy_j\n";
        std::fs::write(
            dir.path().join("bed.csv"),
            format!("{head}0,0.5,0.06,0,0.06,0\n0.01,0.4,0.07,26.3,0.07,1e-4\n"),
        )
        .unwrap();
        let r = read_bed_csv(dir.path()).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[1].pressure_drop_pa, 26.3);
        std::fs::write(
            dir.path().join("bed.csv"),
            format!("{head}0,0.5,0.06,0,0.06,0\n0.01,x,0.07,26.3,0.07,1e-4\n"),
        )
        .unwrap();
        let e = read_bed_csv(dir.path()).unwrap_err().to_string();
        assert!(e.contains("bed.csv:3") && e.contains("bed_height_m"), "{e}");
        // A cut last line of a run still writing is dropped.
        std::fs::remove_file(dir.path().join("bed.csv")).unwrap();
        std::fs::write(
            dir.path().join("bed.csv.part"),
            format!("{head}0,0.5,0.06,0,0.06,0\n0.01,0.4"),
        )
        .unwrap();
        assert_eq!(read_bed_csv(dir.path()).unwrap().len(), 1);
    }
}
