//! fluidbed-sim: case files, the DEM of rigid bonded clumps, the fluid–particle forces, run
//! output and the paper's data. SI units everywhere.

pub mod bed;
pub mod bench;
pub mod case;
pub mod case_check;
pub mod case_file;
pub mod cfd;
pub mod checkpoint;
pub mod coupling;
pub mod dem;
pub mod drag;
pub mod exchange_timing;
pub mod output;
pub mod paper;
pub mod run;
pub mod team;
