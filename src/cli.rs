//! The `coalition` command-line tool (the binary in `src/bin/coalition.rs` only
//! calls [`main`]).
//!
//! Commands:
//! - `generate --robots N --seed S [--demand D] [--out F]`: a scenario file
//!   ([`crate::core::generate`]); JSON on stdout without `--out`.
//! - `solve SCENARIO [--algorithm qmopso|nsga2|spea2|exact] [--profile paper|scaled]
//!   [--population P] [--iterations I] [--seed S] [--no-filter] [--time-limit SECONDS]
//!   [--out FRONT] [--json]`: runs [`crate::core::solve::solve`] (`exact`: the exact
//!   front within the thresholds, [`crate::core::exact`]; with `--time-limit` the
//!   front found so far when it runs out, marked `"optimal": false`).
//! - `enumerate SCENARIO [--out FRONT] [--json]`: the true front by exhaustive
//!   enumeration ([`crate::core::enumerate`], at most 22 candidates), selected with
//!   the same rule as `solve` ([`crate::core::solve::finish`]).
//! - `metrics FRONT... [--reference F] [--json]`: the metrics of
//!   [`crate::core::metrics`] for every front file and set coverage for every
//!   ordered pair.
//! - `evaluate --out DIR [--quick] [--seeds N] [--first-seed S]`: the paper's
//!   evaluation and the quality benchmark ([`crate::eval`]): scenarios, every
//!   algorithm and profile, a Markdown report with figures and the raw numbers.
//!
//! - `plan MULTI [--algorithm planner|fcfs] [--time-limit S] [--out PLAN] [--json]`:
//!   several tasks planned together ([`crate::core::multi_task`]); `generate --tasks K`
//!   writes such a scenario; `plan-bench` compares the planners ([`plan::bench`]).
//!
//! Output: a human-readable summary on stdout, the result as JSON with `--json`
//! (for `solve` and `enumerate`: the front file). Progress goes to stderr, only for
//! work that takes more than a second. Errors: one line `error: FILE: PATH: what`
//! on stderr; exit code 2 for bad input (missing, malformed or invalid files, and
//! usage errors), 1 when output cannot be written.
pub mod error;
pub mod files;
pub mod plan;
pub mod size_bench;
pub mod summary;

use crate::core::enumerate::true_front;
use crate::core::exact::ExactLimits;
use crate::core::generate::{generate, DEFAULT_DEMAND};
use crate::core::metrics::{MetricsReport, Point};
use crate::core::model::{Coverage, Scenario};
use crate::core::problem::{filter_robots, FeasibilityWeights, Problem};
use crate::core::solve::{self, Algorithm, Outcome, Profile, SolverConfig, SubTaskSplit};
use crate::eval::map::{write_map, MapInput};
use clap::{Args, Parser, Subcommand};
pub use error::CliError;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::{Duration, Instant};

/// Robot coalition formation for multi-robot task allocation (QMOPSO, NSGA-II,
/// SPEA-II, PROMETHEE II).
#[derive(Debug, Parser)]
#[command(name = "coalition", version, about)]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Generate a random scenario (the paper's setting).
    Generate(GenerateArgs),
    /// Form a coalition for the scenario's task with an optimizer.
    Solve(SolveArgs),
    /// Enumerate the true Pareto front of a small scenario (at most 22 candidates).
    Enumerate(EnumerateArgs),
    /// Compare front files: size, error ratio, spacing, hypervolume, set coverage.
    Metrics(MetricsArgs),
    /// Run the evaluation (paper section V and the quality benchmark) and write a report.
    Evaluate(EvaluateArgs),
    /// Draw a map (SVG) of a scenario's fleet and target, and optionally teams.
    Map(MapArgs),
    /// Plan several tasks together (a multi-task scenario) and write a plan file.
    Plan(plan::PlanArgs),
    /// Benchmark the planners against first come, first served.
    PlanBench(plan::bench::PlanBenchArgs),
    /// Benchmark the default solve over the fleet sizes (200-20,000 robots).
    SizeBench(size_bench::SizeBenchArgs),
}

/// Arguments of `evaluate`.
#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// Output folder: report.md, quality.md, figures/, raw/.
    #[arg(long)]
    pub out: PathBuf,
    /// Smaller sizes, fewer seeds and iterations (the same experiments; for CI).
    #[arg(long)]
    pub quick: bool,
    /// Number of scenario seeds [default: 5, quick: 2].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub seeds: Option<u64>,
    /// First scenario seed.
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
}

/// Arguments of `generate`.
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// Number of robots.
    #[arg(long)]
    pub robots: usize,
    /// Seed (same seed and arguments, same file).
    #[arg(long)]
    pub seed: u64,
    /// Sub-task requirements are uniform integers in 1..=DEMAND per kind.
    #[arg(long, default_value_t = DEFAULT_DEMAND, value_parser = clap::value_parser!(u32).range(1..))]
    pub demand: u32,
    /// Coverage mode written into the task: `subtasks` or `task`.
    #[arg(long, default_value_t = Coverage::Subtasks)]
    pub coverage: Coverage,
    /// Write a multi-task scenario with this many tasks (`"tasks": [...]`).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub tasks: Option<u32>,
    /// With `--tasks`: priorities uniform in 0..LEVELS.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub priority_levels: u32,
    /// With `--tasks`: every task's deadline, seconds.
    #[arg(long, value_parser = parse_seconds)]
    pub deadline: Option<Duration>,
    /// Write the scenario here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Arguments of `solve`.
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The scenario file.
    pub scenario: PathBuf,
    /// qmopso, nsga2, spea2 or exact [default: qmopso].
    #[arg(long)]
    pub algorithm: Option<Algorithm>,
    /// paper or scaled [default: scaled].
    #[arg(long)]
    pub profile: Option<Profile>,
    /// Population (swarm) size [default: 100].
    #[arg(long)]
    pub population: Option<usize>,
    /// Iterations after the initial population [default: 100].
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Seed of the run [default: 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Do not apply the battery filter (every robot is a candidate).
    #[arg(long)]
    pub no_filter: bool,
    /// With `--algorithm exact`: stop after this many seconds and answer with the
    /// front found so far, marked not proven optimal [default: no limit].
    #[arg(long, value_parser = parse_seconds)]
    pub time_limit: Option<Duration>,
    /// Threads of the search; the front is the same for any number [default: the
    /// machine's cores].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// `full`: the whole front; `answer`: only the work the selected
    /// coalition needs, as the node does (docs/model.md) [default: full].
    #[arg(long = "front")]
    pub front_mode: Option<solve::FrontMode>,
    /// Coverage mode, front file, output form.
    #[command(flatten)]
    pub front: FrontArgs,
    /// Also draw a map (SVG) of the fleet, the target and the selected team of
    /// each sub-task.
    #[arg(long)]
    pub map: Option<PathBuf>,
}

/// Arguments of `map`.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// The scenario file (the fleet and the task).
    pub scenario: PathBuf,
    /// The teams: a JSON list of `{"name", "robots", "covered"}` per sub-task
    /// (the `subtasks` of a front file from `solve --out`); none: the fleet
    /// and the target only.
    #[arg(long)]
    pub teams: Option<PathBuf>,
    /// The SVG file to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// The options `solve` and `enumerate` share: the coverage mode and where the
/// front goes.
#[derive(Debug, Args)]
pub struct FrontArgs {
    /// Coverage mode: `subtasks` (every sub-task staffed by its own team) or `task`
    /// (the paper's model) [default: the scenario's `coverage`, else subtasks].
    #[arg(long)]
    pub coverage: Option<Coverage>,
    /// Write the front file here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the front file JSON instead of the summary.
    #[arg(long)]
    pub json: bool,
}

impl FrontArgs {
    /// The scenario file at `path`, in this coverage mode if one is given.
    fn scenario(&self, path: &Path) -> Result<Scenario, CliError> {
        let mut scenario = files::read_scenario(path)?;
        if let Some(c) = self.coverage {
            scenario.task.coverage = c;
        }
        Ok(scenario)
    }

    /// Writes the front file and prints the summary or the JSON.
    fn emit(
        &self,
        outcome: &Outcome,
        fleet: usize,
        stdout: &mut dyn Write,
    ) -> Result<(), CliError> {
        if let Some(path) = &self.out {
            files::write_json(path, outcome)?;
        }
        if self.json {
            stdout.write_all(files::to_json(outcome)?.as_bytes())?;
        } else {
            stdout.write_all(summary::outcome(outcome, fleet).as_bytes())?;
        }
        Ok(())
    }
}

/// Arguments of `enumerate`.
#[derive(Debug, Args)]
pub struct EnumerateArgs {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Coverage mode, front file, output form.
    #[command(flatten)]
    pub front: FrontArgs,
}

/// Arguments of `metrics`.
#[derive(Debug, Args)]
pub struct MetricsArgs {
    /// Front files to compare.
    #[arg(required = true, num_args = 1..)]
    pub fronts: Vec<PathBuf>,
    /// A front file holding the true front (e.g. from `enumerate`); default: the
    /// non-dominated union of the fronts.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `work`; if it takes more than a second, prints `message` on stderr after
/// that second and `done(result, seconds)` at the end.
fn with_progress<T>(
    message: &str,
    done: impl FnOnce(&T, f64) -> String,
    work: impl FnOnce() -> T,
) -> T {
    let start = Instant::now();
    let (tx, rx) = mpsc::channel::<()>();
    std::thread::scope(|scope| {
        let watcher = scope.spawn(move || match rx.recv_timeout(Duration::from_secs(1)) {
            Err(RecvTimeoutError::Timeout) => {
                eprintln!("{message}");
                true
            }
            _ => false,
        });
        let out = work();
        // The watcher may have timed out already; then nobody receives.
        let _ = tx.send(());
        if watcher.join().unwrap_or(false) {
            eprintln!("{}", done(&out, start.elapsed().as_secs_f64()));
        }
        out
    })
}

/// Why a `--time-limit` value is refused.
#[derive(Debug, thiserror::Error)]
pub enum SecondsError {
    /// Not a number.
    #[error("not a number of seconds: {0:?}")]
    NotANumber(String),
    /// Zero, negative, not finite, or 1e9 or more.
    #[error("must be a positive number of seconds below 1e9, got {0}")]
    OutOfRange(String),
}

/// A positive, finite number of seconds.
fn parse_seconds(s: &str) -> Result<Duration, SecondsError> {
    let x: f64 = s.parse().map_err(|_| SecondsError::NotANumber(s.into()))?;
    if x.is_finite() && x > 0.0 && x < 1e9 {
        Ok(Duration::from_secs_f64(x))
    } else {
        Err(SecondsError::OutOfRange(s.into()))
    }
}

fn generate_cmd(args: &GenerateArgs, stdout: &mut dyn Write) -> Result<(), CliError> {
    if let Some(k) = args.tasks {
        return plan::generate_multi_cmd(args, k as usize, stdout);
    }
    let scenario = with_progress(
        &format!("generating {} robots...", args.robots),
        |_, secs| format!("generated in {secs:.2} s"),
        || {
            let mut s = generate(args.robots, args.seed, args.demand);
            s.task.coverage = args.coverage;
            s
        },
    );
    match &args.out {
        Some(path) => files::write_json(path, &scenario),
        None => Ok(stdout.write_all(files::to_json(&scenario)?.as_bytes())?),
    }
}

fn draw_map(
    scenario: &Scenario,
    teams: &[SubTaskSplit],
    title: String,
    path: &Path,
) -> Result<(), CliError> {
    let input = MapInput {
        title,
        robots: &scenario.robots,
        target: scenario.task.target,
        teams,
    };
    write_map(&input, path).map_err(|source| CliError::Map {
        path: path.to_path_buf(),
        source,
    })
}

fn map_cmd(args: &MapArgs, stdout: &mut dyn Write) -> Result<(), CliError> {
    let scenario = files::read_scenario(&args.scenario)?;
    let teams: Vec<SubTaskSplit> = match &args.teams {
        Some(p) => files::read_teams(p)?,
        None => Vec::new(),
    };
    let title = format!(
        "task {} ({} robots)",
        scenario.task.id,
        scenario.robots.len()
    );
    draw_map(&scenario, &teams, title, &args.out)?;
    writeln!(stdout, "map written to {}", args.out.display())?;
    Ok(())
}

/// The solver settings of `solve`'s options (the defaults where not given).
fn solver_config(args: &SolveArgs) -> SolverConfig {
    let defaults = SolverConfig::default();
    SolverConfig {
        algorithm: args.algorithm.unwrap_or(defaults.algorithm),
        profile: args.profile.unwrap_or(defaults.profile),
        population: args.population.unwrap_or(defaults.population),
        iterations: args.iterations.unwrap_or(defaults.iterations),
        seed: args.seed.unwrap_or(defaults.seed),
        filter: !args.no_filter,
        threads: args.threads.map_or(defaults.threads, |t| t as usize),
        front: args.front_mode.unwrap_or(defaults.front),
        exact: ExactLimits {
            time: args.time_limit,
            ..ExactLimits::default()
        },
        ..defaults
    }
}

fn solve_cmd(args: &SolveArgs, stdout: &mut dyn Write) -> Result<(), CliError> {
    let scenario = args.front.scenario(&args.scenario)?;
    let cfg = solver_config(args);
    let what = if cfg.algorithm == Algorithm::Exact {
        "exact: epsilon-constraint sweep of integer programs".to_string()
    } else {
        format!(
            "{} profile, population {}, {} iterations",
            cfg.profile, cfg.population, cfg.iterations
        )
    };
    let outcome = with_progress(
        &format!(
            "solving {} robots with {} ({what})...",
            scenario.robots.len(),
            cfg.algorithm,
        ),
        |o: &Outcome, secs| {
            format!(
                "solved in {secs:.2} s ({} coalitions on the front)",
                o.front.len()
            )
        },
        || solve::solve(&scenario.robots, &scenario.task, &cfg),
    );
    if let Some(path) = &args.map {
        let title = format!(
            "task {}: {} of {} robots selected ({})",
            scenario.task.id,
            outcome.selected.as_ref().map_or(0, |s| s.robot_count),
            scenario.robots.len(),
            outcome.algorithm
        );
        draw_map(&scenario, &outcome.subtasks, title, path)?;
    }
    args.front.emit(&outcome, scenario.robots.len(), stdout)
}

fn enumerate_cmd(args: &EnumerateArgs, stdout: &mut dyn Write) -> Result<(), CliError> {
    let scenario = args.front.scenario(&args.scenario)?;
    let start = Instant::now();
    let robots = &scenario.robots;
    let task = &scenario.task;
    let candidates = filter_robots(robots, task.min_battery);
    let filter_secs = start.elapsed().as_secs_f64();
    let problem = Problem::new(robots, &candidates, task, FeasibilityWeights::default());
    let enumeration = with_progress(
        &format!(
            "enumerating the 2^{} subsets of {} candidates...",
            problem.len(),
            problem.len()
        ),
        |_, secs| format!("enumerated in {secs:.2} s"),
        || true_front(&problem),
    )
    .map_err(|source| CliError::Enumerate {
        path: args.scenario.clone(),
        source,
    })?;
    let t = Instant::now();
    let mut outcome = solve::finish(&problem, &enumeration.archive, task, robots.len());
    outcome.timings.ranking = t.elapsed().as_secs_f64();
    outcome.timings.filter = filter_secs;
    outcome.timings.evaluate = enumeration.seconds;
    outcome.algorithm = "enumerate".into();
    outcome.profile = "exhaustive".into();
    outcome.evaluations = enumeration.subsets;
    outcome.seconds = start.elapsed().as_secs_f64();
    args.front.emit(&outcome, robots.len(), stdout)
}

/// The `metrics --json` document: the report plus where it came from.
#[derive(Debug, serde::Serialize)]
struct MetricsOutput<'a> {
    /// The front file given with `--reference`, if any.
    reference_file: Option<String>,
    /// The `algorithm` field of every front file, in order.
    algorithms: &'a [Option<String>],
    #[serde(flatten)]
    report: &'a MetricsReport,
}

fn metrics_cmd(args: &MetricsArgs, stdout: &mut dyn Write) -> Result<(), CliError> {
    let files: Vec<files::FrontFile> = args
        .fronts
        .iter()
        .map(|p| files::read_front(p))
        .collect::<Result<_, _>>()?;
    let reference: Option<Vec<Point>> = match &args.reference {
        Some(p) => Some(files::read_front(p)?.points()),
        None => None,
    };
    let names: Vec<String> = args
        .fronts
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let points: Vec<Vec<Point>> = files.iter().map(files::FrontFile::points).collect();
    let named: Vec<(&str, &[Point])> = names
        .iter()
        .zip(&points)
        .map(|(n, p)| (n.as_str(), p.as_slice()))
        .collect();
    let report = MetricsReport::compute(&named, reference.as_deref());
    let algorithms: Vec<Option<String>> = files.iter().map(|f| f.algorithm.clone()).collect();
    let reference_name = args.reference.as_ref().map(|p| p.display().to_string());
    if args.json {
        let out = MetricsOutput {
            reference_file: reference_name,
            algorithms: &algorithms,
            report: &report,
        };
        stdout.write_all(files::to_json(&out)?.as_bytes())?;
    } else {
        let text = summary::metrics(&report, &algorithms, reference_name.as_deref());
        stdout.write_all(text.as_bytes())?;
    }
    Ok(())
}

fn evaluate_cmd(args: &EvaluateArgs, stdout: &mut dyn Write) -> Result<(), CliError> {
    let command = std::iter::once("coalition".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let opts = crate::eval::EvalOptions {
        out: args.out.clone(),
        quick: args.quick,
        seeds: args.seeds.map(|n| n as usize),
        first_seed: args.first_seed,
        quiet: false,
        command,
    };
    let summary = crate::eval::evaluate(&opts).map_err(|e| CliError::Write {
        path: e.path().map_or_else(|| args.out.clone(), Path::to_path_buf),
        source: std::io::Error::other(e.to_string()),
    })?;
    writeln!(
        stdout,
        "report: {} ({} runs, {} figures, {} tables, {:.1} s)",
        summary.report.display(),
        summary.runs,
        summary.figures,
        summary.tables,
        summary.wall_seconds
    )?;
    Ok(())
}

/// Runs a parsed command line, writing results to `stdout`.
pub fn run(cli: &Cli, stdout: &mut dyn Write) -> Result<(), CliError> {
    match &cli.command {
        Command::Generate(a) => generate_cmd(a, stdout),
        Command::Solve(a) => solve_cmd(a, stdout),
        Command::Map(a) => map_cmd(a, stdout),
        Command::Enumerate(a) => enumerate_cmd(a, stdout),
        Command::Metrics(a) => metrics_cmd(a, stdout),
        Command::Evaluate(a) => evaluate_cmd(a, stdout),
        Command::Plan(a) => plan::plan_cmd(a, stdout),
        Command::PlanBench(a) => plan::bench::bench_cmd(a, stdout),
        Command::SizeBench(a) => size_bench::size_bench_cmd(a, stdout),
    }?;
    stdout.flush()?;
    Ok(())
}

/// The program: parses the process arguments, runs, prints any error as one line
/// `error: ...` on stderr and returns the exit code.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout with code 0; usage errors exit 2.
            let _ = e.print();
            return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(error::EXIT_BAD_INPUT));
        }
    };
    let stdout = std::io::stdout();
    let mut lock = stdout.lock();
    match run(&cli, &mut lock) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn parses_solve_flags() {
        let cli = Cli::try_parse_from([
            "coalition",
            "solve",
            "s.json",
            "--algorithm",
            "nsga2",
            "--profile",
            "paper",
            "--population",
            "20",
            "--no-filter",
        ])
        .unwrap();
        let Command::Solve(a) = cli.command else {
            panic!("not solve")
        };
        assert_eq!(a.algorithm, Some(Algorithm::Nsga2));
        assert_eq!(a.profile, Some(Profile::Paper));
        assert_eq!(a.population, Some(20));
        assert!(a.no_filter);
        assert!(
            Cli::try_parse_from(["coalition", "solve", "s.json", "--algorithm", "pso"]).is_err()
        );
        let cli = Cli::try_parse_from([
            "coalition",
            "solve",
            "s.json",
            "--algorithm",
            "exact",
            "--time-limit",
            "2.5",
        ])
        .unwrap();
        let Command::Solve(a) = cli.command else {
            panic!("not solve")
        };
        assert_eq!(a.algorithm, Some(Algorithm::Exact));
        assert_eq!(a.time_limit, Some(Duration::from_millis(2500)));
        for bad in ["0", "-3", "inf", "x"] {
            assert!(
                Cli::try_parse_from(["coalition", "solve", "s.json", "--time-limit", bad]).is_err(),
                "{bad}"
            );
        }
        assert!(Cli::try_parse_from([
            "coalition",
            "generate",
            "--robots",
            "3",
            "--seed",
            "1",
            "--demand",
            "0"
        ])
        .is_err());
    }
}
