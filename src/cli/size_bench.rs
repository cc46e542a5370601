//! `coalition size-bench`: the solve's time over the fleet sizes, as a
//! Markdown report. The cases are generated fleets (200 robots D 2, 500 D 3,
//! 1,000 D 4, 2,000 D 6, 5,000 D 10, 10,000 D 20, 20,000 D 30), each solved
//! with the default parameters by `coalition solve FILE --json` of this
//! binary (`--front answer` unless told otherwise) and, with `--old`, of
//! another binary, the two alternated case by case in one run (the one that
//! goes first alternates too). The time is the solve's own `seconds` (filter,
//! search, ranking; not the process or the file). The checks: the slowest
//! case of every size against the median 10,000-robot case of the same
//! binary, the cases beyond 3 times their size's median, the 10,000-robot
//! medians of the two binaries, and whether both selected the same
//! coalition. `--quality` adds the mixed-weight check: with weights time
//! 0.5, cost 0.5 the selected coalition against PROMETHEE II's pick from the
//! exact front (1,000 and 2,000 robots, seeds 1-10).
use super::files::write_json;
use super::CliError;
use crate::core::generate::generate;
use crate::core::model::CriteriaWeights;
use crate::core::pareto::Point;
use crate::core::promethee::net_flows_range_vshape;
use crate::core::solve::{self, Algorithm, FrontMode, SolverConfig};
use clap::Args;
use serde_json::Value;
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Arguments of `size-bench`.
#[derive(Debug, Args)]
pub struct SizeBenchArgs {
    /// Another `coalition` binary to alternate with (its default solve).
    #[arg(long)]
    pub old: Option<PathBuf>,
    /// Seeds 1..=SEEDS of every size.
    #[arg(long, default_value_t = 5)]
    pub seeds: u64,
    /// The front mode of this binary's solves.
    #[arg(long, default_value = "answer")]
    pub front: FrontMode,
    /// Also run the mixed-weight quality check (exact fronts: minutes).
    #[arg(long)]
    pub quality: bool,
    /// Where the generated scenarios go.
    #[arg(long, default_value = "/tmp/coalition-size-bench")]
    pub dir: PathBuf,
    /// Also write the report here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The sizes and their demand.
pub const SIZES: [(usize, u32); 7] = [
    (200, 2),
    (500, 3),
    (1_000, 4),
    (2_000, 6),
    (5_000, 10),
    (10_000, 20),
    (20_000, 30),
];

/// A slowest case may take this many times the median 10,000-robot case.
const SLOWEST_OVER_10K: f64 = 1.5;

/// A case beyond this many times its size's median is an outlier.
const OUTLIER: f64 = 3.0;

/// One solve's result as its front file gives it.
#[derive(Debug, Clone, PartialEq)]
struct Run {
    seconds: f64,
    robots: Vec<String>,
    point: Point,
    front: usize,
}

/// One case: its size, seed, and the runs of this binary and the old one.
struct Case {
    robots: usize,
    seed: u64,
    new: Run,
    old: Option<Run>,
}

/// Runs `program solve file --json extra...` and reads its answer.
fn run_solve(program: &Path, file: &Path, extra: &[&str]) -> Result<Run, CliError> {
    let fail = |why: String| CliError::Read {
        path: program.to_path_buf(),
        source: std::io::Error::other(why),
    };
    let out = Command::new(program)
        .arg("solve")
        .arg(file)
        .arg("--json")
        .args(extra)
        .output()
        .map_err(|e| fail(e.to_string()))?;
    if !out.status.success() {
        return Err(fail(format!(
            "solve {} failed: {}",
            file.display(),
            String::from_utf8_lossy(&out.stderr)
        )));
    }
    let v: Value = serde_json::from_slice(&out.stdout)?;
    let sel = &v["selected"];
    let num = |x: &Value| x.as_f64().unwrap_or(f64::NAN);
    let robots = (sel["robots"].as_array().into_iter().flatten())
        .filter_map(|r| r.as_str().map(str::to_string))
        .collect();
    Ok(Run {
        seconds: num(&v["seconds"]),
        robots,
        point: [
            num(&sel["time"]),
            num(&sel["cost"]),
            num(&sel["robot_count"]),
        ],
        front: v["front"].as_array().map_or(0, Vec::len),
    })
}

/// Writes every case's scenario into `dir`; their paths, in case order.
fn scenarios(dir: &Path, seeds: u64) -> Result<Vec<(usize, u64, PathBuf)>, CliError> {
    std::fs::create_dir_all(dir).map_err(|source| CliError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut files = Vec::new();
    for (robots, demand) in SIZES {
        for seed in 1..=seeds {
            let path = dir.join(format!("r{robots}_d{demand}_s{seed}.json"));
            write_json(&path, &generate(robots, seed, demand))?;
            files.push((robots, seed, path));
        }
    }
    Ok(files)
}

/// Every case, this binary and the old one alternated (the first of the
/// two alternating from case to case).
fn run_cases(args: &SizeBenchArgs) -> Result<Vec<Case>, CliError> {
    let me = std::env::current_exe().map_err(|source| CliError::Read {
        path: PathBuf::from("coalition"),
        source,
    })?;
    let mode = args.front.to_string();
    let extra = ["--front", mode.as_str()];
    let mut cases = Vec::new();
    for (k, (robots, seed, file)) in scenarios(&args.dir, args.seeds)?.into_iter().enumerate() {
        let old_first = k % 2 == 1;
        let mut old = None;
        if let (Some(bin), true) = (&args.old, old_first) {
            old = Some(run_solve(bin, &file, &[])?);
        }
        let new = run_solve(&me, &file, &extra)?;
        if let (Some(bin), false) = (&args.old, old_first) {
            old = Some(run_solve(bin, &file, &[])?);
        }
        eprintln!(
            "size-bench: {robots} robots seed {seed}: {:.4} s",
            new.seconds
        );
        cases.push(Case {
            robots,
            seed,
            new,
            old,
        });
    }
    Ok(cases)
}

/// The median of `xs` (NaN when empty).
fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    match xs.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => xs[n / 2],
        n => (xs[n / 2 - 1] + xs[n / 2]) / 2.0,
    }
}

/// The seconds of one binary's runs of `robots`.
fn times(cases: &[Case], robots: usize, old: bool) -> Vec<f64> {
    cases
        .iter()
        .filter(|c| c.robots == robots)
        .filter_map(|c| if old { c.old.as_ref() } else { Some(&c.new) })
        .map(|r| r.seconds)
        .collect()
}

/// The table of one binary: per size, the median, least and slowest case,
/// the slowest over the 10,000-robot median, the outliers; and whether every
/// slowest case is within [`SLOWEST_OVER_10K`].
fn size_table(cases: &[Case], old: bool, report: &mut String) -> bool {
    let base = median(times(cases, 10_000, old));
    let mut ok = true;
    report.push_str("| robots | median (ms) | least | slowest | slowest / median at 10,000 | cases beyond 3x their size's median |\n| ---: | ---: | ---: | ---: | ---: | --- |\n");
    for (robots, _) in SIZES {
        let t = times(cases, robots, old);
        let m = median(t.clone());
        let least = t.iter().copied().fold(f64::INFINITY, f64::min);
        let most = t.iter().copied().fold(0.0, f64::max);
        ok &= most <= SLOWEST_OVER_10K * base;
        let outliers: Vec<String> = (cases.iter().filter(|c| c.robots == robots))
            .filter_map(|c| {
                let s = if old { c.old.as_ref()? } else { &c.new }.seconds;
                (s > OUTLIER * m).then(|| format!("seed {} ({:.1} ms)", c.seed, s * 1e3))
            })
            .collect();
        let _ = writeln!(
            report,
            "| {robots} | {:.1} | {:.1} | {:.1} | {:.2} | {} |",
            m * 1e3,
            least * 1e3,
            most * 1e3,
            most / base,
            if outliers.is_empty() {
                "none".to_string()
            } else {
                outliers.join(", ")
            }
        );
    }
    ok
}

/// Every case's seconds and selection, old against new.
fn case_table(cases: &[Case], report: &mut String) {
    report.push_str("\n| robots | seed | new (ms) | old (ms) | new front | old front | same coalition | new time, cost | old time, cost |\n| ---: | ---: | ---: | ---: | ---: | ---: | --- | --- | --- |\n");
    for c in cases {
        let (old_ms, old_front, same, old_point) = match &c.old {
            Some(o) => (
                format!("{:.1}", o.seconds * 1e3),
                o.front.to_string(),
                if o.robots == c.new.robots {
                    "yes"
                } else {
                    "no"
                },
                format!("{:.3}, {:.2}", o.point[0], o.point[1]),
            ),
            None => ("-".into(), "-".into(), "-", "-".into()),
        };
        let _ = writeln!(
            report,
            "| {} | {} | {:.1} | {old_ms} | {} | {old_front} | {same} | {:.3}, {:.2} | {old_point} |",
            c.robots,
            c.seed,
            c.new.seconds * 1e3,
            c.new.front,
            c.new.point[0],
            c.new.point[1]
        );
    }
}

/// The timing report and its verdicts.
fn timing_report(args: &SizeBenchArgs, cases: &[Case]) -> String {
    let mut r = String::new();
    let _ = writeln!(r, "## This binary (`solve --front {}`)\n", args.front);
    let ok = size_table(cases, false, &mut r);
    let _ = writeln!(
        r,
        "\nEvery size's slowest case within {SLOWEST_OVER_10K} x the median 10,000-robot case: {}",
        if ok { "yes" } else { "NO" }
    );
    if let Some(old) = &args.old {
        let _ = writeln!(
            r,
            "\n## The old binary (`{}`, its default solve)\n",
            old.display()
        );
        let old_ok = size_table(cases, true, &mut r);
        let _ = writeln!(
            r,
            "\nEvery size's slowest case within {SLOWEST_OVER_10K} x its median 10,000-robot case: {}",
            if old_ok { "yes" } else { "no" }
        );
        let (n, o) = (
            median(times(cases, 10_000, false)),
            median(times(cases, 10_000, true)),
        );
        let same = cases
            .iter()
            .filter(|c| c.old.as_ref().is_some_and(|o| o.robots == c.new.robots));
        let _ = writeln!(
            r,
            "\nMedian 10,000-robot case: new {:.1} ms, old {:.1} ms (new / old {:.2}). Same selected coalition: {} of {} cases.",
            n * 1e3,
            o * 1e3,
            n / o,
            same.count(),
            cases.len()
        );
    }
    case_table(cases, &mut r);
    r
}

/// The mixed-weight check of one case: PROMETHEE II's pick from the exact
/// front, and this binary's selection (mode `front`) under weights time 0.5,
/// cost 0.5; `(same coalition, net flow of the pick minus the selection's
/// among the exact front and the selection)`.
fn quality_case(robots: usize, demand: u32, seed: u64, front: FrontMode) -> Option<(bool, f64)> {
    let mut sc = generate(robots, seed, demand);
    sc.task.criteria_weights = CriteriaWeights {
        time: 0.5,
        cost: 0.5,
        robots: 0.0,
    };
    let cfg = SolverConfig {
        front,
        ..SolverConfig::default()
    };
    let got = solve::solve(&sc.robots, &sc.task, &cfg).selected?;
    let exact_cfg = SolverConfig {
        algorithm: Algorithm::Exact,
        ..SolverConfig::default()
    };
    let out = solve::solve(&sc.robots, &sc.task, &exact_cfg);
    let exact = out.selected.clone()?;
    if exact.robots == got.robots {
        return Some((true, 0.0));
    }
    let mut points: Vec<Point> = out.front.iter().map(|c| c.point()).collect();
    points.push(got.point());
    let flows = net_flows_range_vshape(&points, sc.task.criteria_weights.as_array()).ok()?;
    let pick = out.front.iter().position(|c| c.robots == exact.robots)?;
    Some((false, flows[pick] - flows[points.len() - 1]))
}

/// The mixed-weight quality report (see the module docs).
fn quality_report(front: FrontMode) -> String {
    let mut r = String::from("\n## Weights time 0.5, cost 0.5 against the exact front's pick\n\n| robots | seed | same coalition | net flow: pick - selected |\n| ---: | ---: | --- | ---: |\n");
    let (mut same, mut all, mut within) = (0, 0, 0);
    for (robots, demand) in [(1_000, 4), (2_000, 6)] {
        for seed in 1..=10 {
            eprintln!("size-bench: quality {robots} robots seed {seed}");
            let Some((hit, gap)) = quality_case(robots, demand, seed, front) else {
                let _ = writeln!(r, "| {robots} | {seed} | no selection | - |");
                all += 1;
                continue;
            };
            all += 1;
            same += usize::from(hit);
            within += usize::from(!hit && gap <= 0.01);
            let _ = writeln!(
                r,
                "| {robots} | {seed} | {} | {gap:.4} |",
                if hit { "yes" } else { "no" }
            );
        }
    }
    let _ = writeln!(
        r,
        "\nSame coalition as the exact front's pick: {same} of {all}; the others within 0.01 net flow: {within} of {}.",
        all - same
    );
    r
}

/// `coalition size-bench`.
pub fn size_bench_cmd(args: &SizeBenchArgs, stdout: &mut dyn Write) -> Result<(), CliError> {
    let started = std::time::Instant::now();
    let load = || std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let before = load();
    let cases = run_cases(args)?;
    let mut report = format!(
        "# Solve time over the fleet sizes\n\nCommand: `coalition size-bench --seeds {}{}{}` ({} cases, {:.0} s; /proc/loadavg before: {}, after: {}).\n\n",
        args.seeds,
        args.old.as_ref().map_or(String::new(), |o| format!(" --old {}", o.display())),
        if args.quality { " --quality" } else { "" },
        cases.len(),
        started.elapsed().as_secs_f64(),
        before.trim(),
        load().trim()
    );
    report.push_str(&timing_report(args, &cases));
    if args.quality {
        report.push_str(&quality_report(args.front));
    }
    stdout.write_all(report.as_bytes())?;
    if let Some(path) = &args.out {
        std::fs::write(path, &report).map_err(|source| CliError::Write {
            path: path.clone(),
            source,
        })?;
    }
    Ok(())
}
