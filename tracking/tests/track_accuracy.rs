//! Accuracy of detection, linking and velocities against synthetic ground truth (the
//! generator in `support/`: dense bed of touching shaded beads with a moving front, a second
//! layer partly hidden behind the first, specular highlights, noise, 8-bit frames).
//!
//! Scoring (support::score): a detection matches the nearest truth bead within 0.3 d; recall,
//! RMS and links count beads at least half visible; a detection matching no bead (whatever its
//! visibility) is a false positive. "Occluded" = beads 50–95 % visible.

mod support;

use fluidbed_tracking::camera::Polarity;
use fluidbed_tracking::tracker::{run_in_memory, TrackerConfig};
use support::{obs_of_rows, score, Bead, Scene, SceneSpec, Score, MAX_RMS_PX};

/// Acceptance recall (issue 6; the other thresholds are `support`'s).
const MIN_RECALL: f64 = 0.99;

fn track_scene(spec: SceneSpec) -> (Score, Polarity) {
    let scene = Scene::new(spec);
    let (frames, truth) = scene.render_all();
    let cfg = TrackerConfig::new(scene.camera.clone()); // polarity: auto
    let out = run_in_memory(frames.iter().enumerate(), &cfg).expect("frames");
    let d = scene.diameter_px();
    let s = score(&truth, &obs_of_rows(&out.rows), &scene.camera, 0.3 * d, 0.5);
    (s, out.model.polarity)
}

fn check_high_speed(polarity: Polarity) {
    let spec = SceneSpec::high_speed(polarity);
    let (s, found) = track_scene(spec);
    println!("high-speed {polarity:?}, {} frames: {s}", spec.frames);
    assert_eq!(found, polarity, "polarity auto-detection");
    s.assert_meets(MIN_RECALL);
    // Partly hidden beads are in the figures above; on their own they must be located as
    // well, and nearly all found (documented in docs/tracking.md).
    let (n_occ, occ_recall, occ_rms) = s.occluded;
    assert!(
        n_occ > 100,
        "scene has too few partly hidden beads: {n_occ}"
    );
    assert!(occ_rms <= MAX_RMS_PX, "occluded RMS {occ_rms} px");
    assert!(occ_recall >= 0.9, "occluded recall {occ_recall}");
    assert!(s.link_recall >= 0.97, "link recall {}", s.link_recall);
    // Velocities: reported; bounded at a fifth of the RMS bead speed.
    assert!(
        s.vel_rms <= 0.2 * s.speed_rms,
        "velocity RMS error {} m/s",
        s.vel_rms
    );
}

#[test]
fn high_speed_bright_beads_dense_bed() {
    check_high_speed(Polarity::Bright);
}

#[test]
fn high_speed_dark_beads_dense_bed() {
    check_high_speed(Polarity::Dark);
}

#[test]
fn conventional_camera_figures() {
    for polarity in [Polarity::Bright, Polarity::Dark] {
        let spec = SceneSpec::conventional(polarity);
        let (s, found) = track_scene(spec);
        println!("conventional {polarity:?} (≈ 22 px beads, 60 Hz): {s}");
        assert_eq!(found, polarity);
        // Reported figures; the floor only guards against regressions.
        assert!(s.recall >= 0.95 && s.precision >= 0.99, "{s}");
        assert!(s.rms_px <= 0.5 && s.link_accuracy >= 0.99, "{s}");
    }
}

/// An isolated bead at many sub-pixel offsets: no bias toward the highlight (up-left of
/// centre) nor pixel locking.
#[test]
fn isolated_bead_has_no_subpixel_bias() {
    use fluidbed_tracking::detect::{detect, BeadModel};
    for polarity in [Polarity::Bright, Polarity::Dark] {
        let mut scene = Scene::new(SceneSpec::high_speed(polarity));
        scene.noise = 0.0;
        let (mut sx, mut sy, mut worst, mut n) = (0.0, 0.0, 0.0f64, 0.0);
        for k in 0..16 {
            let (fx, fy) = (f64::from(k % 4) * 0.25, f64::from(k / 4) * 0.25);
            scene.beads = vec![Bead {
                x0: 300.0 + fx,
                y0: 100.0 + fy,
                depth: 0.0,
                wobble: [(0.0, 0.0, 0.0); 2],
                drift: (0.0, 0.0),
                in_bed: false,
            }];
            let (img, truth) = scene.render(0);
            let cfg = TrackerConfig::new(scene.camera.clone());
            let model = BeadModel::estimate(&[&img], Some(polarity), true, &cfg.detect).unwrap();
            let d = detect(&img, &model, &cfg.detect);
            assert_eq!(d.len(), 1, "{polarity:?} offset ({fx}, {fy}): {d:?}");
            let (ex, ey) = (d[0].x - truth[0].x, d[0].y - truth[0].y);
            sx += ex;
            sy += ey;
            worst = worst.max(ex.hypot(ey));
            n += 1.0;
        }
        println!(
            "{polarity:?} isolated bead: bias ({:+.3}, {:+.3}) px, worst {worst:.3} px",
            sx / n,
            sy / n
        );
        assert!((sx / n).hypot(sy / n) <= 0.1 && worst <= 0.15);
    }
}

/// A bead in front of another whose centre lies a fifth of a diameter away, on every side:
/// each front bead is found within 0.5 px. Two dark discs overlapping are one silhouette, and
/// before dark beads were fitted again from around (docs/tracking.md, run P) 5 of the 16
/// landed 3.7–5 px off, between the two centres. The model comes from a frame of lone beads.
#[test]
fn bead_in_front_of_a_nearly_coincident_one_is_found() {
    use fluidbed_tracking::detect::{detect, BeadModel};
    for polarity in [Polarity::Bright, Polarity::Dark] {
        let mut scene = Scene::new(SceneSpec::high_speed(polarity));
        let d = scene.diameter_px();
        let bead = |x0: f64, y0: f64, depth: f64| Bead {
            x0,
            y0,
            depth,
            wobble: [(0.0, 0.0, 0.0); 2],
            drift: (0.0, 0.0),
            in_bed: false,
        };
        scene.beads = (0..24)
            .map(|k| {
                bead(
                    100.0 + 2.0 * d * k as f64,
                    80.0 + 10.0 * (k % 5) as f64,
                    0.0,
                )
            })
            .collect();
        let (lone, _) = scene.render(0);
        let cfg = TrackerConfig::new(scene.camera.clone());
        let model = BeadModel::estimate(&[&lone], Some(polarity), true, &cfg.detect).unwrap();
        let mut fronts = Vec::new();
        scene.beads.clear();
        for k in 0..16 {
            let (x, y) = (100.0 + 2.5 * d * k as f64, 100.0 + 3.0 * (k % 3) as f64);
            let a = std::f64::consts::TAU * (k as f64 + 0.3) / 16.0;
            scene.beads.push(bead(x, y, 0.0));
            scene
                .beads
                .push(bead(x + 0.2 * d * a.cos(), y + 0.2 * d * a.sin(), 0.5 * d));
            fronts.push((x, y));
        }
        let (img, _) = scene.render(0);
        let found = detect(&img, &model, &cfg.detect);
        for (k, &(x, y)) in fronts.iter().enumerate() {
            let err = found
                .iter()
                .map(|f| (f.x - x).hypot(f.y - y))
                .fold(f64::INFINITY, f64::min);
            assert!(
                err <= 0.5,
                "{polarity:?} pair {k}: nearest detection {err:.2} px from the front bead"
            );
        }
    }
}
