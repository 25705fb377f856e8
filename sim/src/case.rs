//! The case file (`case.toml`, ARCHITECTURE.md §4): every parameter of a run. Each section's
//! `Default` is the paper's value (Cúñez, Lima & Franklin 2021, Section III and Table 2).

use serde::{Deserialize, Serialize};

/// Shape of the rigid elements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// A single sphere.
    Sphere,
    /// Two touching spheres.
    Duo,
    /// Three touching spheres in a line.
    Trio,
    /// Three touching spheres with the bond angle `particles.bent_angle_deg`.
    TrioBent,
}

impl Shape {
    pub fn name(self) -> &'static str {
        match self {
            Shape::Sphere => "sphere",
            Shape::Duo => "duo",
            Shape::Trio => "trio",
            Shape::TrioBent => "trio_bent",
        }
    }

    /// The paper's element this shape is a variant of (its Tables' `sphere`, `duo`, `trio`):
    /// a bent trio is the paper's trio with another bond angle, which the paper does not give.
    pub fn paper_element(self) -> &'static str {
        match self {
            Shape::TrioBent => Shape::Trio.name(),
            other => other.name(),
        }
    }

    /// Spheres per element.
    pub fn spheres(self) -> usize {
        match self {
            Shape::Sphere => 1,
            Shape::Duo => 2,
            Shape::Trio | Shape::TrioBent => 3,
        }
    }
}

/// A whole case. Unknown keys are rejected by [`crate::case_file`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Case {
    /// Case name, used in tables and file names.
    pub name: String,
    pub pipe: Pipe,
    pub fluid: Fluid,
    pub particles: Particles,
    pub time: Time,
    pub cfd: Cfd,
    pub output: Output,
}

impl Default for Case {
    fn default() -> Self {
        Case {
            name: "default".into(),
            pipe: Pipe::default(),
            fluid: Fluid::default(),
            particles: Particles::default(),
            time: Time::default(),
            cfd: Cfd::default(),
            output: Output::default(),
        }
    }
}

/// The tube.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Pipe {
    /// Inner diameter D (m). Paper: 25.4 mm.
    pub diameter_m: f64,
    /// Length of the simulated pipe (m). Paper: 0.55 m.
    pub length_m: f64,
}

impl Default for Pipe {
    fn default() -> Self {
        Pipe {
            diameter_m: 0.0254,
            length_m: 0.55,
        }
    }
}

/// The liquid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Fluid {
    /// Solve the fluid and couple it (false: dry DEM).
    pub enabled: bool,
    /// Density ρ_f (kg/m³). Paper: 1000 (water).
    pub density: f64,
    /// Dynamic viscosity μ_f (Pa·s). Paper: 0.001.
    pub viscosity: f64,
    /// Cross-sectional mean velocity U (m/s). Paper: 0.137–0.192.
    pub superficial_velocity_m_s: f64,
    /// Inlet ramp from 0 to U (s), starting at `time.settle_s`. Paper: 1 s.
    pub ramp_s: f64,
    /// Added-mass coefficient C (sphere: 0.5, CFDEM's `virtualMassForce` default); 0 turns
    /// the force off.
    pub added_mass_coefficient: f64,
    /// The viscous-stress force V ∇·τ on each sphere (CFDEM `viscForce`, required by Set II).
    pub viscous_force: bool,
}

impl Default for Fluid {
    fn default() -> Self {
        Fluid {
            enabled: true,
            density: 1000.0,
            viscosity: 1.0e-3,
            superficial_velocity_m_s: 0.137,
            ramp_s: 1.0,
            added_mass_coefficient: 0.5,
            viscous_force: true,
        }
    }
}

/// The elements and their material (paper Table 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Particles {
    /// Element shape.
    pub shape: Shape,
    /// Number of elements N.
    pub count: usize,
    /// Sphere diameter d (m). Paper: 4.8 mm.
    pub sphere_diameter_m: f64,
    /// Sphere density ρ_p (kg/m³). Paper: 2760 (aluminium).
    pub density: f64,
    /// Young's modulus E (Pa), particles and walls. Paper: 71 GPa.
    pub youngs_modulus_pa: f64,
    /// Poisson ratio. Paper: 0.34.
    pub poisson: f64,
    /// Coefficient of restitution e (particle–particle and particle–wall). Paper: 0.5.
    pub restitution: f64,
    /// Particle–particle friction coefficient. Paper: 0.5.
    pub friction_pp: f64,
    /// Particle–wall friction coefficient. Paper: 0.9.
    pub friction_pw: f64,
    /// Rolling friction coefficient (LIGGGHTS `cdt` model); 0 disables it. Paper: not used.
    pub rolling_friction: f64,
    /// Bond angle of `trio_bent` elements (degrees; 180 = straight).
    pub bent_angle_deg: f64,
    /// Seed of the random insertion.
    pub seed: u64,
    /// Lowest centre height of the insertion region (m).
    pub insert_z_min_m: f64,
    /// Highest centre height of the insertion region (m); 0 means the pipe length.
    pub insert_z_max_m: f64,
}

impl Default for Particles {
    fn default() -> Self {
        Particles {
            shape: Shape::Duo,
            count: 300,
            sphere_diameter_m: 4.8e-3,
            density: 2760.0,
            youngs_modulus_pa: 71.0e9,
            poisson: 0.34,
            restitution: 0.5,
            friction_pp: 0.5,
            friction_pw: 0.9,
            rolling_friction: 0.0,
            bent_angle_deg: 120.0,
            seed: 1,
            insert_z_min_m: 0.005,
            insert_z_max_m: 0.0,
        }
    }
}

/// Time stepping and output times.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Time {
    /// DEM time step (s). Paper: 1e-6.
    pub dem_dt_s: f64,
    /// DEM steps per fluid step. Paper: 50 (fluid step 5e-5 s).
    pub coupling_interval: usize,
    /// Settling time in still liquid before the inlet ramp starts (s). Paper: until steady, ≈ 1 s.
    pub settle_s: f64,
    /// End of the run (s). Paper: 200 s of fluidization after settling.
    pub end_s: f64,
    /// Interval between outputs (s).
    pub output_interval_s: f64,
    /// Refuse a `dem_dt_s` above a tenth of the Hertz contact time (true). `false` lets a
    /// stability study run a larger step; the blow-up guard still stops a failing run.
    pub check_time_step: bool,
}

impl Time {
    /// The fluid step (s): `coupling_interval` DEM steps.
    pub fn fluid_dt_s(&self) -> f64 {
        self.dem_dt_s * self.coupling_interval as f64
    }
}

impl Default for Time {
    fn default() -> Self {
        Time {
            dem_dt_s: 1.0e-6,
            coupling_interval: 50,
            settle_s: 1.0,
            end_s: 201.0,
            output_interval_s: 0.01,
            check_time_step: true,
        }
    }
}

/// Fluid grid and solver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Cfd {
    /// Cells across the pipe diameter (Cartesian grid with the circular wall imposed; the axial
    /// cell size equals the transverse one). 13 gives 38 497 fluid cells for the 0.55 m pipe,
    /// close to the paper's 36 250-cell mesh.
    pub cells_across: usize,
    /// PISO pressure correctors. Paper: 2. Accepted and checked (≥ 1) but without effect:
    /// fluidbed's step is a projection after an explicit predictor whose only implicit term,
    /// the drag, is local to a cell, so one pressure solve already leaves ∇·(εu) = 0 to the
    /// solver tolerance and a second would change nothing (ARCHITECTURE.md §5).
    pub correctors: usize,
    /// Relative residual of the pressure solve.
    pub pressure_tolerance: f64,
    /// Floor of the void fraction (CFDEM `alphaMin`).
    pub void_fraction_min: f64,
    /// Big-particle void fraction: a sphere's volume is spread over the cells within
    /// r · spread_porosity^(1/3) of its centre. CFDEM's example: 5 (the paper does not give
    /// its value). A lone sphere reads ε ≈ 1 − 1/spread_porosity. On the paper's grid, 5
    /// keeps duo150 at 0.137 m/s packed (its top layers get half their weight in fluid force
    /// and lock the bed under them); 2 fluidizes it for 10 s before it locks (README,
    /// "Spreading and sampling").
    pub spread_porosity: f64,
    /// Where a sphere reads the fluid (ε, u_f, ∇p, Du/Dt, ν∇²u) for its forces: `spread`,
    /// the mean over the cells its volume is spread on (default); `centre`, the cell holding
    /// its centre (CFDEM's force models with `interpolation false`).
    pub fluid_sampling: FluidSampling,
}

/// The cells a sphere reads the fluid from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FluidSampling {
    /// The mean over the cells the sphere's volume is spread on (big-particle region).
    #[default]
    Spread,
    /// The cell holding the sphere's centre (CFDEM's `cellIDs` lookup, interpolation off).
    Centre,
}

impl Default for Cfd {
    fn default() -> Self {
        Cfd {
            cells_across: 13,
            correctors: 2,
            pressure_tolerance: 1.0e-6,
            void_fraction_min: 0.1,
            spread_porosity: 5.0,
            fluid_sampling: FluidSampling::Spread,
        }
    }
}

/// What a run writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Output {
    /// Write particles/*.vtp and run.pvd for ParaView.
    pub vtk: bool,
    /// Write spheres.csv (one row per sphere per output).
    pub spheres_csv: bool,
    /// Interval between checkpoints (s of simulated time); 0 disables them.
    pub checkpoint_s: f64,
    /// Interval between fluid-field files fluid/fluid_*.vti + fluid.pvd (ε, u, p per cell;
    /// s of simulated time, rounded to a multiple of `time.output_interval_s`); 0 disables
    /// them. Also needs `vtk`. Default 0.5 s (a 36 k-cell frame is ≈ 2 MB).
    pub fluid_vtk_s: f64,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            vtk: true,
            spheres_csv: true,
            checkpoint_s: 1.0,
            fluid_vtk_s: 0.5,
        }
    }
}

impl Case {
    /// Highest centre height of the insertion region (m).
    pub fn insert_z_max(&self) -> f64 {
        if self.particles.insert_z_max_m > 0.0 {
            self.particles.insert_z_max_m
        } else {
            self.pipe.length_m
        }
    }

    /// Volume of one sphere (m³).
    pub fn sphere_volume(&self) -> f64 {
        let d = self.particles.sphere_diameter_m;
        std::f64::consts::PI * d * d * d / 6.0
    }

    /// Total solid volume of all elements (m³).
    pub fn solid_volume(&self) -> f64 {
        self.sphere_volume() * (self.particles.count * self.particles.shape.spheres()) as f64
    }

    /// Pipe cross-section (m²).
    pub fn pipe_area(&self) -> f64 {
        let r = 0.5 * self.pipe.diameter_m;
        std::f64::consts::PI * r * r
    }

    /// Inlet mean velocity at time `t_s` (m/s): still liquid while settling, then a linear
    /// ramp to U over `fluid.ramp_s` (paper: 1 s).
    pub fn inlet_velocity_m_s(&self, t_s: f64) -> f64 {
        let f = &self.fluid;
        let since = t_s - self.time.settle_s;
        if since <= 0.0 {
            0.0
        } else if since >= f.ramp_s || f.ramp_s == 0.0 {
            f.superficial_velocity_m_s
        } else {
            f.superficial_velocity_m_s * since / f.ramp_s
        }
    }

    /// The bed's buoyant weight per pipe cross-section (Pa): what the fluid's pressure drop
    /// carries once the bed is fluidized and the walls hold nothing.
    pub fn buoyant_weight_pa(&self) -> f64 {
        let g = 9.81;
        self.solid_volume() * (self.particles.density - self.fluid.density) * g / self.pipe_area()
    }
}
