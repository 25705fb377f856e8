//! The fluid solver's building blocks (ARCHITECTURE.md §5): the Cartesian grid of the pipe
//! with its circular wall, and the pressure solve. The volume-averaged Navier–Stokes
//! stepping and the coupling build on these.

pub mod flow;
pub mod grid;
pub mod pressure;
pub mod voidfraction;
