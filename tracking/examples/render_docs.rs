//! Renders the documentation pictures (docs/rendering.md) from a synthetic dense bed: 300
//! duos (600 spheres of 4.8 mm) settled in the lower part of the 25.4 mm tube.
//!
//! Run: `cargo run --release -p fluidbed-tracking --example render_docs -- docs`

use fluidbed_tracking::camera::{Camera, Polarity};
use fluidbed_tracking::render::scene::{synthetic_bed, BedSpec};
use fluidbed_tracking::render::{RenderSettings, Renderer, Sphere};
use ndarray::{s, Array2};
use std::path::Path;

fn save(img: &Array2<u8>, path: &Path) -> Result<(), String> {
    let (h, w) = img.dim();
    let data: Vec<u8> = img.iter().copied().collect();
    image::save_buffer(
        path,
        &data,
        w as u32,
        h as u32,
        image::ExtendedColorType::L8,
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    println!("wrote {} ({w}×{h} px)", path.display());
    Ok(())
}

fn frame(cam: &Camera, bed: &[Sphere]) -> Result<Array2<u8>, String> {
    let mut r = Renderer::new(cam, RenderSettings::for_camera(cam))?;
    let mut img = r.blank_frame();
    let mut views = Vec::new();
    r.render(bed, 0, &mut img, &mut views);
    Ok(img)
}

fn main() -> Result<(), String> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| "docs".into());
    let dir = Path::new(&dir);
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let bed = synthetic_bed(&BedSpec::default());
    let hs = Camera::high_speed();
    let cv = Camera::conventional();
    let bright = frame(&hs, &bed)?;
    save(&bright, &dir.join("render_high_speed.png"))?;
    save(&frame(&cv, &bed)?, &dir.join("render_conventional.png"))?;
    // Crops at full resolution: 640 px (≈ 93 mm) of the bed, front-lit and backlit.
    let crop = s![.., 200..840];
    save(&bright.slice(crop).to_owned(), &dir.join("render_crop.png"))?;
    let dark = frame(
        &Camera {
            polarity: Polarity::Dark,
            ..hs
        },
        &bed,
    )?;
    save(
        &dark.slice(crop).to_owned(),
        &dir.join("render_crop_backlit.png"),
    )?;
    Ok(())
}
