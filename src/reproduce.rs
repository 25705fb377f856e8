//! `fluidbed reproduce`: the paper's case matrix (Table 3, and Table 4's density variations)
//! run, analysed and set beside the paper's values.
//!
//! Layout of DIR: `plan.toml` (the cases and the `--set` overrides: what `--only` and
//! `--collect` read), `inputs/NAME.toml` (each case file as given), `cases/NAME/` (its run
//! directory, resumable from its checkpoint, plus `metrics.toml`), `table.csv` and the printed
//! tables. Every step is resumable: a case whose run is finished is only analysed again.

use crate::bed_csv::read_bed_csv;
use crate::error::{CliError, CliResult};
use crate::paper_cases::{paper_case, table3_cases};
use crate::waves::{waves_of_run, RunWaveOptions};
use clap::Args;
use fluidbed_sim::case::Case;
use fluidbed_sim::case_file::load_case;
use fluidbed_sim::output::atomic::write_atomic;
use fluidbed_sim::paper;
use fluidbed_tracking::fluidization::{richardson_zaki_of_steady_beds, RichardsonZaki};
use fluidbed_tracking::h_lambda::{draw_h_lambda, CasePoint};
use fluidbed_tracking::report::{Report, Table};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Overrides of `--quick`: two small cases of the matrix, settled in a low insertion region
/// and fluidized for a few tenths of a second on a coarse grid — minutes, for a test.
const QUICK_CASES: [&str; 2] = ["duo150_u0.137", "trio100_u0.137"];
const QUICK_SET: [&str; 8] = [
    "particles.insert_z_max_m=0.2",
    "time.settle_s=0.3",
    "fluid.ramp_s=0.2",
    "time.end_s=0.8",
    "cfd.cells_across=9",
    "time.coupling_interval=200",
    "output.vtk=false",
    "output.checkpoint_s=0.2",
];

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Output directory (plan.toml, inputs/, cases/NAME/ run directories, table.csv).
    /// Running again in the same DIR resumes every unfinished case.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Cases to run: names of the embedded paper cases (e.g. duo150_u0.137,
    /// trio200_rho2.50_u0.137) or case files. Default: the 12 cases of Table 3.
    #[arg(long, num_args = 1.., value_name = "CASE")]
    pub cases: Vec<String>,
    /// A minutes-long version: duo150 and trio100 at 0.137 m/s, 0.8 s simulated on a coarse
    /// grid (see `QUICK_SET` in the source); for tests and a first look.
    #[arg(long)]
    pub quick: bool,
    /// Cases run at the same time: with 2 or more, one thread each; with 1, each case takes
    /// `simulate`'s default (the fluid step on a second thread where that is faster).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Override a key of every case (as `simulate --set`), e.g. `--set time.end_s=22`
    /// (the paper: 201 s) or `--set cfd.cells_across=9` (repeatable).
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub set: Vec<String>,
    /// Write DIR/plan.toml and DIR/reproduce.sbatch (a Slurm job array, one resumable case
    /// per task) instead of running; submit with `sbatch DIR/reproduce.sbatch`.
    #[arg(long, value_name = "DIR")]
    pub slurm: Option<PathBuf>,
    /// Gather the metrics of the cases of DIR/plan.toml finished so far into DIR/table.csv
    /// and print the tables.
    #[arg(long, value_name = "DIR")]
    pub collect: Option<PathBuf>,
    /// Run only this case of the plan in --out DIR (what each Slurm task does).
    #[arg(long, value_name = "NAME")]
    pub only: Option<String>,
}

/// What DIR/plan.toml holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Plan {
    cases: Vec<String>,
    set: Vec<String>,
}

/// What one case gave (DIR/cases/NAME/metrics.toml). Lengths in m, velocities in m/s.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CaseMetrics {
    pub name: String,
    pub shape: String,
    pub n: usize,
    pub rho_p_over_rho_f: f64,
    pub u_m_s: f64,
    /// Table 1's U_if for this bed (Al elements only).
    pub u_if_m_s: Option<f64>,
    pub u_over_uif: Option<f64>,
    /// Settled bed at the end of the settling time: height and N V_p / (A h).
    pub h_if_m: Option<f64>,
    pub phi0: Option<f64>,
    /// Fluidized bed, from the ramp's end to the run's end.
    pub analysed_from_s: f64,
    pub analysed_to_s: f64,
    pub h_m: Option<f64>,
    pub h_over_d: Option<f64>,
    pub h_over_hif: Option<f64>,
    pub c_up_over_uif: Option<f64>,
    pub c_down_over_uif: Option<f64>,
    /// c_up and c_down of the grains' top (`waves`' grain_top: the five highest sphere
    /// centres), which moves with the grains where the half-bulk top jumps. Absent from
    /// metrics written before it.
    #[serde(default)]
    pub grain_c_up_over_uif: Option<f64>,
    #[serde(default)]
    pub grain_c_down_over_uif: Option<f64>,
    pub lambda_m: Option<f64>,
    pub lambda_over_d: Option<f64>,
    pub top_frequency_hz: Option<f64>,
    /// Wall time and simulated time of the simulation in this call (a resume counts from its
    /// checkpoint).
    pub wall_s: f64,
    pub simulated_s: f64,
}

pub fn run(a: &ReproduceArgs) -> CliResult {
    if let Some(dir) = &a.collect {
        return collect(dir);
    }
    let (dir, slurm) = match (&a.slurm, &a.out) {
        (Some(s), None) => (s.clone(), true),
        (None, Some(o)) => (o.clone(), false),
        (Some(_), Some(_)) => {
            return Err(CliError::Input(
                "--slurm DIR is the output directory: drop --out".into(),
            ))
        }
        (None, None) => {
            return Err(CliError::Input(
                "--out DIR is required (or --slurm DIR / --collect DIR)".into(),
            ))
        }
    };
    if let Some(name) = &a.only {
        let plan = read_plan(&dir)?;
        if !plan.cases.contains(name) {
            return Err(CliError::Input(format!(
                "--only {name}: not a case of {} (it has {})",
                dir.join("plan.toml").display(),
                plan.cases.join(", ")
            )));
        }
        let m = run_case(&dir, name, &plan.set, false, 0)?;
        println!("{name}: {}", one_line(&m));
        return Ok(());
    }
    let plan = write_plan(&dir, a)?;
    if slurm {
        return write_sbatch(&dir, &plan);
    }
    run_all(&dir, &plan, a.jobs.max(1))?;
    collect(&dir)
}

/// Writes DIR/plan.toml and DIR/inputs/*.toml for the requested cases.
fn write_plan(dir: &Path, a: &ReproduceArgs) -> Result<Plan, CliError> {
    let mut names: Vec<String> = a.cases.clone();
    let mut set: Vec<String> = Vec::new();
    if a.quick {
        if names.is_empty() {
            names = QUICK_CASES.iter().map(|s| s.to_string()).collect();
        }
        set.extend(QUICK_SET.iter().map(|s| s.to_string()));
    }
    if names.is_empty() {
        names = table3_cases().into_iter().map(String::from).collect();
    }
    set.extend(a.set.iter().cloned());
    let inputs = dir.join("inputs");
    std::fs::create_dir_all(&inputs).map_err(|e| fail(&inputs, e))?;
    let mut plan = Plan {
        cases: Vec::new(),
        set,
    };
    for given in names {
        let (name, text) = match paper_case(&given) {
            Some(t) => (given.clone(), t.to_string()),
            None => {
                let path = PathBuf::from(&given);
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    CliError::Input(format!(
                        "--cases {given}: neither an embedded paper case (e.g. duo150_u0.137) nor a readable case file: {e}"
                    ))
                })?;
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().to_string())
                    .unwrap_or_else(|| given.clone());
                (stem, text)
            }
        };
        let input = inputs.join(format!("{name}.toml"));
        write_atomic(&input, text.as_bytes()).map_err(|e| fail(&input, e))?;
        // Check now, so that a bad override fails before anything runs.
        load_case(&input, &plan.set).map_err(|e| CliError::Input(e.to_string()))?;
        if !plan.cases.contains(&name) {
            plan.cases.push(name);
        }
    }
    let path = dir.join("plan.toml");
    let text = toml::to_string_pretty(&plan).map_err(|e| CliError::Failed(e.to_string()))?;
    write_atomic(&path, text.as_bytes()).map_err(|e| fail(&path, e))?;
    Ok(plan)
}

fn read_plan(dir: &Path) -> Result<Plan, CliError> {
    let path = dir.join("plan.toml");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        CliError::Input(format!(
            "{}: cannot read ({e}); run `fluidbed reproduce --out DIR` or `--slurm DIR` first",
            path.display()
        ))
    })?;
    toml::from_str(&text)
        .map_err(|e| CliError::Input(format!("{}: not a reproduce plan: {e}", path.display())))
}

/// Runs every case of the plan, `jobs` at a time, a line per case.
fn run_all(dir: &Path, plan: &Plan, jobs: usize) -> CliResult {
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let total = plan.cases.len();
    let quiet = jobs > 1;
    // Several cases at once: one thread each (0: `simulate`'s default).
    let threads = if jobs > 1 { 1 } else { 0 };
    std::thread::scope(|s| {
        for _ in 0..jobs.min(total) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(name) = plan.cases.get(i) else {
                    break;
                };
                println!("[{}/{total}] {name}: running", i + 1);
                match run_case(dir, name, &plan.set, quiet, threads) {
                    Ok(m) => println!("[{}/{total}] {name}: {}", i + 1, one_line(&m)),
                    Err(e) => {
                        println!("[{}/{total}] {name}: failed: {e}", i + 1);
                        if let Ok(mut f) = failures.lock() {
                            f.push(format!("{name}: {e}"));
                        }
                    }
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap_or_default();
    if failures.is_empty() {
        Ok(())
    } else {
        Err(CliError::Failed(format!(
            "{} of {total} cases failed (run again to resume them):\n  {}",
            failures.len(),
            failures.join("\n  ")
        )))
    }
}

/// Runs (or resumes) one case with `threads` (as `simulate --threads`) and analyses it;
/// writes DIR/cases/NAME/metrics.toml.
fn run_case(
    dir: &Path,
    name: &str,
    set: &[String],
    quiet: bool,
    threads: usize,
) -> Result<CaseMetrics, CliError> {
    let input = dir.join("inputs").join(format!("{name}.toml"));
    let target = load_case(&input, set).map_err(|e| CliError::Input(e.to_string()))?;
    let run = dir.join("cases").join(name);
    let s = |p: &Path| p.to_string_lossy().to_string();
    let mut words: Vec<String>;
    let mut from_s = 0.0;
    if run.join("case.toml").exists() {
        if let Ok(Some(t)) = fluidbed_sim::checkpoint::saved_time_s(&run) {
            from_s = t;
        }
        words = vec!["simulate".into(), "--resume".into(), s(&run)];
        words.push("--set".into());
        words.push(format!("time.end_s={}", target.time.end_s));
    } else {
        words = vec!["simulate".into(), s(&input), "--out".into(), s(&run)];
        words.push("--force".into());
        for kv in set {
            words.push("--set".into());
            words.push(kv.clone());
        }
    }
    if quiet {
        words.push("--quiet".into());
    }
    words.push("--threads".into());
    words.push(threads.to_string());
    let start = Instant::now();
    crate::run_words(&words)?;
    let wall_s = start.elapsed().as_secs_f64();
    let mut m = analyse(&run, &target)?;
    m.name = name.to_string();
    m.wall_s = wall_s;
    m.simulated_s = (target.time.end_s - from_s).max(0.0);
    let path = run.join("metrics.toml");
    let text = toml::to_string_pretty(&m).map_err(|e| CliError::Failed(e.to_string()))?;
    write_atomic(&path, text.as_bytes()).map_err(|e| fail(&path, e))?;
    Ok(m)
}

/// The metrics of a finished run of `case`.
pub fn analyse(run: &Path, case: &Case) -> Result<CaseMetrics, CliError> {
    let p = &case.particles;
    // Compared with the paper's rows of the same element (a bent trio with its trios).
    let shape = p.shape.paper_element().to_string();
    let rho_ratio = p.density / case.fluid.density;
    // Table 1 is for the aluminium elements: other densities have their own U_if.
    let table1 = paper::table1_row(&shape, p.count).filter(|_| aluminium(rho_ratio));
    let u_if = table1.as_ref().map(|r| r.u_if_m_s);
    let u = case.fluid.superficial_velocity_m_s;
    let d_pipe = case.pipe.diameter_m;
    let (h_if, phi0) = settled_bed(run, case.time.settle_s)?;
    let w = waves_of_run(
        run,
        &RunWaveOptions {
            quiet: true,
            ..RunWaveOptions::default()
        },
    )?;
    let sm = &w.summary;
    let h = sm.mean_height_m.is_finite().then_some(sm.mean_height_m);
    let per_uif = |c: Option<f64>| c.zip(u_if).map(|(c, ui)| c / ui);
    Ok(CaseMetrics {
        name: case.name.clone(),
        shape,
        n: p.count,
        rho_p_over_rho_f: rho_ratio,
        u_m_s: u,
        u_if_m_s: u_if,
        u_over_uif: u_if.map(|ui| u / ui),
        h_if_m: h_if,
        phi0,
        analysed_from_s: w.field.times_s.first().copied().unwrap_or(f64::NAN),
        analysed_to_s: w.field.times_s.last().copied().unwrap_or(f64::NAN),
        h_m: h,
        h_over_d: h.map(|h| h / d_pipe),
        h_over_hif: h.zip(h_if).map(|(h, hi)| h / hi),
        c_up_over_uif: per_uif(sm.celerities.c_up_m_s),
        c_down_over_uif: per_uif(sm.celerities.c_down_m_s),
        grain_c_up_over_uif: per_uif(w.grain_top.c_up_m_s),
        grain_c_down_over_uif: per_uif(w.grain_top.c_down_m_s),
        lambda_m: sm.lambda_m,
        lambda_over_d: sm.lambda_m.map(|l| l / d_pipe),
        top_frequency_hz: sm.top_frequency_hz,
        wall_s: 0.0,
        simulated_s: 0.0,
    })
}

/// Height and packing fraction of the settled bed: the last bed.csv row at or before the
/// end of settling.
fn settled_bed(run: &Path, settle_s: f64) -> Result<(Option<f64>, Option<f64>), CliError> {
    let rows = read_bed_csv(run)?;
    let last = rows
        .iter()
        .take_while(|r| r.time_s <= settle_s + 1e-9)
        .last();
    Ok((
        last.map(|r| r.bed_height_m),
        last.map(|r| r.packing_fraction),
    ))
}

fn one_line(m: &CaseMetrics) -> String {
    let f = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.2}"));
    let rate = if m.simulated_s > 0.0 {
        format!(", {:.0} s wall per simulated s", m.wall_s / m.simulated_s)
    } else {
        String::new()
    };
    format!(
        "H/D {}, c_up/U_if {}, c_down/U_if {}, λ/D {}, top {} Hz ({:.0} s wall{rate})",
        f(m.h_over_d),
        f(m.c_up_over_uif),
        f(m.c_down_over_uif),
        f(m.lambda_over_d),
        f(m.top_frequency_hz),
        m.wall_s
    )
}

/// One line of the side-by-side table.
#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    pub table: &'static str,
    pub case: String,
    pub quantity: &'static str,
    pub ours: Option<f64>,
    pub paper_num: Option<f64>,
    pub paper_exp: Option<f64>,
}

impl TableRow {
    fn rel(ours: Option<f64>, paper: Option<f64>) -> Option<f64> {
        ours.zip(paper).map(|(o, p)| (o - p) / p.abs())
    }

    /// The row as printed and in report.html: case, quantity, ours, Num, Exp, vs Num, vs Exp.
    fn cells(&self) -> [String; 7] {
        let f = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3}"));
        let pc = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{:+.0} %", 100.0 * v));
        [
            self.case.clone(),
            self.quantity.to_string(),
            f(self.ours),
            f(self.paper_num),
            f(self.paper_exp),
            pc(Self::rel(self.ours, self.paper_num)),
            pc(Self::rel(self.ours, self.paper_exp)),
        ]
    }
}

/// The paper's tables as printed and in report.html: (table id, title).
const TABLES: [(&str, &str); 3] = [
    ("1", "Table 1 — settled beds (paper: experiment)"),
    (
        "3",
        "Table 3 — fluidized beds (RZ: Richardson–Zaki U = U_t ε^n through each bed's mean heights; standard n = 2.39)",
    ),
    (
        "4",
        "Table 4 — density variations (paper values only in Fig. 9)",
    ),
];

/// The rows of Tables 1, 3 and 4 for the cases in `metrics`.
pub fn table_rows(metrics: &[CaseMetrics]) -> Vec<TableRow> {
    let t1 = paper::table1();
    let t3 = paper::table3();
    let mut rows = Vec::new();
    let mut row = |table, case: &str, quantity, ours, num, exp| {
        rows.push(TableRow {
            table,
            case: case.to_string(),
            quantity,
            ours,
            paper_num: num,
            paper_exp: exp,
        })
    };
    for m in metrics {
        let al = aluminium(m.rho_p_over_rho_f);
        let p1 = t1.iter().find(|r| al && r.shape == m.shape && r.n == m.n);
        row(
            "1",
            &m.name,
            "h_if (m)",
            m.h_if_m,
            None,
            p1.map(|r| r.h_if_m),
        );
        row("1", &m.name, "phi0", m.phi0, None, p1.map(|r| r.phi0));
        if in_table3(m) {
            let pick = |source: &str| table3_row(&t3, m, source).cloned();
            let (num, exp) = (pick("num"), pick("exp"));
            let q = |f: fn(&paper::Table3Row) -> f64| (num.as_ref().map(f), exp.as_ref().map(f));
            let (n, e) = q(|r| r.u_over_uif);
            row("3", &m.name, "U/U_if", m.u_over_uif, n, e);
            let (n, e) = q(|r| r.h_over_d);
            row("3", &m.name, "H/D", m.h_over_d, n, e);
            let (n, e) = q(|r| r.c_up_over_uif);
            row("3", &m.name, "c_up/U_if", m.c_up_over_uif, n, e);
            let up = m.grain_c_up_over_uif;
            row("3", &m.name, "c_up/U_if (grain top)", up, n, e);
            let (n, e) = q(|r| r.c_down_over_uif);
            row("3", &m.name, "c_down/U_if", m.c_down_over_uif, n, e);
            let down = m.grain_c_down_over_uif;
            row("3", &m.name, "c_down/U_if (grain top)", down, n, e);
            let (n, e) = q(|r| r.lambda_over_d);
            row("3", &m.name, "lambda/D", m.lambda_over_d, n, e);
        } else {
            // Table 4 lists the cases; the paper gives their values only as Fig. 9 points.
            row("4", &m.name, "H/h_if", m.h_over_hif, None, None);
            row("4", &m.name, "lambda/D", m.lambda_over_d, None, None);
        }
    }
    rows.extend(richardson_zaki_rows(metrics, &t3));
    rows
}

/// Whether a case is one of Table 3's: the paper's aluminium elements at one of its velocities.
fn in_table3(m: &CaseMetrics) -> bool {
    aluminium(m.rho_p_over_rho_f) && m.name.contains("_u") && !m.name.contains("_rho")
}

/// Whether a density ratio ρ_p/ρ_f is the paper's aluminium in water (2.76), the elements of
/// Tables 1 and 3.
fn aluminium(rho_p_over_rho_f: f64) -> bool {
    (rho_p_over_rho_f - 2.76).abs() < 0.01
}

/// The Table 3 row (`source` "num" or "exp") of the same bed at the nearest U/U_if (the
/// paper rounds to 0.1).
fn table3_row<'a>(
    t3: &'a [paper::Table3Row],
    m: &CaseMetrics,
    source: &str,
) -> Option<&'a paper::Table3Row> {
    let x = m.u_over_uif?;
    t3.iter()
        .filter(|r| r.source == source && r.shape == m.shape && r.n == m.n)
        .min_by(|a, b| {
            (a.u_over_uif - x)
                .abs()
                .total_cmp(&(b.u_over_uif - x).abs())
        })
        .filter(|r| (r.u_over_uif - x).abs() < 0.11)
}

/// A bed counts as expanded in the Richardson–Zaki fit when its mean height is at least
/// this multiple of its settled one (a wedged bed's velocity says nothing of the law).
const RZ_MIN_EXPANSION: f64 = 1.15;

/// Per bed run at two or more of Table 3's velocities: the Richardson–Zaki exponent n of
/// U = U_t ε^n through the mean bed heights (ε = 1 − N V_p / (A H), with N V_p / A = φ0 h_if
/// of the settled bed), ours beside the same fit through the paper's Num and Exp heights at
/// the same velocities. The standard value for Re_t > 500 is 2.39 (issue 3).
fn richardson_zaki_rows(metrics: &[CaseMetrics], t3: &[paper::Table3Row]) -> Vec<TableRow> {
    let mut beds: Vec<(&str, usize)> = metrics
        .iter()
        .filter(|m| in_table3(m))
        .map(|m| (m.shape.as_str(), m.n))
        .collect();
    beds.sort();
    beds.dedup();
    let mut rows = Vec::new();
    for (shape, n) in beds {
        let expanded: Vec<&CaseMetrics> = metrics
            .iter()
            .filter(|m| in_table3(m) && m.shape == shape && m.n == n)
            .filter(|m| m.h_over_hif.is_some_and(|x| x >= RZ_MIN_EXPANSION))
            .collect();
        // Solid volume per pipe area (m) and D (m), from our settled and fluidized beds.
        let Some((solid_m, d_pipe)) = expanded.iter().find_map(|m| {
            let solid = m.phi0? * m.h_if_m?;
            Some((solid, m.h_m? / m.h_over_d?))
        }) else {
            continue;
        };
        let eps = |h: f64| 1.0 - solid_m / h;
        let fit = |pts: Vec<(f64, f64)>| {
            (pts.len() == expanded.len())
                .then(|| richardson_zaki_of_steady_beds(&pts))
                .flatten()
        };
        let ours = fit(expanded
            .iter()
            .filter_map(|m| Some((m.u_m_s, eps(m.h_m?))))
            .collect());
        let Some(ours) = ours else {
            continue;
        };
        let paper_fit = |source: &str| {
            fit(expanded
                .iter()
                .filter_map(|m| {
                    let r = table3_row(t3, m, source)?;
                    Some((r.u_over_uif * m.u_if_m_s?, eps(r.h_over_d * d_pipe)))
                })
                .collect())
        };
        let (num, exp) = (paper_fit("num"), paper_fit("exp"));
        let case = format!("{shape}{n} ({} velocities)", expanded.len());
        let mut push = |quantity, f: fn(&RichardsonZaki) -> f64| {
            rows.push(TableRow {
                table: "3",
                case: case.clone(),
                quantity,
                ours: Some(f(&ours)),
                paper_num: num.as_ref().map(f),
                paper_exp: exp.as_ref().map(f),
            })
        };
        push("RZ n", |r| r.n);
        push("RZ U_t (m/s)", |r| r.u_t_m_s);
    }
    rows
}

/// DIR/table.csv and the printed tables from the metrics found under DIR/cases.
fn collect(dir: &Path) -> CliResult {
    let plan = read_plan(dir)?;
    let mut metrics = Vec::new();
    let mut missing = Vec::new();
    for name in &plan.cases {
        let path = dir.join("cases").join(name).join("metrics.toml");
        match std::fs::read_to_string(&path) {
            Ok(t) => metrics.push(toml::from_str::<CaseMetrics>(&t).map_err(|e| {
                CliError::Input(format!("{}: not a metrics file: {e}", path.display()))
            })?),
            Err(_) => missing.push(name.clone()),
        }
    }
    let rows = table_rows(&metrics);
    let path = dir.join("table.csv");
    write_atomic(&path, table_csv(&rows).as_bytes()).map_err(|e| fail(&path, e))?;
    print!("{}", table_text(&rows));
    let (ours, paper_pts) = h_lambda_points(&metrics);
    let figure = dir.join(H_LAMBDA_FILE);
    // Fig. 9 needs U/U_if, which only the paper's own beds have (Table 1's U_if).
    let drawn = !ours.is_empty();
    if drawn {
        draw_h_lambda(&ours, &paper_pts, &figure).map_err(CliError::Failed)?;
    } else {
        println!(
            "Fig. 9 not drawn: no case has a U/U_if (Table 1 gives U_if for the paper's beds only)"
        );
    }
    let page = write_report(dir, &rows, &metrics, drawn)?;
    if drawn {
        println!("{} and {}", figure.display(), page.display());
    } else {
        println!("{}", page.display());
    }
    for m in &metrics {
        if m.simulated_s > 0.0 {
            println!(
                "{}: {:.1} s simulated in {:.0} s wall ({:.0} s wall per simulated s)",
                m.name,
                m.simulated_s,
                m.wall_s,
                m.wall_s / m.simulated_s
            );
        }
    }
    if !missing.is_empty() {
        println!("not finished yet: {}", missing.join(", "));
    }
    println!("{} ({} cases)", path.display(), metrics.len());
    Ok(())
}

/// Fig. 9 of the paper for the cases run: H, H/h_if, λ, λ/D against U/U_if.
const H_LAMBDA_FILE: &str = "h_lambda.png";

/// Our points (one per case with a U/U_if) and the paper's Table 3 Num points of the same
/// beds (H = H/D · D, H/h_if with Table 1's h_if).
fn h_lambda_points(metrics: &[CaseMetrics]) -> (Vec<CasePoint>, Vec<CasePoint>) {
    let d = fluidbed_sim::case::Case::default().pipe.diameter_m;
    let nan = f64::NAN;
    let ours: Vec<CasePoint> = metrics
        .iter()
        .filter_map(|m| {
            Some(CasePoint {
                label: m.name.clone(),
                u_over_uif: m.u_over_uif?,
                h_m: m.h_m.unwrap_or(nan),
                h_over_hif: m.h_over_hif.unwrap_or(nan),
                lambda_m: m.lambda_m.unwrap_or(nan),
                lambda_over_d: m.lambda_over_d.unwrap_or(nan),
            })
        })
        .collect();
    let t1 = paper::table1();
    let mut paper_pts = Vec::new();
    for r in paper::table3().iter().filter(|r| r.source == "num") {
        let ran = metrics.iter().any(|m| m.shape == r.shape && m.n == r.n);
        let h_if = t1.iter().find(|t| t.shape == r.shape && t.n == r.n);
        if let (true, Some(h_if)) = (ran, h_if) {
            paper_pts.push(CasePoint {
                label: format!("{}{} paper", r.shape, r.n),
                u_over_uif: r.u_over_uif,
                h_m: r.h_over_d * d,
                h_over_hif: r.h_over_d * d / h_if.h_if_m,
                lambda_m: r.lambda_over_d * d,
                lambda_over_d: r.lambda_over_d,
            });
        }
    }
    (ours, paper_pts)
}

/// DIR/report.html: the tables beside the paper, the H/λ figure, wall times.
fn write_report(
    dir: &Path,
    rows: &[TableRow],
    metrics: &[CaseMetrics],
    with_figure: bool,
) -> Result<PathBuf, CliError> {
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let mut r = Report::new("fluidbed reproduce", &command, env!("CARGO_PKG_VERSION"));
    for (table, title) in TABLES {
        let mut t = Table::new(
            title,
            &[
                "case",
                "quantity",
                "ours",
                "paper Num",
                "paper Exp",
                "vs Num",
                "vs Exp",
            ],
        );
        let mut any = false;
        for row in rows.iter().filter(|x| x.table == table) {
            any = true;
            t.row(row.cells().to_vec());
        }
        if any {
            r.section(title).table(t);
        }
    }
    if with_figure {
        r.section("Bed height and plug length against U/U_if (the paper's Fig. 9)")
            .paragraph(
                "Filled: this run's cases; open: the paper's Table 3 Num values of the same beds.",
            )
            .figure(H_LAMBDA_FILE, "H, H/h_if, λ and λ/D against U/U_if");
    }
    let mut t = Table::new(
        "cost",
        &["case", "simulated s", "wall s", "wall s per simulated s"],
    );
    for m in metrics {
        let per = (m.simulated_s > 0.0).then(|| m.wall_s / m.simulated_s);
        t.row(vec![
            m.name.clone(),
            format!("{:.2}", m.simulated_s),
            format!("{:.0}", m.wall_s),
            per.map_or("—".into(), |v| format!("{v:.0}")),
        ]);
    }
    r.section("Cost of the last call").table(t);
    let page = dir.join("report.html");
    r.write(&page).map_err(CliError::Failed)?;
    Ok(page)
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| format!("{v}"))
}

fn table_csv(rows: &[TableRow]) -> String {
    let mut s = String::from(
        "table,case,quantity,ours,paper_num,paper_exp,rel_err_vs_num,rel_err_vs_exp\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            r.table,
            r.case,
            r.quantity,
            opt(r.ours),
            opt(r.paper_num),
            opt(r.paper_exp),
            opt(TableRow::rel(r.ours, r.paper_num)),
            opt(TableRow::rel(r.ours, r.paper_exp)),
        ));
    }
    s
}

/// The tables as text: one line per case and quantity, ours beside the paper's Num and Exp.
pub fn table_text(rows: &[TableRow]) -> String {
    let mut s = String::new();
    for (table, title) in TABLES {
        let rs: Vec<&TableRow> = rows.iter().filter(|r| r.table == table).collect();
        if rs.is_empty() {
            continue;
        }
        s.push_str(&format!("\n{title}\n"));
        s.push_str(&format!(
            "{:<24} {:<12} {:>9} {:>9} {:>9} {:>8} {:>8}\n",
            "case", "quantity", "ours", "num", "exp", "vs num", "vs exp"
        ));
        for r in rs {
            let [case, quantity, ours, num, exp, vs_num, vs_exp] = r.cells();
            s.push_str(&format!(
                "{case:<24} {quantity:<12} {ours:>9} {num:>9} {exp:>9} {vs_num:>8} {vs_exp:>8}\n"
            ));
        }
    }
    s
}

/// DIR/reproduce.sbatch: a job array over the plan's cases, each task resumable.
fn write_sbatch(dir: &Path, plan: &Plan) -> CliResult {
    let exe = std::env::current_exe().map_err(|e| CliError::Failed(e.to_string()))?;
    let abs = std::path::absolute(dir).map_err(|e| fail(dir, e))?;
    let logs = abs.join("slurm");
    std::fs::create_dir_all(&logs).map_err(|e| fail(&logs, e))?;
    let quote = |p: &Path| format!("'{}'", p.to_string_lossy().replace('\'', r"'\''"));
    let cases = plan
        .cases
        .iter()
        .map(|c| format!("'{c}'"))
        .collect::<Vec<_>>()
        .join(" ");
    let script = format!(
        "#!/bin/bash\n\
         # fluidbed reproduce: one case per array task; a task that is killed or requeued\n\
         # resumes its case from the last checkpoint. Gather with:\n\
         #   {exe} reproduce --collect {dir}\n\
         #SBATCH --job-name=fluidbed-reproduce\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --requeue\n\
         #SBATCH --output={logs}/%A_%a.out\n\
         set -euo pipefail\n\
         CASES=({cases})\n\
         exec {exe} reproduce --out {dir} --only \"${{CASES[$SLURM_ARRAY_TASK_ID]}}\"\n",
        exe = quote(&exe),
        dir = quote(&abs),
        last = plan.cases.len().saturating_sub(1),
        logs = logs.to_string_lossy(),
    );
    let path = abs.join("reproduce.sbatch");
    write_atomic(&path, script.as_bytes()).map_err(|e| fail(&path, e))?;
    println!(
        "{}: {} tasks; submit with `sbatch {}`, then `fluidbed reproduce --collect {}`",
        path.display(),
        plan.cases.len(),
        path.display(),
        abs.display()
    );
    Ok(())
}

fn fail(path: &Path, e: std::io::Error) -> CliError {
    CliError::Failed(format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A duo300 case at U/U_if `x` whose mean height follows U = 0.3 ε^2.39, settled at
    /// φ0 = 0.46 (h_if from the 600 spheres' volume over the pipe's cross-section).
    fn duo300(x: f64) -> CaseMetrics {
        let (u_if, phi0, d) = (0.104, 0.46, 0.0254);
        let solid_m = 600.0 * 0.0048f64.powi(3) / 6.0 / (0.25 * d * d);
        let h_if = solid_m / phi0;
        let u = x * u_if;
        let eps = (u / 0.3).powf(1.0 / 2.39);
        let h = phi0 * h_if / (1.0 - eps);
        CaseMetrics {
            name: format!("duo300_u{u:.3}"),
            shape: "duo".into(),
            n: 300,
            rho_p_over_rho_f: 2.76,
            u_m_s: u,
            u_if_m_s: Some(u_if),
            u_over_uif: Some(x),
            h_if_m: Some(h_if),
            phi0: Some(phi0),
            h_m: Some(h),
            h_over_d: Some(h / d),
            h_over_hif: Some(h / h_if),
            ..CaseMetrics::default()
        }
    }

    #[test]
    fn richardson_zaki_rows_fit_each_bed_and_the_papers_heights() {
        let rows = table_rows(&[duo300(1.3), duo300(1.6), duo300(1.8)]);
        let find = |q: &str| rows.iter().find(|r| r.quantity == q).unwrap();
        let n = find("RZ n");
        assert_eq!(n.case, "duo300 (3 velocities)");
        // Ours on the law to 1e-9; the paper's own duo300 heights (Num 10.1, 12.6, 15.9 D;
        // Exp 8.8, 10.4, 12.8 D) through the same solid height give n = 2.62 and 2.52 (± 0.01).
        assert!((n.ours.unwrap() - 2.39).abs() < 1e-9, "{n:?}");
        assert!((n.paper_num.unwrap() - 2.62).abs() < 0.01, "{n:?}");
        assert!((n.paper_exp.unwrap() - 2.52).abs() < 0.01, "{n:?}");
        assert!((find("RZ U_t (m/s)").ours.unwrap() - 0.3).abs() < 1e-9);
        // One bed is no fit; a wedged bed (H = h_if) is left out of it.
        assert!(table_rows(&[duo300(1.3)])
            .iter()
            .all(|r| r.quantity != "RZ n"));
        let mut wedged = duo300(1.8);
        wedged.h_m = wedged.h_if_m;
        wedged.h_over_hif = Some(1.0);
        let rows = table_rows(&[duo300(1.3), duo300(1.6), wedged]);
        assert_eq!(
            rows.iter().find(|r| r.quantity == "RZ n").unwrap().case,
            "duo300 (2 velocities)"
        );
    }
}
