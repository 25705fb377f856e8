//! Checkpoints, resume and the blow-up guard of `fluidbed simulate` (issue: paper-scale
//! runs): T + resume to 2T is byte-identical to 2T in one go; a run killed with SIGKILL at
//! random moments always resumes to the same bytes; an unstable case stops with a message
//! naming time, element and cause and keeps its last good checkpoint.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

fn fluidbed() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fluidbed"))
}

/// A small CFD-DEM case (fluid on, so the checkpoint must carry the flow too): 20 duos in an
/// 8 cm pipe, 5 cells across, flow ramped in after 20 ms, checkpoints every 10 ms.
const CASE: &str = "name = \"ckpt\"\n[pipe]\nlength_m = 0.08\n[fluid]\nsuperficial_velocity_m_s = 0.15\nramp_s = 0.02\n\
[particles]\nshape = \"duo\"\ncount = 20\n[time]\nsettle_s = 0.02\nend_s = 0.06\noutput_interval_s = 0.005\n\
[cfd]\ncells_across = 5\n[output]\ncheckpoint_s = 0.01\nvtk = true\n";

const TABLES: [&str; 4] = ["elements.csv", "spheres.csv", "bed.csv", "run.pvd"];

fn write_case(dir: &Path) -> std::path::PathBuf {
    let case = dir.join("ckpt.toml");
    std::fs::write(&case, CASE).unwrap();
    case
}

fn run_ok(args: &[&str]) {
    let out = fluidbed().args(args).arg("--quiet").output().unwrap();
    assert!(
        out.status.success(),
        "fluidbed {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn same_tables(a: &Path, b: &Path) {
    for t in TABLES {
        let (x, y) = (
            std::fs::read(a.join(t)).unwrap(),
            std::fs::read(b.join(t)).unwrap(),
        );
        assert!(x == y, "{t} differs ({} vs {} bytes)", x.len(), y.len());
    }
}

#[test]
fn t_plus_resume_to_2t_is_byte_identical_to_2t() {
    let tmp = tempfile::tempdir().unwrap();
    let case = write_case(tmp.path());
    let (whole, split) = (tmp.path().join("whole"), tmp.path().join("split"));
    let c = case.to_str().unwrap();
    run_ok(&["simulate", c, "--out", whole.to_str().unwrap()]);
    run_ok(&[
        "simulate",
        c,
        "--out",
        split.to_str().unwrap(),
        "--set",
        "time.end_s=0.03",
    ]);
    let elements_t = std::fs::read_to_string(split.join("elements.csv")).unwrap();
    run_ok(&[
        "simulate",
        "--resume",
        split.to_str().unwrap(),
        "--set",
        "time.end_s=0.06",
    ]);
    same_tables(&whole, &split);
    // The extension really ran: twice the frames of the first half (13 = frames 0..=12).
    let lines = |s: &str| s.lines().count();
    let elements_2t = std::fs::read_to_string(split.join("elements.csv")).unwrap();
    assert_eq!(lines(&elements_t), 1 + 7 * 20);
    assert_eq!(lines(&elements_2t), 1 + 13 * 20);
    let case_after = std::fs::read_to_string(split.join("case.toml")).unwrap();
    assert!(case_after.contains("end_s = 0.06"), "{case_after}");
}

/// `--resume RUN --set time.coupling_interval=N` refines the fluid step from the checkpoint
/// on: the tables up to it are the run's own bytes, after it they follow the new step (they
/// differ from resuming at the old one), and case.toml records the new interval.
#[test]
fn a_resume_may_change_the_coupling_interval() {
    let tmp = tempfile::tempdir().unwrap();
    let case = write_case(tmp.path());
    let c = case.to_str().unwrap();
    let (same, finer) = (tmp.path().join("same"), tmp.path().join("finer"));
    for dir in [&same, &finer] {
        let d = dir.to_str().unwrap();
        run_ok(&["simulate", c, "--out", d, "--set", "time.end_s=0.03"]);
    }
    let half = std::fs::read_to_string(same.join("bed.csv")).unwrap();
    run_ok(&[
        "simulate",
        "--resume",
        same.to_str().unwrap(),
        "--set",
        "time.end_s=0.04",
    ]);
    run_ok(&[
        "simulate",
        "--resume",
        finer.to_str().unwrap(),
        "--set",
        "time.end_s=0.04",
        "--set",
        "time.coupling_interval=25",
    ]);
    let (a, b) = (
        std::fs::read_to_string(same.join("bed.csv")).unwrap(),
        std::fs::read_to_string(finer.join("bed.csv")).unwrap(),
    );
    let rows = half.lines().count();
    let head = |s: &str| s.lines().take(rows).collect::<Vec<_>>().join("\n");
    assert_eq!(head(&a), head(&b), "the rows up to the checkpoint");
    assert_eq!(a.lines().count(), b.lines().count());
    assert_ne!(
        a, b,
        "the finer fluid step changed nothing after the checkpoint"
    );
    let case_after = std::fs::read_to_string(finer.join("case.toml")).unwrap();
    assert!(
        case_after.contains("coupling_interval = 25"),
        "{case_after}"
    );
}

#[test]
fn killed_with_sigkill_at_random_moments_it_always_resumes_to_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let case = write_case(tmp.path());
    let c = case.to_str().unwrap();
    let (whole, killed) = (tmp.path().join("whole"), tmp.path().join("killed"));
    let t0 = std::time::Instant::now();
    run_ok(&["simulate", c, "--out", whole.to_str().unwrap()]);
    let full_ms = t0.elapsed().as_millis().max(50) as u64;
    // Kill times drawn from the clock (printed, to replay a failure), spread over the run.
    let mut seed = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
        | 1;
    println!("kill seed {seed}, a whole run takes {full_ms} ms");
    let mut kills = 0;
    for attempt in 0..20 {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        let after_ms = 30 + seed % (full_ms / 2).max(1);
        let mut cmd = fluidbed();
        // Until case.toml exists there is no run to resume: start it (again).
        if attempt == 0 || !killed.join("case.toml").exists() {
            cmd.args(["simulate", c, "--force", "--out", killed.to_str().unwrap()]);
        } else {
            cmd.args(["simulate", "--resume", killed.to_str().unwrap()]);
        }
        let mut child = cmd
            .arg("--quiet")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(after_ms));
        let finished = child.try_wait().unwrap().is_some();
        if !finished {
            child.kill().unwrap(); // SIGKILL
            child.wait().unwrap();
            if killed.join("case.toml").exists() {
                kills += 1;
                println!("killed after {after_ms} ms");
            } else {
                println!("killed after {after_ms} ms, before the run existed (not counted)");
            }
        }
        child.wait().unwrap();
        if kills >= 5 {
            break;
        }
    }
    assert!(
        kills >= 5,
        "only {kills} kills landed before the run finished"
    );
    run_ok(&["simulate", "--resume", killed.to_str().unwrap()]);
    same_tables(&whole, &killed);
    // Nothing half-written is left beside the finished tables.
    let listing = |d: &Path| std::fs::read_dir(d).unwrap().collect::<Vec<_>>();
    for e in [
        killed.clone(),
        killed.join("checkpoint"),
        killed.join("particles"),
    ]
    .iter()
    .flat_map(|d| listing(d))
    {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(
            !name.ends_with(".part") && !name.starts_with(".fluidbed-tmp"),
            "{name}"
        );
    }
}

/// A run killed before its first checkpoint, while writing one or a particle frame, leaves a
/// temporary in a subdirectory; the resume (which starts such a run again) removes them all.
/// (The SIGKILL test above found one left in 2026-12-24's suite: its kills had all landed
/// before the first checkpoint.)
#[test]
fn a_resume_before_the_first_checkpoint_removes_the_temporaries_of_every_subdirectory() {
    let tmp = tempfile::tempdir().unwrap();
    let case = write_case(tmp.path());
    let run = tmp.path().join("run");
    for d in ["checkpoint", "particles"] {
        std::fs::create_dir_all(run.join(d)).unwrap();
    }
    std::fs::copy(&case, run.join("case.toml")).unwrap();
    let stale = [
        run.join(".fluidbed-tmp-a"),
        run.join("checkpoint/.fluidbed-tmp-b"),
        run.join("particles/.fluidbed-tmp-c"),
    ];
    for f in &stale {
        std::fs::write(f, b"half").unwrap();
    }
    run_ok(&["simulate", "--resume", run.to_str().unwrap()]);
    for f in &stale {
        assert!(!f.exists(), "{} left", f.display());
    }
    assert!(run.join("elements.csv").exists());
}

#[test]
fn an_unstable_case_stops_with_time_element_and_cause_and_keeps_its_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let case = write_case(tmp.path());
    let run = tmp.path().join("run");
    // dt 5 times the Hertz time: the contacts explode within the first frames.
    let out = fluidbed()
        .args([
            "simulate",
            case.to_str().unwrap(),
            "--out",
            run.to_str().unwrap(),
            "--quiet",
        ])
        .args([
            "--set",
            "time.dem_dt_s=1e-4",
            "--set",
            "time.check_time_step=false",
        ])
        .args(["--set", "fluid.enabled=false", "--set", "time.end_s=0.4"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("blew up at t = "), "{err}");
    assert!(err.contains("element "), "{err}");
    assert!(
        err.contains("not a number") || err.contains("overlap") || err.contains("left the pipe"),
        "{err}"
    );
    assert!(err.contains("last good checkpoint"), "{err}");
    assert!(run.join("checkpoint/state.bin").is_file());
    // Without the opt-out the same case is refused before it runs (exit 2).
    let refused = fluidbed()
        .args(["simulate", case.to_str().unwrap(), "--out"])
        .arg(tmp.path().join("refused"))
        .args(["--quiet", "--set", "time.dem_dt_s=1e-4"])
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("time.dem_dt_s"));
}

#[test]
fn bad_resumes_exit_2_with_a_clear_message() {
    let tmp = tempfile::tempdir().unwrap();
    let case = write_case(tmp.path());
    let run = tmp.path().join("run");
    run_ok(&[
        "simulate",
        case.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--set",
        "time.end_s=0.03",
    ]);
    let fails = |args: &[&str], needle: &str| {
        let out = fluidbed().args(args).arg("--quiet").output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    let r = run.to_str().unwrap();
    fails(
        &["simulate", "--resume", r, "--set", "particles.count=30"],
        "only time.end_s",
    );
    fails(
        &["simulate", "--resume", tmp.path().to_str().unwrap()],
        "not a run directory",
    );
    std::fs::write(run.join("checkpoint/state.bin"), b"garbage").unwrap();
    fails(&["simulate", "--resume", r], "not a fluidbed checkpoint");
    // A checkpoint of the previous format (before `cfd.fluid_sampling`).
    std::fs::write(run.join("checkpoint/state.bin"), b"fluidbed-ckpt-4\n...").unwrap();
    fails(
        &["simulate", "--resume", r],
        "expected the header \"fluidbed-ckpt-5\"",
    );
}
