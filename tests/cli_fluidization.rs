//! `fluidbed fluidization`: a synthetic ramp run with a known U_if, plateau and
//! Richardson–Zaki exponent is read back from bed.csv; bad input → exit 2.

mod common;

use common::{fluidbed, stderr};
use std::fmt::Write;
use std::path::Path;

fn toml_value(text: &str, key: &str) -> f64 {
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("{key} = ")))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("{key} not in\n{text}"))
}

/// 300 duos (the paper's duo300: V_s = 600 spheres of 4.8 mm) settled at h0 = 0.141 m, the inlet
/// ramped from 0 to 0.22 m/s over 20 s after 1 s of settling: a fixed bed (Δp = aU + bU²)
/// up to U_if = 0.104 m/s, then Δp = 1.05 W and H from U = U_t ε^n with n = 2.39; the walls'
/// force makes up the rest of W.
fn ramp_run(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(
        dir.join("case.toml"),
        "name = \"ramp\"\n[fluid]\nsuperficial_velocity_m_s = 0.22\nramp_s = 20.0\n[particles]\nshape = \"duo\"\ncount = 300\n[time]\nsettle_s = 1.0\nend_s = 21.0\noutput_interval_s = 0.01\n",
    )
    .unwrap();
    let vs = 600.0 * std::f64::consts::PI * 0.0048f64.powi(3) / 6.0;
    let area = std::f64::consts::PI * 0.0127f64.powi(2);
    let w = vs * (2760.0 - 1000.0) * 9.81 / area;
    let (h0, u_if, n) = (0.141, 0.104, 2.39);
    let eps0 = 1.0 - vs / (area * h0);
    let u_t = u_if / eps0.powf(n);
    let mut csv = String::from(
        "time_s,bed_height_m,packing_fraction,pressure_drop_pa,bulk_packing_fraction,kinetic_energy_j,wall_force_z_n,distributor_force_z_n\n",
    );
    for i in 0..=2100 {
        let t = i as f64 * 0.01;
        let u = (0.22 * (t - 1.0) / 20.0).max(0.0);
        let (h, dp) = if u < u_if {
            let x = u / u_if;
            (h0, 1.05 * w * (0.7 * x + 0.3 * x * x))
        } else {
            let eps = (u / u_t).powf(1.0 / n);
            (vs / (area * (1.0 - eps)), 1.05 * w)
        };
        // Fluctuations of ±1 %, as a bubbling bed's.
        let wiggle = 1.0 + 0.01 * (7.3 * t).sin();
        // The walls hold what the flow does not: the distributor below U_if, the tube wall
        // (−0.05 W, friction on a rising bed) above it.
        let (wall, distributor) = if u < u_if {
            (0.0, (w - dp * wiggle) * area)
        } else {
            ((w - dp * wiggle) * area, 0.0)
        };
        let _ = writeln!(
            csv,
            "{t},{},{},{},0,0,{wall},{distributor}",
            h * wiggle,
            vs / (area * h),
            dp * wiggle
        );
    }
    std::fs::write(dir.join("bed.csv"), csv).unwrap();
}

#[test]
fn ramp_gives_u_if_plateau_and_richardson_zaki() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    ramp_run(&run);
    let out = dir.path().join("fz");
    let o = fluidbed(&[
        "fluidization",
        run.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = std::fs::read_to_string(out.join("fluidization.toml")).unwrap();
    // U_if both ways within 5 % of 0.104 m/s; the paper's 0.104 is reported beside it.
    for key in ["u_if_height_m_s", "u_if_pressure_m_s"] {
        let u = toml_value(&t, key);
        assert!((u / 0.104 - 1.0).abs() < 0.05, "{key} = {u}");
    }
    assert_eq!(toml_value(&t, "paper_u_if_m_s"), 0.104);
    // The plateau is the prescribed 1.05 W within 1 %.
    let r = toml_value(&t, "plateau_over_buoyant_weight");
    assert!((r / 1.05 - 1.0).abs() < 0.01, "{r}");
    // With the walls' force the support is the weight itself.
    let r = toml_value(&t, "plateau_with_walls_over_buoyant_weight");
    assert!((r - 1.0).abs() < 1e-3, "{r}");
    // n within 5 % of 2.39.
    let n = toml_value(&t, "richardson_zaki_n");
    assert!((n / 2.39 - 1.0).abs() < 0.05, "{n}");
    let csv = std::fs::read_to_string(out.join("fluidization.csv")).unwrap();
    assert!(csv.starts_with("u_m_s,bed_height_m,pressure_drop_pa"));
    assert!(csv.lines().count() > 40);
    let img = image::open(out.join("fluidization.png")).unwrap();
    assert_eq!((img.width(), img.height()), (1200, 500));
}

#[test]
fn bad_input_exits_2_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    ramp_run(&run);
    let out = dir.path().join("fz");
    let go = |run: &Path, extra: &[&str]| {
        let mut args = vec![
            "fluidization",
            run.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        fluidbed(&args)
    };
    let o = go(&run, &["--bin-m-s", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--bin-m-s"), "{}", stderr(&o));
    // A non-numeric cell names file, line and column.
    let bed = std::fs::read_to_string(run.join("bed.csv")).unwrap();
    let broken = bed.replacen("\n0.5,", "\n0.5,abc,", 1);
    std::fs::write(run.join("bed.csv"), &broken).unwrap();
    let o = go(&run, &[]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("bed.csv:52") && e.contains("bed_height_m"),
        "{e}"
    );
    // No bed.csv at all.
    std::fs::remove_file(run.join("bed.csv")).unwrap();
    let o = go(&run, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("bed.csv"), "{}", stderr(&o));
    assert!(!out.exists(), "nothing written on bad input");
}
