//! `fluidbed camera PRESET`: print a camera preset as camera.toml, to start a custom camera.

use crate::error::{CliError, CliResult};
use clap::Args;
use fluidbed_tracking::camera::Camera;

#[derive(Debug, Args)]
pub struct CameraArgs {
    /// Preset name: `high-speed` (2496×216 px, 200 Hz, ≈ 7 px/mm) or `conventional`
    /// (1910×116 px, 60 Hz, ≈ 5 px/mm).
    #[arg(default_value = "high-speed")]
    pub preset: String,
}

pub fn run(args: &CameraArgs) -> CliResult {
    let cam = Camera::preset(&args.preset).ok_or_else(|| {
        CliError::Input(format!(
            "unknown camera preset `{}`: expected `high-speed` or `conventional`",
            args.preset
        ))
    })?;
    let text = toml::to_string_pretty(&cam).map_err(|e| CliError::Failed(e.to_string()))?;
    print!("{text}");
    Ok(())
}
