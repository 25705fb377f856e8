//! The CFD-DEM coupling end to end on a small case: drag and buoyancy act on the elements
//! and the fluid carries the reaction.

use fluidbed_sim::case_file::parse_case;
use fluidbed_sim::run::Simulation;

const CASE: &str = "[pipe]\nlength_m = 0.12\n[particles]\nshape = \"duo\"\ncount = 6\ninsert_z_min_m = 0.08\n[cfd]\ncells_across = 7\n[time]\nsettle_s = 1.0\nend_s = 1.0\n";

fn fastest_fall_after(fluid: bool, t_s: f64) -> f64 {
    let set = vec![format!("fluid.enabled={fluid}")];
    let case = parse_case(CASE, "coupled.toml", &set).unwrap();
    let mut sim = Simulation::new(&case, 1).unwrap();
    sim.advance((t_s / case.time.dem_dt_s) as u64);
    sim.dem
        .bodies
        .vel
        .iter()
        .map(|v| -v.z)
        .fold(f64::MIN, f64::max)
}

#[test]
fn elements_fall_through_still_water_at_their_settling_speed() {
    // After 0.1 s, dry duos fall at g t ≈ 0.98 m/s; in still water the Di Felice drag and
    // buoyancy hold them near the terminal speed of an isolated duo (Dallavalle: ≈ 0.4 m/s
    // for a sphere, less in the pipe), far below free fall. Bounds: dry > 0.9 m/s, wet < 0.6.
    let dry = fastest_fall_after(false, 0.1);
    let wet = fastest_fall_after(true, 0.1);
    assert!(dry > 0.9, "dry {dry}");
    assert!(wet < 0.6 && wet > 0.1, "in water {wet}");
    println!("fastest fall after 0.1 s: dry {dry:.3} m/s, in still water {wet:.3} m/s");
}

#[test]
fn the_fluid_feels_the_falling_elements() {
    // Falling elements push the still water down: a pressure excess at the bottom (Δp > 0),
    // bounded by their buoyant weight per cross-section.
    let case = parse_case(CASE, "coupled.toml", &[]).unwrap();
    let mut sim = Simulation::new(&case, 1).unwrap();
    sim.advance(60_000);
    let dp = sim.pressure_drop_pa().unwrap();
    let w = 12.0 * (2760.0 - 1000.0) * 9.81 * case.sphere_volume() / case.pipe_area();
    assert!(
        dp > 0.0 && dp < 1.5 * w,
        "Δp = {dp} Pa, buoyant weight {w} Pa"
    );
}
