//! Frame sources: formats, bit depths, colour, order, ranges, streaming, bad input.

mod support;

use fluidbed_tracking::frames::{self, FrameError, FrameRange};
use fluidbed_tracking::tracker::{self, Event, TrackerConfig};
use ndarray::Array2;
use std::path::Path;

fn ramp(w: usize, h: usize, k: usize) -> Array2<f32> {
    Array2::from_shape_fn((h, w), |(y, x)| ((x + 3 * y + 17 * k) % 251) as f32 / 255.0)
}

fn indices(path: &Path, range: FrameRange) -> Vec<Result<usize, FrameError>> {
    let dec = frames::open(path).expect("open");
    frames::stream(dec, range, 2)
        .map(|r| r.map(|f| f.index))
        .collect()
}

#[test]
fn directory_of_8_and_16_bit_grey_and_colour_frames() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (40, 24);
    // Natural order: frame9 before frame10; 8-bit grey, 16-bit grey, RGB, JPEG.
    let f0 = ramp(w, h, 0);
    let g8: Vec<u8> = support::to_u8(&f0);
    image::save_buffer(
        dir.path().join("frame9.png"),
        &g8,
        w as u32,
        h as u32,
        image::ExtendedColorType::L8,
    )
    .unwrap();
    let g16: Vec<u16> = f0.iter().map(|&v| (v * 65535.0).round() as u16).collect();
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w as u32, h as u32, g16)
        .unwrap()
        .save(dir.path().join("frame10.png"))
        .unwrap();
    let rgb: Vec<u8> = g8.iter().flat_map(|&v| [v, v, v]).collect();
    image::save_buffer(
        dir.path().join("frame11.tif"),
        &rgb,
        w as u32,
        h as u32,
        image::ExtendedColorType::Rgb8,
    )
    .unwrap();
    image::save_buffer(
        dir.path().join("frame12.jpg"),
        &g8,
        w as u32,
        h as u32,
        image::ExtendedColorType::L8,
    )
    .unwrap();
    std::fs::write(dir.path().join("notes.txt"), "not a frame").unwrap();
    let dec = frames::open(dir.path()).unwrap();
    assert_eq!(dec.size(), (w, h));
    assert_eq!(dec.frame_count(), Some(4));
    let got: Vec<_> = frames::stream(dec, FrameRange::all(), 1)
        .map(|r| r.unwrap())
        .collect();
    assert_eq!(
        got.iter().map(|f| f.index).collect::<Vec<_>>(),
        [0, 1, 2, 3]
    );
    for (k, f) in got.iter().enumerate() {
        let tol = if k == 3 { 0.05 } else { 1e-3 }; // JPEG is lossy
        let err = f
            .image
            .iter()
            .zip(f0.iter())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(err <= tol, "frame {k}: max error {err}");
    }
}

#[test]
fn multipage_tiff_16_bit_and_ranges() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("movie.tif");
    let (w, h) = (32, 16);
    {
        let file = std::fs::File::create(&path).unwrap();
        let mut enc = tiff::encoder::TiffEncoder::new(file).unwrap();
        for k in 0..6 {
            let data: Vec<u16> = ramp(w, h, k)
                .iter()
                .map(|&v| (v * 65535.0).round() as u16)
                .collect();
            enc.write_image::<tiff::encoder::colortype::Gray16>(w as u32, h as u32, &data)
                .unwrap();
        }
    }
    let dec = frames::open(&path).unwrap();
    assert_eq!((dec.size(), dec.frame_count()), ((w, h), Some(6)));
    let got: Vec<_> = frames::stream(dec, "2..5".parse().unwrap(), 2)
        .map(|r| r.unwrap())
        .collect();
    assert_eq!(got.iter().map(|f| f.index).collect::<Vec<_>>(), [2, 3, 4]);
    for f in &got {
        let want = ramp(w, h, f.index);
        let err = f
            .image
            .iter()
            .zip(want.iter())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(err < 1e-4, "page {}: {err}", f.index);
    }
    let idx: Vec<usize> = indices(&path, "4..".parse().unwrap())
        .into_iter()
        .map(|r| r.unwrap())
        .collect();
    assert_eq!(idx, [4, 5]);
}

#[test]
fn bad_inputs_are_input_errors() {
    let dir = tempfile::tempdir().unwrap();
    let is_input = |r: Result<Box<dyn frames::FrameDecoder>, FrameError>| match r {
        Err(e @ FrameError::Input { .. }) => e.to_string(),
        Err(e) => panic!("not an input error: {e}"),
        Ok(_) => panic!("opened"),
    };
    let missing = is_input(frames::open(&dir.path().join("nope.avi")));
    assert!(missing.contains("nope.avi"), "{missing}");
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    assert!(is_input(frames::open(&empty)).contains("no frames"));
    let mixed = dir.path().join("mixed");
    std::fs::create_dir(&mixed).unwrap();
    support::write_png_frames(&mixed, &[ramp(20, 10, 0)]);
    image::save_buffer(
        mixed.join("frame_00001.png"),
        &[0u8; 21 * 10],
        21,
        10,
        image::ExtendedColorType::L8,
    )
    .unwrap();
    assert!(is_input(frames::open(&mixed)).contains("mixed size"));
    let garbage = dir.path().join("garbage.avi");
    std::fs::write(&garbage, vec![7u8; 5000]).unwrap();
    let _ = is_input(frames::open(&garbage));
    let bad_tiff = dir.path().join("bad.tif");
    std::fs::write(&bad_tiff, b"II*\0garbage").unwrap();
    let _ = is_input(frames::open(&bad_tiff));
}

#[test]
fn corrupt_frame_in_a_sequence_is_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let frames: Vec<_> = (0..5).map(|k| ramp(20, 10, k)).collect();
    support::write_png_frames(dir.path(), &frames);
    std::fs::write(
        dir.path().join("frame_00002.png"),
        b"\x89PNG\r\n\x1a\n broken",
    )
    .unwrap();
    let got = indices(dir.path(), FrameRange::all());
    assert_eq!(got.len(), 5);
    assert!(matches!(got[2], Err(FrameError::Corrupt { index: 2, .. })));
    assert_eq!(got.iter().filter(|r| r.is_ok()).count(), 4);
}

/// The whole pipeline over a corrupt frame: a warning, and the beads' tracks run across it.
#[test]
fn tracks_continue_across_a_corrupt_frame() {
    let mut spec = support::SceneSpec::high_speed(fluidbed_tracking::camera::Polarity::Bright);
    spec.frames = 12;
    let scene = support::Scene::new(spec);
    let (frames, truth) = scene.render_all();
    let dir = tempfile::tempdir().unwrap();
    support::write_png_frames(dir.path(), &frames);
    std::fs::write(dir.path().join("frame_00005.png"), b"not a png").unwrap();
    // Beads at least half visible in frames 4 and 6 (those the tracker must follow).
    let seen = |f: usize| -> std::collections::HashSet<usize> {
        truth
            .iter()
            .filter(|b| b.frame == f && b.visible >= 0.5)
            .map(|b| b.id)
            .collect()
    };
    let both = seen(4).intersection(&seen(6)).count();
    let cfg = TrackerConfig::new(scene.camera.clone());
    let mut warnings = Vec::new();
    let out = tracker::run(frames::open(dir.path()).unwrap(), &cfg, &mut |e| {
        if let Event::Warning(w) = e {
            warnings.push(w.to_string());
        }
    })
    .unwrap();
    assert_eq!(out.skipped, [5]);
    assert_eq!(warnings.len(), 1);
    assert!(warnings[0].contains("frame_00005.png"), "{}", warnings[0]);
    let spanning = out
        .tracks
        .iter()
        .filter(|t| t.points.iter().any(|p| p.frame == 4) && t.points.iter().any(|p| p.frame == 6))
        .count();
    // 98 % of them (the tracker's recall on this scene is ≥ 0.99 per frame).
    assert!(
        spanning as f64 >= 0.98 * both as f64,
        "only {spanning} tracks span the skipped frame, of {both} beads seen in frames 4 and 6"
    );
    println!(
        "{spanning} tracks span the skipped frame; {both} beads ≥ 50 % visible in frames 4 and 6"
    );
    assert!(out.rows.iter().all(|r| r.frame != 5));
}

#[cfg(feature = "video")]
#[test]
fn mjpeg_avi_reads_and_truncated_video_is_an_input_error() {
    let dir = tempfile::tempdir().unwrap();
    let frames: Vec<_> = (0..40).map(|k| ramp(64, 32, k)).collect();
    let path = dir.path().join("movie.avi");
    support::write_mjpeg_avi(&path, &frames, 200);
    let dec = frames::open(&path).unwrap();
    assert_eq!(dec.size(), (64, 32));
    assert_eq!(dec.frame_count(), Some(40));
    let got: Vec<_> = frames::stream(dec, "5..9".parse().unwrap(), 2)
        .map(|r| r.unwrap())
        .collect();
    assert_eq!(
        got.iter().map(|f| f.index).collect::<Vec<_>>(),
        [5, 6, 7, 8]
    );
    for f in &got {
        let mean_err = f
            .image
            .iter()
            .zip(frames[f.index].iter())
            .map(|(a, b)| (a - b).abs())
            .sum::<f32>()
            / f.image.len() as f32;
        assert!(mean_err < 0.03, "frame {}: mean error {mean_err}", f.index);
    }
    // Cut the file in half: either it does not open, or decoding stops early with an error.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.avi");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let failed = match frames::open(&cut) {
        Err(e) => matches!(e, FrameError::Input { .. }),
        Ok(dec) => frames::stream(dec, FrameRange::all(), 4)
            .any(|r| matches!(r, Err(FrameError::Input { .. }))),
    };
    assert!(failed, "a truncated video must be an input error");
}
