//! fluidbed-tracking: frames and video I/O, the camera model, the renderer, bead detection,
//! linking, velocities and the θ / bed analysis (ARCHITECTURE.md §1, §6).

pub mod camera;
pub mod detect;
pub mod frames;
pub mod link;
pub mod preview;
pub mod tracker;
pub mod tracks;
pub mod velocity;
