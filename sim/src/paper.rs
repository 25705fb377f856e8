//! The paper's tables (data/paper/*.csv, embedded at build time so the binary carries them).

use serde::Deserialize;

/// Table 1: one settled bed.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Table1Row {
    #[serde(rename = "type")]
    pub shape: String,
    pub n: usize,
    pub h_if_m: f64,
    pub phi0: f64,
    pub v_si_m_s: f64,
    pub u_if_m_s: f64,
}

/// Table 3: bed structure of one experiment or simulation.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Table3Row {
    pub source: String,
    #[serde(rename = "type")]
    pub shape: String,
    pub n: usize,
    pub u_over_uif: f64,
    pub h_over_d: f64,
    pub c_up_over_uif: f64,
    pub c_down_over_uif: f64,
    pub lambda_over_d: f64,
}

/// Table 4: a density/number variation.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Table4Row {
    pub case: String,
    #[serde(rename = "type")]
    pub shape: String,
    pub n: usize,
    pub rho_p_over_rho_f: f64,
}

/// One row of parameters.csv.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Parameter {
    pub group: String,
    pub quantity: String,
    pub value: f64,
    pub unit: String,
    #[serde(rename = "where")]
    pub source: String,
}

pub const TABLE1_CSV: &str = include_str!("../../data/paper/table1.csv");
pub const TABLE3_CSV: &str = include_str!("../../data/paper/table3.csv");
pub const TABLE4_CSV: &str = include_str!("../../data/paper/table4.csv");
pub const PARAMETERS_CSV: &str = include_str!("../../data/paper/parameters.csv");

/// Parses a paper table from CSV text; errors name the line.
pub fn parse_table<T: for<'de> Deserialize<'de>>(csv_text: &str) -> Result<Vec<T>, String> {
    let mut rdr = csv::Reader::from_reader(csv_text.as_bytes());
    rdr.deserialize()
        .enumerate()
        .map(|(i, r)| r.map_err(|e| format!("line {}: {e}", i + 2)))
        .collect()
}

pub fn table1() -> Vec<Table1Row> {
    parse_table(TABLE1_CSV).unwrap_or_default()
}

pub fn table3() -> Vec<Table3Row> {
    parse_table(TABLE3_CSV).unwrap_or_default()
}

pub fn table4() -> Vec<Table4Row> {
    parse_table(TABLE4_CSV).unwrap_or_default()
}

pub fn parameters() -> Vec<Parameter> {
    parse_table(PARAMETERS_CSV).unwrap_or_default()
}

/// Table 1 row of a bed.
pub fn table1_row(shape: &str, n: usize) -> Option<Table1Row> {
    table1().into_iter().find(|r| r.shape == shape && r.n == n)
}

/// A Section II / Table 2 parameter by group and quantity.
pub fn parameter(group: &str, quantity: &str) -> Option<f64> {
    parameters()
        .into_iter()
        .find(|p| p.group == group && p.quantity == quantity)
        .map(|p| p.value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::Case;

    #[test]
    fn tables_load_with_every_row() {
        assert_eq!(parse_table::<Table1Row>(TABLE1_CSV).unwrap().len(), 4);
        assert_eq!(parse_table::<Table3Row>(TABLE3_CSV).unwrap().len(), 24);
        assert_eq!(parse_table::<Table4Row>(TABLE4_CSV).unwrap().len(), 13);
        assert!(parse_table::<Parameter>(PARAMETERS_CSV).unwrap().len() > 30);
    }

    #[test]
    fn table1_is_self_consistent() {
        // φ0 = N n_s V_sphere / (A h_if): the paper's definition reproduces its own column
        // within the rounding of φ0 to two digits (tolerance 2 %).
        let c = Case::default();
        for r in table1() {
            let spheres = r.n * if r.shape == "duo" { 2 } else { 3 };
            let phi = spheres as f64 * c.sphere_volume() / (c.pipe_area() * r.h_if_m);
            assert!((phi / r.phi0 - 1.0).abs() < 0.02, "{r:?}: {phi}");
        }
    }

    #[test]
    fn case_defaults_are_the_paper_parameters() {
        let c = Case::default();
        let p = |g, q| parameter(g, q).unwrap();
        assert_eq!(
            c.particles.sphere_diameter_m,
            p("material", "sphere_diameter")
        );
        assert_eq!(c.particles.density, p("material", "sphere_density"));
        assert_eq!(
            c.particles.youngs_modulus_pa,
            p("material", "youngs_modulus")
        );
        assert_eq!(c.particles.poisson, p("material", "poisson_ratio"));
        assert_eq!(c.particles.restitution, p("material", "restitution"));
        assert_eq!(
            c.particles.friction_pp,
            p("material", "friction_particle_particle")
        );
        assert_eq!(
            c.particles.friction_pw,
            p("material", "friction_particle_wall")
        );
        assert_eq!(c.fluid.density, p("fluid", "density"));
        assert_eq!(c.fluid.viscosity, p("fluid", "viscosity"));
        assert_eq!(c.pipe.diameter_m, p("pipe", "diameter"));
        assert_eq!(c.pipe.length_m, p("pipe", "simulated_length"));
        assert_eq!(c.time.dem_dt_s, p("numerics", "dem_time_step"));
        assert_eq!(
            c.time.coupling_interval as f64,
            p("numerics", "coupling_interval")
        );
        assert_eq!(c.fluid.ramp_s, p("numerics", "inlet_ramp"));
        assert_eq!(c.cfd.correctors as f64, p("numerics", "piso_correctors"));
    }
}
