//! fluidbed-tracking: frames and video I/O, the camera model, the renderer, bead detection,
//! linking, velocities and the θ / bed-wave analysis (ARCHITECTURE.md §1, §6).

pub mod camera;
pub mod detect;
pub mod diagram;
pub mod fluidization;
pub mod footage;
pub mod frames;
pub mod h_lambda;
pub mod jam;
pub mod link;
pub mod montage;
pub mod movie_replay;
pub mod movie_writer;
mod order_key;
pub mod phi_field;
pub mod preview;
pub mod render;
pub mod report;
mod simd;
pub mod spheres;
pub mod template;
pub mod theta;
pub mod tracker;
pub mod tracks;
pub mod trajectories;
pub mod truth;
pub mod velocity;
pub mod wall_layer;
pub mod waves;
