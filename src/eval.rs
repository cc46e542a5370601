//! The evaluation of the paper's section V and the quality benchmark of the
//! optimizers: one call generates the scenarios, runs every algorithm and profile,
//! computes the metrics (against enumerated, exact and union reference fronts),
//! draws the figures and writes a Markdown report with the raw numbers.
//!
//! Layout of the output folder:
//! - `report.md` (and `quality.md`, the quality benchmark alone);
//! - `figures/*.svg`, `figures/*.png`;
//! - `raw/raw.json` (everything), `raw/*.csv` (the same records by kind),
//!   `raw/tables.json` (the report's tables, recomputable from `raw.json` with
//!   [`tables::build`]).
//!
//! The experiments are in [`experiments`], the plan (sizes, seeds, populations) in
//! [`experiment_plan`]; `--quick` runs the same experiments on a smaller [`experiment_plan::Plan::quick`].
pub mod cells;
pub mod claims;
pub mod cpu;
pub mod experiment_plan;
pub mod experiments;
pub mod figures;
pub mod map;
pub mod plots;
pub mod raw;
pub mod regret;
pub mod regret_tables;
pub mod report;
pub mod stats;
pub mod subtasks;
pub mod tables;

use crate::core::model::Coverage;
use experiment_plan::Plan;
use experiments::Progress;
use raw::RawData;
use std::path::{Path, PathBuf};

/// What to run and where to write it.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalOptions {
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// The quick plan (CI) instead of the full one.
    pub quick: bool,
    /// Number of scenario seeds (default: 5 full, 2 quick).
    pub seeds: Option<usize>,
    /// First scenario seed.
    pub first_seed: u64,
    /// No progress on stderr.
    pub quiet: bool,
    /// The command line, for the report.
    pub command: String,
}

/// Why the evaluation failed.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A file or folder could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error("figure: {0}")]
    Plot(#[from] plots::PlotError),
    /// The raw data could not be serialized.
    #[error("cannot serialize the raw data: {0}")]
    Json(#[from] serde_json::Error),
}

impl EvalError {
    /// The path involved, if any.
    pub fn path(&self) -> Option<&Path> {
        match self {
            EvalError::Io { path, .. } => Some(path),
            _ => None,
        }
    }
}

/// What an evaluation wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// The report.
    pub report: PathBuf,
    /// Wall time, seconds.
    pub wall_seconds: f64,
    /// Optimizer runs.
    pub runs: usize,
    /// Figures (each as SVG and PNG).
    pub figures: usize,
    /// Tables in the report.
    pub tables: usize,
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> EvalError + '_ {
    |source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write(path: &Path, text: &str) -> Result<(), EvalError> {
    std::fs::write(path, text).map_err(io_error(path))
}

fn mkdir(path: &Path) -> Result<(), EvalError> {
    std::fs::create_dir_all(path).map_err(io_error(path))
}

/// Runs the evaluation described by `opts` (see the module docs).
pub fn evaluate(opts: &EvalOptions) -> Result<Summary, EvalError> {
    let progress = Progress::new(opts.quiet);
    let plan = if opts.quick {
        Plan::quick(opts.seeds.unwrap_or(2), opts.first_seed)
    } else {
        Plan::full(opts.seeds.unwrap_or(5), opts.first_seed)
    };
    let (raw_dir, fig_dir) = (opts.out.join("raw"), opts.out.join("figures"));
    for dir in [&opts.out, &raw_dir, &fig_dir] {
        mkdir(dir)?;
    }
    progress.say(&format!(
        "{} evaluation into {} (seeds {:?})",
        plan.mode,
        opts.out.display(),
        plan.seeds
    ));
    let mut raw = RawData {
        plan: Some(plan.clone()),
        command: opts.command.clone(),
        ..RawData::default()
    };
    run_experiments(&plan, &mut raw, &progress);
    progress.say("drawing the figures");
    raw.figures = figures::write_all(&raw, &fig_dir)?;
    raw.wall_seconds = progress.elapsed();
    let tables = tables::build(&raw);
    let report = opts.out.join("report.md");
    write(&report, &report::markdown(&raw, &tables))?;
    write(&opts.out.join("quality.md"), &report::quality(&tables))?;
    write(&raw_dir.join("raw.json"), &serde_json::to_string(&raw)?)?;
    write(
        &raw_dir.join("tables.json"),
        &serde_json::to_string_pretty(&tables)?,
    )?;
    for (name, text) in raw.csv_files() {
        write(&raw_dir.join(name), &text)?;
    }
    progress.say(&format!(
        "done: {} runs, {} figures, {} tables; report {}",
        raw.runs.len(),
        raw.figures.len(),
        tables.len(),
        report.display()
    ));
    Ok(Summary {
        report,
        wall_seconds: raw.wall_seconds,
        runs: raw.runs.len(),
        figures: raw.figures.len(),
        tables: tables.len(),
    })
}

/// Every experiment of the plan, in order, into `raw`.
fn run_experiments(plan: &Plan, raw: &mut RawData, progress: &Progress) {
    progress.say("test case 1 at the smallest size (true fronts by enumeration)");
    experiments::small(plan, raw, progress);
    progress.say("quality benchmark, long runs and convergence");
    let fronts = experiments::quality(plan, raw, progress);
    progress.say("exact reference fronts");
    experiments::exact(plan, raw, progress, &fronts);
    progress.say("quality benchmark in coverage subtasks");
    subtasks::quality(plan, raw, progress);
    progress.say("regret of the selected coalitions, coverage task and subtasks");
    for coverage in [Coverage::Task, Coverage::Subtasks] {
        regret::regret(plan, raw, progress, coverage);
    }
    progress.say("Fig. 1 snapshots");
    experiments::fig1(plan, raw, progress);
    progress.say("Figs. 2 and 4: processing time against fleet size");
    experiments::scaling(plan, raw, progress);
    progress.say("Fig. 3: population sizes");
    experiments::popsize(plan, raw, progress);
}
