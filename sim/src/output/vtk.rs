//! ParaView output: particles as VTK XML PolyData (`.vtp`, one vertex per sphere with radius,
//! element id and velocity) and the `run.pvd` collection that lists them by time.

use std::fmt::Write;

/// One sphere as written to a `.vtp` file.
#[derive(Debug, Clone, Copy)]
pub struct VtpSphere {
    pub pos: [f64; 3],
    pub radius: f64,
    pub element: u32,
    pub vel: [f64; 3],
}

/// The `.vtp` document for a set of spheres.
pub fn vtp_document(spheres: &[VtpSphere]) -> String {
    let n = spheres.len();
    let mut s = String::with_capacity(200 + n * 120);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n<PolyData>\n");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    s.push_str("<PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    s.push_str("<DataArray type=\"Float64\" Name=\"radius\" format=\"ascii\">\n");
    for p in spheres {
        let _ = write!(s, "{} ", p.radius);
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Int32\" Name=\"element\" format=\"ascii\">\n");
    for p in spheres {
        let _ = write!(s, "{} ", p.element);
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for p in spheres {
        let _ = write!(s, "{} {} {} ", p.vel[0], p.vel[1], p.vel[2]);
    }
    s.push_str("\n</DataArray>\n</PointData>\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for p in spheres {
        let _ = write!(s, "{} {} {} ", p.pos[0], p.pos[1], p.pos[2]);
    }
    s.push_str("\n</DataArray>\n</Points>\n<Verts>\n<DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n");
    for i in 0..n {
        let _ = write!(s, "{i} ");
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n");
    for i in 1..=n {
        let _ = write!(s, "{i} ");
    }
    s.push_str("\n</DataArray>\n</Verts>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    s
}

/// The `run.pvd` collection: (time in s, file path relative to the run directory).
pub fn pvd_document(entries: &[(f64, String)]) -> String {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n");
    for (t, file) in entries {
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{file}\"/>"
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}
