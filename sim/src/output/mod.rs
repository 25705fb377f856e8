//! Run output (ARCHITECTURE.md §2, §4): RUN/elements.csv, spheres.csv, bed.csv,
//! particles/*.vtp, run.pvd, fluid/*.vti, fluid.pvd, case.toml (as resolved) and log.txt.
//!
//! The CSV tables are written to `NAME.part` while the run goes and renamed when it ends, so
//! a finished table is never half-written; VTK files and run.pvd are each written atomically.

pub mod atomic;
pub mod vtk;

use crate::bed::BedMeasure;
use crate::cfd::flow::Flow;
use crate::dem::walls::Wall;
use crate::dem::DemState;
use atomic::{remove_stale_temporaries, write_atomic};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use vtk::{pvd_document, vti_document, vtp_document, VtiGrid, VtpSphere};

pub const ELEMENTS_HEADER: &str =
    "frame,time_s,element,kind,x_m,y_m,z_m,qw,qx,qy,qz,vx_m_s,vy_m_s,vz_m_s,wx,wy,wz";
pub const SPHERES_HEADER: &str = "frame,time_s,element,sphere,x_m,y_m,z_m,r_m,vx_m_s,vy_m_s,vz_m_s";
pub const BED_HEADER: &str =
    "time_s,bed_height_m,packing_fraction,pressure_drop_pa,bulk_packing_fraction,kinetic_energy_j,wall_force_z_n,distributor_force_z_n";

/// Where a [`RunWriter`] stands: what a checkpoint needs to reopen the tables at the same
/// byte and go on as if never stopped.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WriterState {
    /// Next frame number.
    pub frame: u64,
    /// Bytes written to elements.csv, spheres.csv (when written) and bed.csv.
    pub elements_bytes: u64,
    pub spheres_bytes: Option<u64>,
    pub bed_bytes: u64,
    /// run.pvd entries (time, relative path).
    pub pvd: Vec<(f64, String)>,
    /// fluid.pvd entries (time, relative path).
    pub fluid_pvd: Vec<(f64, String)>,
}

/// Removes the temporaries a killed run left in its directory and its subdirectories
/// (checkpoint, particles, fluid).
pub fn remove_run_temporaries(dir: &Path) -> std::io::Result<()> {
    for d in [
        dir.to_path_buf(),
        dir.join("checkpoint"),
        dir.join("particles"),
        dir.join("fluid"),
    ] {
        remove_stale_temporaries(&d)?;
    }
    Ok(())
}

/// Writes one run directory.
pub struct RunWriter {
    dir: PathBuf,
    vtk: bool,
    elements: BufWriter<File>,
    spheres: Option<BufWriter<File>>,
    bed: BufWriter<File>,
    pvd: Vec<(f64, String)>,
    fluid_pvd: Vec<(f64, String)>,
    frame: u64,
}

impl RunWriter {
    /// Creates the tables in `dir` (which must exist) and writes `case_toml`.
    pub fn create(
        dir: &Path,
        case_toml: &str,
        vtk: bool,
        spheres_csv: bool,
    ) -> std::io::Result<Self> {
        write_atomic(&dir.join("case.toml"), case_toml.as_bytes())?;
        if vtk {
            std::fs::create_dir_all(dir.join("particles"))?;
        }
        let open = |name: &str, header: &str| -> std::io::Result<BufWriter<File>> {
            let mut w = BufWriter::new(File::create(dir.join(format!("{name}.part")))?);
            writeln!(w, "{header}")?;
            Ok(w)
        };
        Ok(RunWriter {
            dir: dir.to_path_buf(),
            vtk,
            elements: open("elements.csv", ELEMENTS_HEADER)?,
            spheres: if spheres_csv {
                Some(open("spheres.csv", SPHERES_HEADER)?)
            } else {
                None
            },
            bed: open("bed.csv", BED_HEADER)?,
            pvd: Vec::new(),
            fluid_pvd: Vec::new(),
            frame: 0,
        })
    }

    /// Reopens the tables of `dir` where `state` left them: each table (NAME.part, or NAME of
    /// a finished run, which goes back to NAME.part) is cut to the recorded length, dropping
    /// frames written after the checkpoint.
    pub fn resume(dir: &Path, state: &WriterState, vtk: bool) -> std::io::Result<Self> {
        let reopen = |name: &str, bytes: u64| -> std::io::Result<BufWriter<File>> {
            let part = dir.join(format!("{name}.part"));
            let done = dir.join(name);
            if !part.exists() && done.exists() {
                std::fs::rename(&done, &part)?;
            }
            let mut f = OpenOptions::new()
                .write(true)
                .open(&part)
                .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", part.display())))?;
            let len = f.metadata()?.len();
            if len < bytes {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!(
                        "{} has {len} bytes but the checkpoint expects at least {bytes}",
                        part.display()
                    ),
                ));
            }
            f.set_len(bytes)?;
            f.seek(SeekFrom::End(0))?;
            Ok(BufWriter::new(f))
        };
        remove_run_temporaries(dir)?;
        if vtk {
            std::fs::create_dir_all(dir.join("particles"))?;
        }
        Ok(RunWriter {
            dir: dir.to_path_buf(),
            vtk,
            elements: reopen("elements.csv", state.elements_bytes)?,
            spheres: match state.spheres_bytes {
                Some(b) => Some(reopen("spheres.csv", b)?),
                None => None,
            },
            bed: reopen("bed.csv", state.bed_bytes)?,
            pvd: state.pvd.clone(),
            fluid_pvd: state.fluid_pvd.clone(),
            frame: state.frame,
        })
    }

    /// Flushes the tables and reports where they stand.
    pub fn state(&mut self) -> std::io::Result<WriterState> {
        let bytes = |w: &mut BufWriter<File>| -> std::io::Result<u64> {
            w.flush()?;
            w.get_mut().stream_position()
        };
        Ok(WriterState {
            frame: self.frame,
            elements_bytes: bytes(&mut self.elements)?,
            spheres_bytes: match self.spheres.as_mut() {
                Some(w) => Some(bytes(w)?),
                None => None,
            },
            bed_bytes: bytes(&mut self.bed)?,
            pvd: self.pvd.clone(),
            fluid_pvd: self.fluid_pvd.clone(),
        })
    }

    /// Appends one output frame of the DEM state; `pressure_drop_pa` is empty when unknown.
    pub fn write_frame(
        &mut self,
        dem: &DemState,
        kind: &str,
        bed: &BedMeasure,
        pressure_drop_pa: Option<f64>,
    ) -> std::io::Result<()> {
        let f = self.frame;
        let t = dem.time_s;
        let b = &dem.bodies;
        for i in 0..dem.body_count() {
            let (p, q, v, w) = (b.pos[i], b.quat[i], b.vel[i], b.omega[i]);
            writeln!(
                self.elements,
                "{f},{t},{i},{kind},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                p.x, p.y, p.z, q.w, q.i, q.j, q.k, v.x, v.y, v.z, w.x, w.y, w.z
            )?;
        }
        let s = &dem.spheres;
        if let Some(out) = self.spheres.as_mut() {
            for i in 0..dem.body_count() {
                for (k, sph) in dem.body_spheres(i).enumerate() {
                    let (p, v) = (s.pos[sph], s.vel[sph]);
                    writeln!(
                        out,
                        "{f},{t},{i},{k},{},{},{},{},{},{},{}",
                        p.x, p.y, p.z, s.radius[sph], v.x, v.y, v.z
                    )?;
                }
            }
        }
        let dp = pressure_drop_pa.map(|v| v.to_string()).unwrap_or_default();
        let walls = dem.mean_wall_forces_n();
        writeln!(
            self.bed,
            "{t},{},{},{dp},{},{},{},{}",
            bed.height_m,
            bed.packing_fraction,
            bed.bulk_fraction,
            dem.kinetic_energy(),
            walls[Wall::Cylinder as usize].z,
            walls[Wall::Bottom as usize].z
        )?;
        // bed.csv.part is small: keep it current so a long run can be watched.
        self.bed.flush()?;
        if self.vtk {
            let spheres: Vec<VtpSphere> = (0..dem.sphere_count())
                .map(|k| VtpSphere {
                    pos: s.pos[k].into(),
                    radius: s.radius[k],
                    element: s.body[k],
                    vel: s.vel[k].into(),
                })
                .collect();
            let rel = format!("particles/particles_{f:06}.vtp");
            write_atomic(&self.dir.join(&rel), vtp_document(&spheres).as_bytes())?;
            self.pvd.push((t, rel));
            write_atomic(
                &self.dir.join("run.pvd"),
                pvd_document(&self.pvd).as_bytes(),
            )?;
        }
        self.frame += 1;
        Ok(())
    }

    /// Writes the fluid fields at time `t_s` as fluid/fluid_NNNNNN.vti (cell data: `fluid` 1
    /// inside the pipe, 0 outside; `void_fraction`; interstitial `velocity` (m/s) at the
    /// cell centre; dynamic `pressure` (Pa, 0 at the outlet)) and rewrites fluid.pvd.
    pub fn write_fluid(&mut self, t_s: f64, flow: &Flow, density: f64) -> std::io::Result<()> {
        let g = &flow.grid;
        let n = g.n_across;
        let total = n * n * g.nz;
        let mut fluid = vec![0.0f32; total];
        let mut eps = vec![0.0f32; total];
        let mut vel = vec![0.0f32; 3 * total];
        let mut pressure = vec![0.0f32; total];
        for (c, &[i, j, k]) in g.cells.iter().enumerate() {
            let at = (k as usize * n + j as usize) * n + i as usize;
            fluid[at] = 1.0;
            eps[at] = flow.eps[c] as f32;
            let u = flow.cell_velocity(c);
            for a in 0..3 {
                vel[3 * at + a] = u[a] as f32;
            }
            pressure[at] = (flow.p[c] * density) as f32;
        }
        let doc = vti_document(&VtiGrid {
            n: [n, n, g.nz],
            dx_m: g.dx_m,
            origin_m: [-g.radius_m, -g.radius_m, 0.0],
            cell_arrays: vec![
                ("fluid", 1, fluid),
                ("void_fraction", 1, eps),
                ("velocity", 3, vel),
                ("pressure", 1, pressure),
            ],
        });
        std::fs::create_dir_all(self.dir.join("fluid"))?;
        let rel = format!("fluid/fluid_{:06}.vti", self.fluid_pvd.len());
        write_atomic(&self.dir.join(&rel), doc.as_bytes())?;
        self.fluid_pvd.push((t_s, rel));
        write_atomic(
            &self.dir.join("fluid.pvd"),
            pvd_document(&self.fluid_pvd).as_bytes(),
        )
    }

    /// Flushes the tables and gives them their final names.
    pub fn finish(mut self) -> std::io::Result<()> {
        self.elements.flush()?;
        self.bed.flush()?;
        if let Some(s) = self.spheres.as_mut() {
            s.flush()?;
        }
        let names: &[&str] = if self.spheres.is_some() {
            &["elements.csv", "spheres.csv", "bed.csv"]
        } else {
            &["elements.csv", "bed.csv"]
        };
        for name in names {
            std::fs::rename(self.dir.join(format!("{name}.part")), self.dir.join(name))?;
        }
        Ok(())
    }
}
