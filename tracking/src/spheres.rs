//! Reader of a run's `spheres.csv` (ARCHITECTURE.md §4): one row per sphere per output time,
//! columns `frame,time_s,element,sphere,x_m,y_m,z_m,r_m,vx_m_s,vy_m_s,vz_m_s` (any order,
//! extra columns ignored), rows of one output time consecutive. Plain positions: nothing here
//! depends on the simulator.
//!
//! Positions between output times are interpolated per sphere by cubic Hermite
//! interpolation from the positions and velocities at the two neighbouring outputs, so the
//! interpolated velocity equals the output velocity at output times.

use crate::render::Sphere;
use std::collections::HashMap;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

/// Columns `spheres.csv` must have.
pub const COLUMNS: [&str; 11] = [
    "frame", "time_s", "element", "sphere", "x_m", "y_m", "z_m", "r_m", "vx_m_s", "vy_m_s",
    "vz_m_s",
];

/// Spheres per element the particle id leaves room for (`particle = element · 16 + sphere`).
pub const SPHERES_PER_ID: u64 = 16;

/// The stable particle id of a sphere: `element · 16 + sphere` (truth.csv's `particle`).
pub fn particle_id(element: u64, sphere: u32) -> u64 {
    element * SPHERES_PER_ID + u64::from(sphere)
}

/// An error reading `spheres.csv`; the message names the file, the line and the column.
#[derive(Debug, thiserror::Error)]
pub enum SpheresError {
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: line {line}: {message}", path.display())]
    Format {
        path: PathBuf,
        line: u64,
        message: String,
    },
}

/// One sphere at one output time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereRecord {
    pub element: u64,
    pub sphere: u32,
    /// Centre (m).
    pub position: [f64; 3],
    /// Radius (m).
    pub radius: f64,
    /// Velocity (m/s).
    pub velocity: [f64; 3],
}

impl SphereRecord {
    /// [`particle_id`] of this sphere.
    pub fn id(&self) -> u64 {
        particle_id(self.element, self.sphere)
    }
}

/// All spheres at one output time.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// The run's output frame number.
    pub frame: u64,
    /// Output time (s).
    pub time_s: f64,
    /// Spheres, in file order.
    pub spheres: Vec<SphereRecord>,
}

impl Snapshot {
    /// The spheres as the renderer takes them.
    pub fn to_spheres(&self, out: &mut Vec<Sphere>) {
        out.clear();
        out.extend(self.spheres.iter().map(|s| Sphere {
            id: s.id(),
            center: s.position,
            radius: s.radius,
            velocity: s.velocity,
        }));
    }
}

/// Frame number, time and size of one output time (from [`scan`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SnapshotInfo {
    pub frame: u64,
    pub time_s: f64,
    pub spheres: usize,
}

/// Streaming reader of the snapshots of a `spheres.csv`, checking every field.
pub struct SpheresReader {
    path: PathBuf,
    reader: csv::Reader<BufReader<File>>,
    cols: [usize; 11],
    record: csv::ByteRecord,
    /// First row of the next snapshot, already read.
    pending: Option<(u64, f64, SphereRecord, u64)>,
    last_time: Option<f64>,
    seen: HashMap<u64, u64>,
}

impl SpheresReader {
    /// Opens a `spheres.csv` and checks its header.
    pub fn open(path: &Path) -> Result<Self, SpheresError> {
        let io = |source| SpheresError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::open(path).map_err(io)?;
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .from_reader(BufReader::with_capacity(1 << 20, file));
        let header = reader.byte_headers().map_err(|e| SpheresError::Format {
            path: path.to_path_buf(),
            line: 1,
            message: format!("cannot read the header: {e}"),
        })?;
        let mut cols = [0usize; 11];
        for (slot, name) in cols.iter_mut().zip(COLUMNS) {
            *slot = header
                .iter()
                .position(|h| h == name.as_bytes())
                .ok_or_else(|| SpheresError::Format {
                    path: path.to_path_buf(),
                    line: 1,
                    message: format!(
                        "missing column `{name}`: expected the header {}",
                        COLUMNS.join(",")
                    ),
                })?;
        }
        Ok(SpheresReader {
            path: path.to_path_buf(),
            reader,
            cols,
            record: csv::ByteRecord::new(),
            pending: None,
            last_time: None,
            seen: HashMap::new(),
        })
    }

    fn error(&self, line: u64, message: String) -> SpheresError {
        SpheresError::Format {
            path: self.path.clone(),
            line,
            message,
        }
    }

    /// Reads the next row: (frame, time, sphere, line), or `None` at the end.
    fn row(&mut self) -> Result<Option<(u64, f64, SphereRecord, u64)>, SpheresError> {
        let more = self.reader.read_byte_record(&mut self.record);
        let line = self.record.position().map_or(0, |p| p.line());
        match more {
            Ok(false) => return Ok(None),
            Ok(true) => {}
            Err(e) => {
                let line = e.position().map_or(line, |p| p.line());
                return Err(self.error(line, format!("malformed CSV row: {e}")));
            }
        }
        let field = |k: usize| -> Result<&str, SpheresError> {
            let name = COLUMNS[k];
            let raw = self.record.get(self.cols[k]).ok_or_else(|| {
                self.error(line, format!("column `{name}` is missing from this row"))
            })?;
            std::str::from_utf8(raw)
                .map_err(|_| self.error(line, format!("column `{name}`: not UTF-8 text")))
        };
        let int = |k: usize, what: &str| -> Result<u64, SpheresError> {
            let s = field(k)?;
            s.parse::<u64>().map_err(|_| {
                self.error(
                    line,
                    format!("column `{}`: expected {what}, got `{s}`", COLUMNS[k]),
                )
            })
        };
        let num = |k: usize, what: &str| -> Result<f64, SpheresError> {
            let s = field(k)?;
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(self.error(
                    line,
                    format!("column `{}`: expected {what}, got `{s}`", COLUMNS[k]),
                )),
            }
        };
        let frame = int(0, "a frame number (integer ≥ 0)")?;
        let time = num(1, "a time in seconds")?;
        let element = int(2, "an element index (integer ≥ 0)")?;
        let sphere = int(3, "a sphere index 0–15")?;
        if sphere >= SPHERES_PER_ID {
            return Err(self.error(
                line,
                format!("column `sphere`: expected a sphere index 0–15, got `{sphere}`"),
            ));
        }
        let m = "a coordinate in metres";
        let position = [num(4, m)?, num(5, m)?, num(6, m)?];
        let radius = num(7, "a radius in metres (> 0)")?;
        if radius <= 0.0 {
            return Err(self.error(
                line,
                format!("column `r_m`: expected a radius in metres (> 0), got `{radius}`"),
            ));
        }
        let v = "a velocity in m/s";
        let velocity = [num(8, v)?, num(9, v)?, num(10, v)?];
        Ok(Some((
            frame,
            time,
            SphereRecord {
                element,
                sphere: sphere as u32,
                position,
                radius,
                velocity,
            },
            line,
        )))
    }

    /// The next snapshot (consecutive rows of one `frame`), or `None` at the end of the file.
    pub fn next_snapshot(&mut self) -> Result<Option<Snapshot>, SpheresError> {
        let first = match self.pending.take() {
            Some(p) => p,
            None => match self.row()? {
                Some(p) => p,
                None => return Ok(None),
            },
        };
        let (frame, time, rec, line) = first;
        if let Some(last) = self.last_time {
            if time <= last {
                return Err(self.error(
                    line,
                    format!(
                        "column `time_s`: output times must increase from one frame to the next, got {time} s after {last} s"
                    ),
                ));
            }
        }
        self.seen.clear();
        let mut snap = Snapshot {
            frame,
            time_s: time,
            spheres: Vec::new(),
        };
        let mut next = Some((frame, time, rec, line));
        while let Some((f, t, rec, line)) = next {
            if f != frame {
                self.pending = Some((f, t, rec, line));
                break;
            }
            if t != time {
                return Err(self.error(
                    line,
                    format!("column `time_s`: frame {frame} has time {time} s on its first row, got {t} s"),
                ));
            }
            if let Some(prev) = self.seen.insert(rec.id(), line) {
                return Err(self.error(
                    line,
                    format!(
                        "element {} sphere {} appears twice in frame {frame} (also line {prev})",
                        rec.element, rec.sphere
                    ),
                ));
            }
            snap.spheres.push(rec);
            next = self.row()?;
        }
        self.last_time = Some(time);
        Ok(Some(snap))
    }
}

/// Reads (and checks) a whole `spheres.csv`, keeping only each snapshot's frame, time and
/// size.
pub fn scan(path: &Path) -> Result<Vec<SnapshotInfo>, SpheresError> {
    let mut r = SpheresReader::open(path)?;
    let mut out = Vec::new();
    while let Some(s) = r.next_snapshot()? {
        out.push(SnapshotInfo {
            frame: s.frame,
            time_s: s.time_s,
            spheres: s.spheres.len(),
        });
    }
    if out.is_empty() {
        return Err(SpheresError::Format {
            path: path.to_path_buf(),
            line: 2,
            message: "no data rows: expected at least one sphere".into(),
        });
    }
    Ok(out)
}

/// Cubic Hermite interpolation of a position and its velocity between `(p0, v0)` at `s = 0`
/// and `(p1, v1)` at `s = 1`, over an interval of `h` seconds.
pub fn hermite(p0: f64, v0: f64, p1: f64, v1: f64, h: f64, s: f64) -> (f64, f64) {
    let (s2, s3) = (s * s, s * s * s);
    let p = (2.0 * s3 - 3.0 * s2 + 1.0) * p0
        + (s3 - 2.0 * s2 + s) * h * v0
        + (-2.0 * s3 + 3.0 * s2) * p1
        + (s3 - s2) * h * v1;
    let v = ((6.0 * s2 - 6.0 * s) * p0 + (-6.0 * s2 + 6.0 * s) * p1) / h
        + (3.0 * s2 - 4.0 * s + 1.0) * v0
        + (3.0 * s2 - 2.0 * s) * v1;
    (p, v)
}

/// Spheres at time `t` between two snapshots `a` (earlier) and `b`: Hermite interpolation
/// per sphere matched by id; a sphere present in only one of them moves at its velocity there.
pub fn interpolate(a: &Snapshot, b: &Snapshot, t: f64, out: &mut Vec<Sphere>) {
    out.clear();
    let h = b.time_s - a.time_s;
    let same_order = a.spheres.len() == b.spheres.len()
        && a.spheres
            .iter()
            .zip(&b.spheres)
            .all(|(x, y)| x.id() == y.id());
    let by_id: HashMap<u64, usize> = if same_order {
        HashMap::new()
    } else {
        b.spheres
            .iter()
            .enumerate()
            .map(|(i, s)| (s.id(), i))
            .collect()
    };
    let s = if h > 0.0 { (t - a.time_s) / h } else { 0.0 };
    let drift = |r: &SphereRecord, dt: f64| Sphere {
        id: r.id(),
        center: [
            r.position[0] + r.velocity[0] * dt,
            r.position[1] + r.velocity[1] * dt,
            r.position[2] + r.velocity[2] * dt,
        ],
        radius: r.radius,
        velocity: r.velocity,
    };
    for (i, ra) in a.spheres.iter().enumerate() {
        let rb = if same_order {
            Some(&b.spheres[i])
        } else {
            by_id.get(&ra.id()).map(|&j| &b.spheres[j])
        };
        let Some(rb) = rb.filter(|_| h > 0.0) else {
            out.push(drift(ra, t - a.time_s));
            continue;
        };
        let mut c = [0.0; 3];
        let mut v = [0.0; 3];
        for k in 0..3 {
            (c[k], v[k]) = hermite(
                ra.position[k],
                ra.velocity[k],
                rb.position[k],
                rb.velocity[k],
                h,
                s,
            );
        }
        out.push(Sphere {
            id: ra.id(),
            center: c,
            radius: ra.radius + s * (rb.radius - ra.radius),
            velocity: v,
        });
    }
    if !same_order {
        let in_a: std::collections::HashSet<u64> = a.spheres.iter().map(|s| s.id()).collect();
        for rb in b.spheres.iter().filter(|s| !in_a.contains(&s.id())) {
            out.push(drift(rb, t - b.time_s));
        }
    }
}

/// Walks a `spheres.csv` forward in time and gives the spheres at increasing times.
pub struct SnapshotCursor {
    reader: SpheresReader,
    a: Option<Snapshot>,
    b: Option<Snapshot>,
}

impl SnapshotCursor {
    pub fn new(reader: SpheresReader) -> Self {
        SnapshotCursor {
            reader,
            a: None,
            b: None,
        }
    }

    /// The spheres at time `t` (s); calls must come with non-decreasing `t` inside the
    /// file's output times. `None` when `t` lies outside them.
    pub fn spheres_at(&mut self, t: f64, out: &mut Vec<Sphere>) -> Result<bool, SpheresError> {
        if self.a.is_none() {
            self.a = self.reader.next_snapshot()?;
        }
        loop {
            let Some(a) = &self.a else { return Ok(false) };
            if t < a.time_s {
                return Ok(false);
            }
            if t == a.time_s {
                a.to_spheres(out);
                return Ok(true);
            }
            if self.b.is_none() {
                self.b = self.reader.next_snapshot()?;
            }
            let Some(b) = &self.b else { return Ok(false) };
            if t <= b.time_s {
                interpolate(a, b, t, out);
                return Ok(true);
            }
            self.a = self.b.take();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_reproduces_cubics_and_end_velocities() {
        // A cubic p(t) = 1 + 2t − t² + 0.5t³ on [0.2, 0.7] is reproduced exactly (1e-12).
        let p = |t: f64| 1.0 + 2.0 * t - t * t + 0.5 * t * t * t;
        let v = |t: f64| 2.0 - 2.0 * t + 1.5 * t * t;
        let (t0, t1) = (0.2, 0.7);
        for s in [0.0, 0.3, 0.5, 1.0] {
            let t = t0 + s * (t1 - t0);
            let (pi, vi) = hermite(p(t0), v(t0), p(t1), v(t1), t1 - t0, s);
            assert!((pi - p(t)).abs() < 1e-12 && (vi - v(t)).abs() < 1e-12);
        }
    }

    #[test]
    fn reader_names_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("spheres.csv");
        std::fs::write(
            &path,
            "frame,time_s,element,sphere,x_m,y_m,z_m,r_m,vx_m_s,vy_m_s,vz_m_s\n\
             0,0.0,0,0,0,0,0.01,0.0024,0,0,0\n\
             0,0.0,0,1,0,0,zz,0.0024,0,0,0\n",
        )
        .unwrap();
        let e = scan(&path).unwrap_err().to_string();
        assert!(
            e.contains("line 3") && e.contains("`z_m`") && e.contains("`zz`"),
            "{e}"
        );
        std::fs::write(&path, "frame,time_s,element,x_m\n").unwrap();
        let e = scan(&path).unwrap_err().to_string();
        assert!(
            e.contains("line 1") && e.contains("missing column `sphere`"),
            "{e}"
        );
    }
}
