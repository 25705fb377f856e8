//! `fluidbed reproduce`: the quick matrix runs, prints Tables 1 and 3 beside the paper and
//! writes table.csv; a second call resumes (finished cases are only analysed again);
//! `--slurm` writes a job array over the plan; `--collect` gathers; bad input exits 2.

mod common;

use std::process::Command;

fn fluidbed() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fluidbed"))
}

#[test]
fn quick_reproduce_prints_the_side_by_side_tables_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("repro");
    let out = fluidbed()
        .args(["reproduce", "--quick", "--jobs", "2", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for needle in [
        "Table 1",
        "Table 3",
        "vs num",
        "duo150_u0.137",
        "trio100_u0.137",
        "H/D",
    ] {
        assert!(stdout.contains(needle), "missing {needle}:\n{stdout}");
    }
    let table = std::fs::read_to_string(dir.join("table.csv")).unwrap();
    let mut lines = table.lines();
    assert_eq!(
        lines.next().unwrap(),
        "table,case,quantity,ours,paper_num,paper_exp,rel_err_vs_num,rel_err_vs_exp"
    );
    // Per case: 2 Table 1 rows and 7 Table 3 rows (c_up and c_down also of the grains' top),
    // with the paper's values filled in.
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 18, "{table}");
    let h = rows
        .iter()
        .find(|r| r[1] == "duo150_u0.137" && r[2] == "H/D")
        .unwrap();
    assert_eq!(h[4], "4.9"); // paper Num, Table 3
    assert_eq!(h[5], "4.4"); // paper Exp
    let ours: f64 = h[3].parse().unwrap();
    assert!(ours > 1.0 && ours < 30.0, "H/D = {ours}");
    // The Fig. 9 plot and a report page that references only files that exist.
    assert!(dir.join("h_lambda.png").is_file());
    let refs = common::report_references(&dir.join("report.html"));
    assert!(refs.iter().any(|r| r == "h_lambda.png"), "{refs:?}");
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("Table 3"), "{html}");
    // Metrics per case, then a resume of the finished runs: no new steps, same table.
    for c in ["duo150_u0.137", "trio100_u0.137"] {
        assert!(dir.join("cases").join(c).join("metrics.toml").is_file());
    }
    let again = fluidbed()
        .args(["reproduce", "--quick", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(again.status.success());
    assert_eq!(
        std::fs::read_to_string(dir.join("table.csv")).unwrap(),
        table
    );
    let collected = fluidbed()
        .args(["reproduce", "--collect"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(collected.status.success());
    assert!(String::from_utf8_lossy(&collected.stdout).contains("Table 3"));
}

#[test]
fn slurm_writes_a_job_array_over_the_plan() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let out = fluidbed()
        .args(["reproduce", "--quick", "--slurm"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let script = std::fs::read_to_string(dir.join("reproduce.sbatch")).unwrap();
    assert!(script.starts_with("#!/bin/bash\n"));
    assert!(script.contains("#SBATCH --array=0-1\n"), "{script}");
    assert!(script.contains("--only \"${CASES[$SLURM_ARRAY_TASK_ID]}\""));
    assert!(
        script.contains("CASES=('duo150_u0.137' 'trio100_u0.137')"),
        "{script}"
    );
    let plan = std::fs::read_to_string(dir.join("plan.toml")).unwrap();
    assert!(plan.contains("time.end_s=0.8"), "{plan}");
}

#[test]
fn bad_reproduce_input_exits_2() {
    let tmp = tempfile::tempdir().unwrap();
    let fails = |args: &[&str], needle: &str| {
        let out = fluidbed().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    let d = tmp.path().join("r");
    let d = d.to_str().unwrap();
    fails(
        &["reproduce", "--out", d, "--cases", "duo999_u9"],
        "neither an embedded paper case",
    );
    fails(
        &["reproduce", "--out", d, "--set", "particles.cuont=3"],
        "did you mean",
    );
    fails(
        &[
            "reproduce",
            "--collect",
            tmp.path().join("none").to_str().unwrap(),
        ],
        "plan.toml",
    );
    fails(&["reproduce"], "--out DIR is required");
}

/// `--collect` over a case that is none of the paper's beds (no Table 1 U_if, so no U/U_if):
/// the tables and report.html come out and Fig. 9 is skipped with a note, not an error.
#[test]
fn collect_without_a_paper_bed_skips_fig9() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("plan.toml"), "cases = [\"default\"]\nset = []\n").unwrap();
    std::fs::create_dir_all(dir.join("cases/default")).unwrap();
    std::fs::write(
        dir.join("cases/default/metrics.toml"),
        "name = \"default\"\nshape = \"duo\"\nn = 60\nrho_p_over_rho_f = 2.76\nu_m_s = 0.16\n\
         h_if_m = 0.04\nphi0 = 0.3\nanalysed_from_s = 0.6\nanalysed_to_s = 1.3\nh_m = 0.045\n\
         h_over_d = 1.77\nwall_s = 60.0\nsimulated_s = 1.3\n",
    )
    .unwrap();
    let out = fluidbed()
        .args(["reproduce", "--collect", dir.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("Fig. 9 not drawn"), "{stdout}");
    assert!(!dir.join("h_lambda.png").exists());
    common::report_references(&dir.join("report.html"));
    assert!(dir.join("table.csv").is_file());
}
