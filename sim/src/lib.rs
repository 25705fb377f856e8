//! fluidbed-sim: case files, the DEM of rigid bonded clumps, the fluid solver, the coupling
//! and run output. SI units everywhere.
