//! End-to-end tests of `fluidbed simulate` (dry DEM).

use std::path::Path;
use std::process::Command;

fn fluidbed() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fluidbed"))
}

fn small_case(dir: &Path) -> std::path::PathBuf {
    let case = dir.join("small.toml");
    std::fs::write(
        &case,
        "name = \"small\"\n[pipe]\nlength_m = 0.05\n[fluid]\nenabled = false\n[particles]\nshape = \"trio\"\ncount = 12\n[time]\nend_s = 0.1\noutput_interval_s = 0.025\n",
    )
    .unwrap();
    case
}

/// Runs `simulate` and returns what it printed.
fn simulate(case: &Path, out: &Path, threads: &str) -> String {
    let run = fluidbed()
        .args([
            "simulate",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            threads,
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(run.status.success());
    String::from_utf8_lossy(&run.stdout).into_owned()
}

#[test]
fn dry_run_writes_the_run_directory_and_paraview_reads_it() {
    let tmp = tempfile::tempdir().unwrap();
    let case = small_case(tmp.path());
    let run = tmp.path().join("run");
    let printed = simulate(&case, &run, "1");
    assert!(
        printed.contains("DEM steps ") && !printed.contains("fluid: "),
        "{printed}"
    );
    for f in [
        "elements.csv",
        "spheres.csv",
        "bed.csv",
        "run.pvd",
        "case.toml",
    ] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    // No temporary leftovers.
    assert!(std::fs::read_dir(&run).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .ends_with(".part")));
    let elements = std::fs::read_to_string(run.join("elements.csv")).unwrap();
    let header = elements.lines().next().unwrap();
    assert_eq!(
        header,
        "frame,time_s,element,kind,x_m,y_m,z_m,qw,qx,qy,qz,vx_m_s,vy_m_s,vz_m_s,wx,wy,wz"
    );
    // 5 output frames (t = 0 … 0.02 s) × 12 elements.
    assert_eq!(elements.lines().count(), 1 + 5 * 12);
    let spheres = std::fs::read_to_string(run.join("spheres.csv")).unwrap();
    assert_eq!(spheres.lines().count(), 1 + 5 * 36);

    // run.pvd lists 5 .vtp files; each parses as VTK PolyData with 36 points and the arrays.
    let files = pvd_files(&run.join("run.pvd"));
    assert_eq!(files.len(), 5);
    for f in &files {
        let xml = std::fs::read_to_string(run.join(f)).unwrap();
        let (piece, arrays) = vtk_arrays(&xml, "NumberOfPoints");
        assert_eq!(piece.as_deref(), Some("36"));
        for a in ["radius", "element", "velocity", "connectivity", "offsets"] {
            assert!(arrays.iter().any(|x| x.0 == a), "{a} missing in {f}");
        }
        let coords = arrays.iter().find(|x| x.0.is_empty()).map(|x| x.1.len());
        assert_eq!(coords, Some(36 * 3), "point coordinates");
    }
}

/// The `file` attributes of a .pvd collection, in order.
fn pvd_files(path: &Path) -> Vec<String> {
    let pvd = std::fs::read_to_string(path).unwrap();
    let mut files = vec![];
    let mut rd = quick_xml::Reader::from_str(&pvd);
    loop {
        match rd.read_event().unwrap() {
            quick_xml::events::Event::Empty(e) if e.name().as_ref() == "DataSet" => {
                let file = e.try_get_attribute("file").unwrap().unwrap();
                files.push(file.value.to_string());
            }
            quick_xml::events::Event::Eof => break,
            _ => {}
        }
    }
    files
}

/// A VTK XML document's `Piece` attribute `piece_attr` and its DataArrays (name, or "" when
/// unnamed; values parsed as f64).
fn vtk_arrays(xml: &str, piece_attr: &str) -> (Option<String>, Vec<(String, Vec<f64>)>) {
    let mut rd = quick_xml::Reader::from_str(xml);
    let (mut piece, mut arrays, mut in_array) = (None, Vec::<(String, Vec<f64>)>::new(), false);
    loop {
        match rd.read_event().unwrap() {
            quick_xml::events::Event::Start(e) if e.name().as_ref() == "Piece" => {
                let v = e.try_get_attribute(piece_attr).unwrap().unwrap();
                piece = Some(v.value.to_string());
            }
            quick_xml::events::Event::Start(e) if e.name().as_ref() == "DataArray" => {
                let name = e.try_get_attribute("Name").unwrap();
                arrays.push((
                    name.map(|n| n.value.to_string()).unwrap_or_default(),
                    vec![],
                ));
                in_array = true;
            }
            quick_xml::events::Event::Text(t) if in_array => {
                let values = arrays.last_mut().map(|a| &mut a.1).unwrap();
                values.extend(t.split_whitespace().map(|v| v.parse::<f64>().unwrap()));
            }
            quick_xml::events::Event::End(_) => in_array = false,
            quick_xml::events::Event::Eof => break,
            _ => {}
        }
    }
    (piece, arrays)
}

#[test]
fn wet_run_writes_the_fluid_fields_for_paraview() {
    // 7 cells across a 0.05 m pipe: 7 × 7 × 14 cells; fluid files every 0.05 s of 0.1 s → 3.
    let tmp = tempfile::tempdir().unwrap();
    let case = tmp.path().join("wet.toml");
    std::fs::write(
        &case,
        "name = \"wet\"\n[pipe]\nlength_m = 0.05\n[particles]\nshape = \"duo\"\ncount = 8\n[cfd]\ncells_across = 7\n[time]\nsettle_s = 0.0\nend_s = 0.1\noutput_interval_s = 0.025\n[fluid]\nramp_s = 0.05\n[output]\nfluid_vtk_s = 0.05\n",
    )
    .unwrap();
    let run = tmp.path().join("run");
    let printed = simulate(&case, &run, "1");
    // The timing breakdown of the exchanges: 0.1 s of 1 µs DEM steps, one exchange every 50.
    assert!(
        printed.contains("fluid: 2000 exchanges, per exchange: forces from the flow "),
        "{printed}"
    );
    let files = pvd_files(&run.join("fluid.pvd"));
    assert_eq!(files.len(), 3, "{files:?}");
    let cells = 7 * 7 * 14;
    for (n, f) in files.iter().enumerate() {
        let xml = std::fs::read_to_string(run.join(f)).unwrap();
        let (extent, arrays) = vtk_arrays(&xml, "Extent");
        assert_eq!(extent.as_deref(), Some("0 7 0 7 0 14"));
        let get = |name: &str| &arrays.iter().find(|a| a.0 == name).unwrap().1;
        let (mask, eps, vel, p) = (
            get("fluid"),
            get("void_fraction"),
            get("velocity"),
            get("pressure"),
        );
        assert_eq!(
            (mask.len(), eps.len(), vel.len(), p.len()),
            (cells, cells, 3 * cells, cells)
        );
        let inside: Vec<usize> = (0..cells).filter(|&c| mask[c] == 1.0).collect();
        assert_eq!(inside.len() % 14, 0, "same fluid cells in every layer");
        // After the first exchange (file 0 is t = 0, before it) the duos take volume.
        assert!(inside.iter().all(|&c| eps[c] > 0.0 && eps[c] <= 1.0));
        assert!(n == 0 || inside.iter().any(|&c| eps[c] < 0.99), "{f}");
        assert!(vel.iter().chain(p).all(|v| v.is_finite()));
    }
}

#[test]
fn same_seed_and_threads_give_identical_output() {
    let tmp = tempfile::tempdir().unwrap();
    let case = small_case(tmp.path());
    for threads in ["1", "2"] {
        let (a, b) = (
            tmp.path().join(format!("a{threads}")),
            tmp.path().join(format!("b{threads}")),
        );
        simulate(&case, &a, threads);
        simulate(&case, &b, threads);
        let ea = std::fs::read(a.join("elements.csv")).unwrap();
        assert_eq!(
            ea,
            std::fs::read(b.join("elements.csv")).unwrap(),
            "threads = {threads}"
        );
        assert_eq!(
            std::fs::read(a.join("spheres.csv")).unwrap(),
            std::fs::read(b.join("spheres.csv")).unwrap()
        );
    }
}

#[test]
fn broken_inputs_exit_2_with_the_key_named() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str)] = &[
        ("[particles]\ndensity = -1\n", "particles.density"),
        ("[particles]\ncont = 3\n", "did you mean `count`"),
        ("[time]\ndem_dt_s = 1e-4\n", "time.dem_dt_s"),
        ("[particles]\ncount = 1000000\n", "do not fit"),
        ("[pipe\n", "not valid TOML"),
    ];
    for (i, (text, words)) in cases.iter().enumerate() {
        let case = tmp.path().join(format!("broken{i}.toml"));
        std::fs::write(&case, text).unwrap();
        let out = fluidbed()
            .args([
                "simulate",
                case.to_str().unwrap(),
                "--out",
                tmp.path().join(format!("r{i}")).to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{text}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(words) && err.contains(&format!("broken{i}.toml")),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        // Nothing was created for a case that failed its checks.
        assert!(!tmp.path().join(format!("r{i}")).exists());
    }
    // Missing case file.
    let out = fluidbed()
        .args(["simulate", "/nonexistent/case.toml", "--out", "x"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    // A non-empty --out without --force is refused and left untouched.
    let case = small_case(tmp.path());
    let busy = tmp.path().join("busy");
    std::fs::create_dir(&busy).unwrap();
    std::fs::write(busy.join("keep.txt"), "mine").unwrap();
    let out = fluidbed()
        .args([
            "simulate",
            case.to_str().unwrap(),
            "--out",
            busy.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(busy.join("keep.txt")).unwrap(),
        "mine"
    );
}
