//! Benchmarks against the reference codes of `shared/bench/`: the DEM against LIGGGHTS
//! ([`dem`]) and the single-phase fluid solver against OpenFOAM's pisoFoam ([`fluid`]).

pub mod dem;
pub mod fluid;

pub use dem::{BenchResult, SettleBench};
pub use fluid::{PipeFlowBench, PipeFlowResult};
