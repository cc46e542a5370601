//! `coalition plan`: several tasks planned together ([`crate::core::multi_task`]), and
//! `generate --tasks K`'s multi-task scenarios.
pub mod bench;

use super::{files, parse_seconds, CliError, GenerateArgs};
use crate::core::multi_task::fcfs::fcfs;
use crate::core::multi_task::planner::{plan, PlannerConfig, DEFAULT_BUDGET};
use crate::core::multi_task::waves::{generate_multi, MultiSpec};
use crate::core::multi_task::{MultiScenario, Plan};
use clap::{Args, ValueEnum};
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Which planner `coalition plan` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Planner {
    /// Constructive plans by priority and regret, improved by local moves;
    /// the exact joint program on small waves.
    Planner,
    /// First come, first served (the baseline).
    Fcfs,
}

/// Arguments of `plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The multi-task scenario file (`"tasks": [...]`).
    pub scenario: PathBuf,
    /// The planner [default: planner].
    #[arg(long, value_enum, default_value_t = Planner::Planner)]
    pub algorithm: Planner,
    /// Wall-time safety cap in seconds [default: 2]; the plan itself stops at
    /// a work budget, so it is the same on any machine unless the cap is hit.
    #[arg(long, value_parser = parse_seconds)]
    pub time_limit: Option<Duration>,
    /// Work budget: fastest-coalition searches [default: 120 per squared
    /// task, at most 12000].
    #[arg(long)]
    pub searches: Option<u64>,
    /// Write the plan file here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the plan file JSON instead of the summary.
    #[arg(long)]
    pub json: bool,
}

/// Reads, parses and validates a multi-task scenario file.
pub fn read_multi(path: &Path) -> Result<MultiScenario, CliError> {
    let text = files::read_text(path)?;
    MultiScenario::from_json(&text).map_err(|error| CliError::Scenario {
        path: path.to_path_buf(),
        error,
    })
}

/// Runs the chosen planner with the command line's safety cap and work budget.
pub fn run_planner(
    scenario: &MultiScenario,
    algorithm: Planner,
    budget: Option<Duration>,
    searches: Option<u64>,
) -> Plan {
    let cfg = PlannerConfig {
        budget: budget.unwrap_or(DEFAULT_BUDGET),
        searches,
        ..PlannerConfig::default()
    };
    match algorithm {
        Planner::Planner => plan(scenario, &cfg),
        Planner::Fcfs => fcfs(scenario, &cfg.solver),
    }
}

/// `coalition plan`.
pub fn plan_cmd(args: &PlanArgs, stdout: &mut dyn Write) -> Result<(), CliError> {
    let scenario = read_multi(&args.scenario)?;
    let plan = run_planner(&scenario, args.algorithm, args.time_limit, args.searches);
    if let Some(path) = &args.out {
        files::write_json(path, &plan)?;
    }
    if args.json {
        stdout.write_all(files::to_json(&plan)?.as_bytes())?;
    } else {
        stdout.write_all(summary(&plan).as_bytes())?;
    }
    Ok(())
}

/// The staffed counts per priority level, highest first, joined by `sep`.
pub fn levels(plan: &Plan, label: &str, sep: &str) -> String {
    let levels: Vec<String> = plan
        .score()
        .levels
        .iter()
        .map(|(p, n)| format!("{label}{p}:{n}"))
        .collect();
    levels.join(sep)
}

/// The human-readable summary of a plan.
pub fn summary(plan: &Plan) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} of {} tasks staffed ({}), summed arrival {:.1} s, summed cost {:.2}, {:.3} s{}",
        plan.algorithm,
        plan.staffed,
        plan.tasks.len(),
        levels(plan, "priority ", ", "),
        plan.sum_time,
        plan.sum_cost,
        plan.seconds,
        if plan.optimal { ", optimal" } else { "" }
    );
    for t in &plan.tasks {
        let _ = match &t.selected {
            Some(c) => writeln!(
                s,
                "  {} (priority {}): {} robots, arrival {:.1} s, cost {:.2}",
                t.id, t.priority, c.robot_count, c.time, c.cost
            ),
            None => writeln!(
                s,
                "  {} (priority {}): none: {}",
                t.id, t.priority, t.reason
            ),
        };
    }
    s
}

/// `generate --tasks K`: a multi-task scenario.
pub fn generate_multi_cmd(
    args: &GenerateArgs,
    tasks: usize,
    stdout: &mut dyn Write,
) -> Result<(), CliError> {
    let spec = MultiSpec {
        tasks,
        levels: args.priority_levels,
        deadline: args.deadline.map(|d| d.as_secs_f64()),
    };
    let mut scenario = generate_multi(args.robots, args.seed, args.demand, spec);
    for t in &mut scenario.tasks {
        t.task.coverage = args.coverage;
    }
    let value = scenario.to_value()?;
    match &args.out {
        Some(path) => files::write_json(path, &value),
        None => Ok(stdout.write_all(files::to_json(&value)?.as_bytes())?),
    }
}
