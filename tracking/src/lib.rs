//! fluidbed-tracking: frames and video I/O, the camera model, the renderer, bead detection,
//! linking, velocities and the θ / bed analysis (ARCHITECTURE.md §1, §6).

pub mod camera;
pub mod jam;
pub mod movie_writer;
pub mod render;
pub mod spheres;
pub mod theta;
pub mod truth;
