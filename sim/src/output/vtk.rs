//! ParaView output: particles as VTK XML PolyData (`.vtp`, one vertex per sphere with radius,
//! element id and velocity), the fluid as VTK XML ImageData (`.vti`, one cell per grid cell)
//! and the `.pvd` collections that list them by time.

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

/// The fluid grid as written to a `.vti` file: `n` cells along x, y, z of edge `dx_m` from
/// `origin_m`, and cell arrays (name, components, values x-fastest, `n[0]·n[1]·n[2]·components`
/// long).
pub struct VtiGrid<'a> {
    pub n: [usize; 3],
    pub dx_m: f64,
    pub origin_m: [f64; 3],
    pub cell_arrays: Vec<(&'a str, usize, Vec<f32>)>,
}

/// The `.vti` document (ASCII, Float32 cell data) of a grid.
pub fn vti_document(g: &VtiGrid) -> String {
    let [nx, ny, nz] = g.n;
    let values: usize = g.cell_arrays.iter().map(|a| a.2.len()).sum();
    let mut s = String::with_capacity(400 + values * 12);
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"0.1\" byte_order=\"LittleEndian\">\n\
         <ImageData WholeExtent=\"0 {nx} 0 {ny} 0 {nz}\" Origin=\"{} {} {}\" Spacing=\"{d} {d} {d}\">\n\
         <Piece Extent=\"0 {nx} 0 {ny} 0 {nz}\">\n<CellData>",
        g.origin_m[0],
        g.origin_m[1],
        g.origin_m[2],
        d = g.dx_m
    );
    for (name, comps, data) in &g.cell_arrays {
        let _ = writeln!(
            s,
            "<DataArray type=\"Float32\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"ascii\">"
        );
        for v in data {
            let _ = write!(s, "{v} ");
        }
        s.push_str("\n</DataArray>\n");
    }
    s.push_str("</CellData>\n</Piece>\n</ImageData>\n</VTKFile>\n");
    s
}
