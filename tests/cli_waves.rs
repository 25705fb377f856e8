//! `fluidbed waves`: a synthetic oscillating bed, a short dry simulation, a phi.csv fed back,
//! and bad input → exit 2.

use std::f64::consts::PI;
use std::fmt::Write;
use std::path::Path;
use std::process::Command;

fn fluidbed() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fluidbed"))
}

/// The value of `key = number` in a TOML text.
fn toml_value(text: &str, key: &str) -> Option<f64> {
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("{key} = ")))
        .and_then(|v| v.trim().parse().ok())
}

fn waves(input: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    fluidbed()
        .args([
            "waves",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .args(extra)
        .output()
        .unwrap()
}

/// A run directory whose bed of 20 layers of 7 spheres (d = 4.8 mm), evenly spaced by H/20,
/// stretches and shrinks so that the column's top (half a spacing above the top layer's
/// centres) is at H(t) = H0 + A sin 2πft, H0 = 0.1 m, A = 0.02 m, f = 1.5 Hz; output every
/// 0.01 s for 4 s.
fn oscillating_run(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(
        dir.join("case.toml"),
        "name = \"synthetic\"\n[pipe]\ndiameter_m = 0.0254\nlength_m = 0.3\n[fluid]\nenabled = true\nsuperficial_velocity_m_s = 0.137\nramp_s = 0.0\n[particles]\nshape = \"sphere\"\ncount = 140\n[time]\nsettle_s = 0.0\nend_s = 4.0\noutput_interval_s = 0.01\n",
    )
    .unwrap();
    let mut csv =
        String::from("frame,time_s,element,sphere,x_m,y_m,z_m,r_m,vx_m_s,vy_m_s,vz_m_s\n");
    let (h0, a, f, layers) = (0.1, 0.02, 1.5, 20);
    for k in 0..=400 {
        let t = k as f64 * 0.01;
        let h = h0 + a * (2.0 * PI * f * t).sin();
        for j in 0..layers {
            let z = (j as f64 + 0.5) * h / layers as f64;
            for i in 0..7 {
                let (x, y) = if i == 0 {
                    (0.0, 0.0)
                } else {
                    let ang = PI / 3.0 * i as f64 + 0.3 * j as f64;
                    (0.0075 * ang.cos(), 0.0075 * ang.sin())
                };
                let _ = writeln!(csv, "{k},{t},{},0,{x},{y},{z},0.0024,0,0,0", j * 7 + i);
            }
        }
    }
    std::fs::write(dir.join("spheres.csv"), csv).unwrap();
}

#[test]
fn waves_of_an_oscillating_bed() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    oscillating_run(&run);
    let out = tmp.path().join("waves");
    let st = waves(&run, &out, &[]);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    for f in [
        "phi.csv",
        "height.csv",
        "plugs.csv",
        "waves.toml",
        "phi.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let t = std::fs::read_to_string(out.join("waves.toml")).unwrap();
    // The column's φ is uniform up to H(t), so H (half the bulk φ) follows it: mean H within
    // 1 % of H0, c_up = −c_down = 4Af within 5 %, f within 2 %, the swing 2A within 5 %.
    let h = toml_value(&t, "H_m").unwrap();
    assert!((h / 0.1 - 1.0).abs() < 0.01, "H {h}\n{t}");
    assert!((toml_value(&t, "H_over_D").unwrap() - h / 0.0254).abs() < 1e-9);
    let c = 4.0 * 0.02 * 1.5;
    let up = toml_value(&t, "c_up_m_s").unwrap();
    let down = toml_value(&t, "c_down_m_s").unwrap();
    assert!((up / c - 1.0).abs() < 0.05, "c_up {up} vs {c}");
    assert!((down / -c - 1.0).abs() < 0.05, "c_down {down}");
    let fr = toml_value(&t, "top_frequency_hz").unwrap();
    assert!((fr / 1.5 - 1.0).abs() < 0.02, "f {fr}");
    // Each rising leg gains 2A (within 5 %).
    let swing = toml_value(&t, "top_swing_m").unwrap();
    assert!((swing / (2.0 * 0.02) - 1.0).abs() < 0.05, "swing {swing}");
    // The grains' top, the five highest centres, is the top layer at 19.5/20 of H(t): its
    // celerities and swing are 0.975 of the column's (within 5 %).
    let g = |k: &str| toml_value(&t, k).unwrap_or_else(|| panic!("{k} missing\n{t}"));
    let (g_up, g_down) = (g("grain_top_c_up_m_s"), g("grain_top_c_down_m_s"));
    assert!((g_up / (0.975 * c) - 1.0).abs() < 0.05, "grain c_up {g_up}");
    assert!(
        (g_down / (-0.975 * c) - 1.0).abs() < 0.05,
        "grain c_down {g_down}"
    );
    let g_swing = g("grain_top_swing_m");
    assert!(
        (g_swing / (0.975 * 0.04) - 1.0).abs() < 0.05,
        "grain swing {g_swing}"
    );
    // Table 1 has no bed of 140 single spheres: no U_if, so no normalised celerities.
    assert!(
        t.contains("U_m_s = 0.137") && !t.contains("c_up_over_U_if"),
        "{t}"
    );
    let heights = std::fs::read_to_string(out.join("height.csv")).unwrap();
    assert_eq!(heights.lines().next(), Some("time_s,bed_height_m"));
    assert_eq!(heights.lines().count(), 1 + 401);

    // The phi.csv it wrote, analysed again, gives the same H.
    let again = tmp.path().join("again");
    let st = waves(&out.join("phi.csv"), &again, &[]);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let t2 = std::fs::read_to_string(again.join("waves.toml")).unwrap();
    // A phi.csv has no spheres: no grains' top.
    assert!(!t2.contains("grain_top"), "{t2}");
    assert!(
        (toml_value(&t2, "H_m").unwrap() / h - 1.0).abs() < 1e-9,
        "{t2}"
    );

    // Not empty: refused without --force.
    let st = waves(&run, &out, &[]);
    assert_eq!(st.status.code(), Some(2));
}

#[test]
fn waves_of_a_short_dry_simulation() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let st = fluidbed()
        .args([
            "simulate",
            "data/cases/default.toml",
            "--out",
            run.to_str().unwrap(),
            "--quiet",
            "--set",
            "particles.count=30",
            "--set",
            "time.settle_s=0.05",
            "--set",
            "time.end_s=0.15",
            "--set",
            "fluid.enabled=false",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let out = tmp.path().join("waves");
    let st = waves(&run, &out, &["--from", "0"]);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let t = std::fs::read_to_string(out.join("waves.toml")).unwrap();
    let h = toml_value(&t, "H_m").unwrap();
    let length = toml_value(
        &std::fs::read_to_string(run.join("case.toml")).unwrap(),
        "length_m",
    )
    .unwrap();
    assert!(h > 0.0 && h <= length, "H {h}\n{t}");
    assert!(out.join("phi.png").is_file());
}

#[test]
fn bad_input_exits_2_with_the_place() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("phi.csv");
    std::fs::write(
        &bad,
        "time_s,z_m,solids_fraction\n0,0.0024,0.5\n0,0.0072,x\n",
    )
    .unwrap();
    let st = waves(&bad, &tmp.path().join("o1"), &[]);
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("line 3") && err.contains("solids_fraction"),
        "{err}"
    );
    // A directory without spheres.csv.
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::write(empty.join("case.toml"), "name = \"x\"\n").unwrap();
    let st = waves(&empty, &tmp.path().join("o2"), &[]);
    assert_eq!(st.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&st.stderr).contains("spheres.csv"));
    // A bad option value and a missing input.
    let st = waves(&bad, &tmp.path().join("o3"), &["--bin-mm", "-1"]);
    assert_eq!(st.status.code(), Some(2));
    let st = waves(&tmp.path().join("nope"), &tmp.path().join("o4"), &[]);
    assert_eq!(st.status.code(), Some(2));
    // A window with no frames.
    let run = tmp.path().join("run");
    oscillating_run(&run);
    let st = waves(&run, &tmp.path().join("o5"), &["--from", "10"]);
    assert_eq!(st.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&st.stderr).contains("frames"));
}
