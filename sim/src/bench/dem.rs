//! The reference DEM benchmarks of `shared/bench/liggghts/` rebuilt in fluidbed with the same
//! particles, properties, pipe, insertion region and time step: `in.settle600` (600 Al spheres
//! poured and settled) and `in.settle300duos` (300 duos). The figure of merit is the cost per
//! step in the dense, settled state.

use crate::case::Shape;
use crate::dem::clump::ClumpTemplate;
use crate::dem::insert::{insert_random, InsertRegion};
use crate::dem::step_timing::StepTimes;
use crate::dem::walls::PipeWalls;
use crate::dem::{DemParams, DemState};
use nalgebra::Vector3;
use std::time::Instant;

/// One benchmark's set-up (defaults = the LIGGGHTS inputs).
#[derive(Debug, Clone)]
pub struct SettleBench {
    /// Element shape (`in.settle600`: spheres; `in.settle300duos`: duos).
    pub shape: Shape,
    /// Number of elements.
    pub count: usize,
    /// Settling steps before the timed segment (LIGGGHTS `NSTEPS`).
    pub settle_steps: u64,
    /// Timed steps in the settled state (LIGGGHTS `NSTEPS2`).
    pub timed_steps: u64,
    /// Timed segments of `timed_steps`, one after another (default 1). The figure is the
    /// fastest: this host's speed swings 1.5× within minutes, and a segment's cost only ever
    /// rises with what else the machine does.
    pub segments: u32,
    /// Worker threads.
    pub threads: usize,
    /// Insertion seed.
    pub seed: u64,
    /// Top of the insertion cylinder (m); the LIGGGHTS box ends 0.01 m above it.
    pub insert_top_m: f64,
}

/// What a benchmark measured.
#[derive(Debug, Clone)]
pub struct BenchResult {
    /// Wall µs per step in the fastest timed (dense) segment.
    pub us_per_step: f64,
    /// Wall µs per step of every timed segment, in order.
    pub segment_us_per_step: Vec<f64>,
    /// Elements × steps per second in the fastest timed segment.
    pub element_steps_per_s: f64,
    /// Highest sphere centre after settling (m) — LIGGGHTS `c_zmax`.
    pub z_max_m: f64,
    /// Mean sphere centre height (m) — LIGGGHTS `c_zavg`.
    pub z_mean_m: f64,
    /// Pairs in the neighbour list in the dense state.
    pub pairs: usize,
    /// Wall seconds of the settling segment.
    pub settle_wall_s: f64,
    /// Wall time per phase of the step, from a further tenth of the timed steps with the
    /// phase clock on (kept out of `us_per_step`).
    pub phases: Option<StepTimes>,
}

impl SettleBench {
    /// `in.settle600` with LIGGGHTS' README step counts.
    pub fn spheres600() -> Self {
        SettleBench {
            shape: Shape::Sphere,
            count: 600,
            settle_steps: 300_000,
            timed_steps: 20_000,
            segments: 1,
            threads: 1,
            seed: 1,
            insert_top_m: 0.39,
        }
    }

    /// `in.settle300duos`.
    pub fn duos300() -> Self {
        SettleBench {
            shape: Shape::Duo,
            count: 300,
            ..Self::spheres600()
        }
    }

    /// `in.settle200trios` (fluidbed's own LIGGGHTS input in `sim/benches/liggghts/`): 200
    /// trios in a 0.58 m insertion cylinder — LIGGGHTS' insert/pack places 191 of them, so
    /// compare with `count = 191`.
    pub fn trios191() -> Self {
        SettleBench {
            shape: Shape::Trio,
            count: 191,
            settle_steps: 500_000,
            timed_steps: 1000,
            insert_top_m: 0.58,
            ..Self::spheres600()
        }
    }

    /// The DEM state right after insertion (velocity −0.5 m/s down, as `insert/pack`).
    pub fn initial_state(&self) -> DemState {
        let params = DemParams {
            walls: PipeWalls {
                radius_m: 0.0127,
                top_m: self.insert_top_m + 0.01, // the LIGGGHTS box top; no wall there
                top: false,
            },
            skin_m: 0.0006,
            threads: self.threads,
            ..DemParams::default()
        };
        let mut dem = DemState::new(params);
        let tpl = ClumpTemplate::new(self.shape, 4.8e-3, 2760.0, 0.0);
        let t = dem.add_template(tpl.clone());
        // `region ins cylinder z 0 0 0.0115 0.005 0.39` with `all_in yes`.
        let region = InsertRegion {
            pipe_radius_m: 0.0115,
            z_min_m: 0.005 + tpl.bounding_radius_m,
            z_max_m: self.insert_top_m - tpl.bounding_radius_m,
            pipe_length_m: self.insert_top_m,
        };
        let placed = insert_random(&tpl, self.count, &region, self.seed).unwrap_or_default();
        for p in placed {
            dem.add_body(
                t,
                p.pos,
                p.quat,
                Vector3::new(0.0, 0.0, -0.5),
                Vector3::zeros(),
            );
        }
        dem.refresh();
        dem
    }

    /// Settles, then times the dense segment.
    pub fn run(&self) -> BenchResult {
        let mut dem = self.initial_state();
        let t0 = Instant::now();
        dem.run_steps(self.settle_steps);
        let settle_wall_s = t0.elapsed().as_secs_f64();
        let segment_us_per_step: Vec<f64> = (0..self.segments.max(1))
            .map(|_| {
                let t1 = Instant::now();
                dem.run_steps(self.timed_steps);
                t1.elapsed().as_secs_f64() * 1e6 / self.timed_steps.max(1) as f64
            })
            .collect();
        let us_per_step = segment_us_per_step
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        // Heights and pairs are those of the last timed segment's end.
        let z = &dem.spheres.pos;
        let z_max_m = z.iter().map(|p| p.z).fold(f64::MIN, f64::max);
        let z_mean_m = z.iter().map(|p| p.z).sum::<f64>() / z.len().max(1) as f64;
        let pairs = dem.neighbors.len();
        dem.time_phases(true);
        for _ in 0..self.timed_steps.div_ceil(10) {
            dem.step();
        }
        BenchResult {
            us_per_step,
            segment_us_per_step,
            element_steps_per_s: dem.body_count() as f64 / us_per_step * 1e6,
            z_max_m,
            z_mean_m,
            pairs,
            settle_wall_s,
            phases: dem.step_times.take(),
        }
    }
}
