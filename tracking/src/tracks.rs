//! `tracks.csv` (ARCHITECTURE.md §4): one row per bead per frame, sorted by frame, particle;
//! columns `frame,time_s,particle,x,y,axial_mm,transverse_mm,u_m_s,v_m_s,mass` — x, y in px of
//! the picture, axial_mm from the distributor, u the axial velocity (positive with the flow),
//! v the transverse one. trackpy-compatible: `pd.read_csv` then `tp.link`, `tp.emsd` … work.

use crate::camera::Camera;
use crate::link::{Track, TrackPoint};
use crate::velocity::{derivative, VelocityParams};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One row of `tracks.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackRow {
    /// Frame index in the input (0-based).
    pub frame: usize,
    /// frame / fps (s).
    pub time_s: f64,
    /// Track id (0-based, in order of first appearance).
    pub particle: usize,
    /// Centre column (px).
    pub x: f64,
    /// Centre row (px).
    pub y: f64,
    /// Axial position from the distributor (mm).
    pub axial_mm: f64,
    /// Transverse position from the tube axis (mm).
    pub transverse_mm: f64,
    /// Axial velocity (m/s, positive with the flow).
    pub u_m_s: f64,
    /// Transverse velocity (m/s).
    pub v_m_s: f64,
    /// Detection quality: background-subtracted brightness over the disc (grey levels × px).
    pub mass: f64,
}

fn round(v: f64, decimals: i32) -> f64 {
    let s = 10f64.powi(decimals);
    (v * s).round() / s
}

/// Which rows of the tracks go into `tracks.csv`. `Default`: every row.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RowSelection {
    /// Rows of beads seen on less than this share of their disc are left out (0–1; default
    /// 0: all). Tracks are still linked, and velocities taken, with every detection.
    pub min_visible: f64,
    /// Tracks with fewer rows than this left after `min_visible` are left out whole (frames;
    /// default 0: all) — trackpy's `filter_stubs` on the beads seen: a bead in contact with
    /// the wall stays in view, one seen through a gap of the wall layer only briefly.
    pub min_seen_frames: usize,
}

impl RowSelection {
    /// Whether the row of `p` is kept by `min_visible`.
    fn shows(&self, p: &TrackPoint) -> bool {
        p.visible >= self.min_visible
    }
}

/// Rows for `tracks` (ids in the given order), velocities by the Gaussian-derivative kernel
/// over each whole track, sorted by frame, particle; only the rows `select` keeps.
pub fn rows(
    tracks: &[Track],
    camera: &Camera,
    vel: &VelocityParams,
    select: RowSelection,
) -> Vec<TrackRow> {
    let mut out = Vec::with_capacity(tracks.iter().map(|t| t.points.len()).sum());
    for (id, t) in tracks.iter().enumerate() {
        if t.points.iter().filter(|p| select.shows(p)).count() < select.min_seen_frames {
            continue;
        }
        let frames: Vec<usize> = t.points.iter().map(|p| p.frame).collect();
        let xs: Vec<f64> = t.points.iter().map(|p| p.x).collect();
        let ys: Vec<f64> = t.points.iter().map(|p| p.y).collect();
        let vx = derivative(&frames, &xs, vel);
        let vy = derivative(&frames, &ys, vel);
        for (k, p) in t.points.iter().enumerate() {
            if !select.shows(p) {
                continue;
            }
            let (a, tr) = camera.image_to_tube(p.x, p.y);
            let (u, v) = camera.velocity_to_tube(vx[k], vy[k]);
            out.push(TrackRow {
                frame: p.frame,
                time_s: round(p.frame as f64 / camera.fps, 9),
                particle: id,
                x: round(p.x, 3),
                y: round(p.y, 3),
                axial_mm: round(a, 4),
                transverse_mm: round(tr, 4),
                u_m_s: round(u, 6),
                v_m_s: round(v, 6),
                mass: round(p.mass, 1),
            });
        }
    }
    out.sort_by_key(|r| (r.frame, r.particle));
    out
}

/// Writes `tracks.csv` atomically (a temporary file in the same directory, then rename).
pub fn write_csv(path: &Path, rows: &[TrackRow]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let tmp = tempfile::NamedTempFile::new_in(dir)?;
    {
        let mut w = csv::Writer::from_writer(std::io::BufWriter::new(tmp.as_file()));
        for r in rows {
            w.serialize(r).map_err(std::io::Error::other)?;
        }
        w.flush()?;
    }
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// The columns of tracks.csv, in order.
pub const COLUMNS: [&str; 10] = [
    "frame",
    "time_s",
    "particle",
    "x",
    "y",
    "axial_mm",
    "transverse_mm",
    "u_m_s",
    "v_m_s",
    "mass",
];

/// Reads `tracks.csv` (extra columns are ignored, column order is free). Errors name the
/// file, the line and the column: a missing column, a cell that is not a number, frames out
/// of order.
pub fn read_csv(path: &Path) -> Result<Vec<TrackRow>, String> {
    let file = path.display();
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("{file}: {e}"))?;
    let header = r
        .headers()
        .map_err(|e| format!("{file}: line 1: {e}"))?
        .clone();
    let mut idx = [0usize; 10];
    for (k, name) in COLUMNS.iter().enumerate() {
        idx[k] = header
            .iter()
            .position(|h| h.trim() == *name)
            .ok_or_else(|| {
                format!(
                    "{file}: line 1: missing column `{name}` (expected {})",
                    COLUMNS.join(",")
                )
            })?;
    }
    let mut out = Vec::new();
    let mut last_frame = 0usize;
    for (i, rec) in r.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| format!("{file}: line {line}: {e}"))?;
        let num = |k: usize| -> Result<f64, String> {
            let cell = rec.get(idx[k]).unwrap_or("").trim();
            cell.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    format!(
                        "{file}: line {line}, column `{}`: expected a number, got `{cell}`",
                        COLUMNS[k]
                    )
                })
        };
        let int = |k: usize| -> Result<usize, String> {
            let v = num(k)?;
            if v >= 0.0 && v.fract() == 0.0 {
                Ok(v as usize)
            } else {
                Err(format!(
                    "{file}: line {line}, column `{}`: expected a whole number ≥ 0, got {v}",
                    COLUMNS[k]
                ))
            }
        };
        let row = TrackRow {
            frame: int(0)?,
            time_s: num(1)?,
            particle: int(2)?,
            x: num(3)?,
            y: num(4)?,
            axial_mm: num(5)?,
            transverse_mm: num(6)?,
            u_m_s: num(7)?,
            v_m_s: num(8)?,
            mass: num(9)?,
        };
        if row.frame < last_frame {
            return Err(format!(
                "{file}: line {line}, column `frame`: rows must be sorted by frame ({} after {last_frame})",
                row.frame
            ));
        }
        last_frame = row.frame;
        out.push(row);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_through_csv_with_the_contract_header() {
        let cam = Camera::high_speed();
        let track = Track {
            points: (0..5)
                .map(|f| TrackPoint {
                    frame: f,
                    x: 100.0 + 2.0 * f as f64,
                    y: 50.0,
                    mass: 1000.0,
                    visible: if f == 2 { 0.5 } else { 1.0 },
                })
                .collect(),
        };
        let rows = rows(
            std::slice::from_ref(&track),
            &cam,
            &VelocityParams::default(),
            RowSelection::default(),
        );
        // 2 px/frame along +x (inlet left) = 2 / px_per_mm mm × 200 Hz.
        let u = 2.0 / cam.px_per_mm * 1e-3 * cam.fps;
        assert!(rows
            .iter()
            .all(|r| (r.u_m_s - u).abs() < 1e-6 && r.v_m_s.abs() < 1e-9));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("tracks.csv");
        write_csv(&p, &rows).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.starts_with("frame,time_s,particle,x,y,axial_mm,transverse_mm,u_m_s,v_m_s,mass\n")
        );
        assert_eq!(read_csv(&p).unwrap(), rows);
        // With min_visible the half-hidden point is left out and the others keep the
        // velocity of the whole track.
        let mut select = RowSelection {
            min_visible: 0.9,
            min_seen_frames: 4,
        };
        let seen = super::rows(
            std::slice::from_ref(&track),
            &cam,
            &VelocityParams::default(),
            select,
        );
        assert_eq!(seen.len(), 4);
        assert!(seen
            .iter()
            .all(|r| r.frame != 2 && (r.u_m_s - u).abs() < 1e-6));
        // A track seen on fewer frames than min_seen_frames is left out whole.
        select.min_seen_frames = 5;
        assert!(super::rows(&[track], &cam, &VelocityParams::default(), select).is_empty());
    }

    #[test]
    fn bad_tables_name_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        let head = "frame,time_s,particle,x,y,axial_mm,transverse_mm,u_m_s,v_m_s,mass\n";
        let cases = [
            (
                "frame,time_s,particle,x,y\n0,0,0,1,1\n".to_string(),
                "line 1: missing column `axial_mm`",
            ),
            (
                format!("{head}0,0,0,1,1,2,3,abc,0,9\n"),
                "line 2, column `u_m_s`: expected a number, got `abc`",
            ),
            (
                format!("{head}1,0,0,1,1,2,3,0,0,9\n0,0,0,1,1,2,3,0,0,9\n"),
                "line 3, column `frame`: rows must be sorted",
            ),
            (
                format!("{head}0.5,0,0,1,1,2,3,0,0,9\n"),
                "line 2, column `frame`: expected a whole number",
            ),
        ];
        for (text, words) in cases {
            std::fs::write(&p, text).unwrap();
            let e = read_csv(&p).unwrap_err();
            assert!(e.contains(words), "{e}");
        }
    }
}
