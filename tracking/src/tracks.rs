//! `tracks.csv` (ARCHITECTURE.md §4): one row per bead per frame, sorted by frame, particle;
//! columns `frame,time_s,particle,x,y,axial_mm,transverse_mm,u_m_s,v_m_s,mass` — x, y in px of
//! the picture, axial_mm from the distributor, u the axial velocity (positive with the flow),
//! v the transverse one. trackpy-compatible: `pd.read_csv` then `tp.link`, `tp.emsd` … work.

use crate::camera::Camera;
use crate::link::Track;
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

/// Rows for `tracks` (ids in the given order), velocities by the Gaussian-derivative kernel,
/// sorted by frame, particle.
pub fn rows(tracks: &[Track], camera: &Camera, vel: &VelocityParams) -> Vec<TrackRow> {
    let mut out = Vec::with_capacity(tracks.iter().map(|t| t.points.len()).sum());
    for (id, t) in tracks.iter().enumerate() {
        let frames: Vec<usize> = t.points.iter().map(|p| p.frame).collect();
        let xs: Vec<f64> = t.points.iter().map(|p| p.x).collect();
        let ys: Vec<f64> = t.points.iter().map(|p| p.y).collect();
        let vx = derivative(&frames, &xs, vel);
        let vy = derivative(&frames, &ys, vel);
        for (k, p) in t.points.iter().enumerate() {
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

/// Reads `tracks.csv`; errors name the file and line.
pub fn read_csv(path: &Path) -> Result<Vec<TrackRow>, String> {
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    r.deserialize()
        .map(|row| row.map_err(|e| format!("{}: {e}", path.display())))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::TrackPoint;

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
                })
                .collect(),
        };
        let rows = rows(&[track], &cam, &VelocityParams::default());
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
    }
}
