//! `coalition plan-bench`: the planners against first come, first served on
//! generated multi-task cases, in one run, as a Markdown report: tasks staffed
//! (per priority), summed and latest arrival, deadlines met, plan time, and
//! whether every plan passed the independent check.
use super::{run_planner, CliError, Planner};
use crate::core::multi_task::check::check_plan;
use crate::core::multi_task::waves::{generate_multi, MultiSpec};
use crate::core::multi_task::{MultiScenario, Plan};
use clap::Args;
use std::fmt::Write as _;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `plan-bench`.
#[derive(Debug, Args)]
pub struct PlanBenchArgs {
    /// Also write the report here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Leave out the 10,000-robot cases.
    #[arg(long)]
    pub quick: bool,
}

/// One generated case.
struct Case {
    robots: usize,
    tasks: usize,
    seed: u64,
    spec: MultiSpec,
}

fn cases(quick: bool) -> (Vec<Case>, Vec<Case>) {
    let case = |robots, tasks, seed, levels, deadline| Case {
        robots,
        tasks,
        seed,
        spec: MultiSpec {
            tasks,
            levels,
            deadline,
        },
    };
    let mut small = Vec::new();
    for robots in [100, 200, 500] {
        for tasks in [5, 10, 20] {
            for seed in [1, 2] {
                small.push(case(robots, tasks, seed, 1, None));
            }
        }
    }
    for (robots, tasks) in [(200, 10), (200, 20), (500, 20)] {
        small.push(case(robots, tasks, 1, 3, Some(400.0)));
    }
    let large = if quick {
        Vec::new()
    } else {
        vec![case(10_000, 100, 1, 1, None), case(10_000, 500, 1, 1, None)]
    };
    (small, large)
}

/// The measured numbers of one plan.
fn row(scenario: &MultiScenario, plan: &Plan) -> String {
    let latest = plan
        .tasks
        .iter()
        .filter_map(|t| t.selected.as_ref())
        .map(|s| s.time)
        .fold(0.0, f64::max);
    let with_deadline = scenario
        .tasks
        .iter()
        .filter(|t| t.deadline.is_some())
        .count();
    let met = plan
        .tasks
        .iter()
        .zip(&scenario.tasks)
        .filter(|(p, t)| {
            t.deadline.is_some()
                && p.selected
                    .as_ref()
                    .is_some_and(|s| t.deadline.is_some_and(|d| s.time <= d))
        })
        .count();
    let checked = if check_plan(scenario, plan).is_ok() {
        "yes"
    } else {
        "NO"
    };
    format!(
        "| {} | {} ({}) | {:.1} | {:.1} | {} | {:.3} | {} |",
        plan.algorithm,
        plan.staffed,
        super::levels(plan, "", " "),
        plan.sum_time,
        latest,
        if with_deadline == 0 {
            "-".to_string()
        } else {
            format!("{met}/{with_deadline}")
        },
        plan.seconds,
        checked
    )
}

fn run_case(c: &Case, out: &mut String, totals: &mut [(usize, f64, f64); 2]) {
    let scenario = generate_multi(c.robots, c.seed, 2, c.spec);
    let _ = writeln!(
        out,
        "\n**{} robots, {} tasks, seed {}{}**\n\n| method | staffed (per priority) | summed arrival s | latest arrival s | deadlines met | plan s | checked |\n|---|---|---|---|---|---|---|",
        c.robots,
        c.tasks,
        c.seed,
        match c.spec.deadline {
            Some(d) => format!(", {} priority levels, deadline {d} s", c.spec.levels),
            None => String::new(),
        }
    );
    for (i, algorithm) in [Planner::Fcfs, Planner::Planner].into_iter().enumerate() {
        let plan = run_planner(&scenario, algorithm, None);
        let _ = writeln!(out, "{}", row(&scenario, &plan));
        totals[i].0 += plan.staffed;
        totals[i].1 += plan.sum_time;
        totals[i].2 = totals[i].2.max(plan.seconds);
    }
}

/// `coalition plan-bench`.
pub fn bench_cmd(args: &PlanBenchArgs, stdout: &mut dyn Write) -> Result<(), CliError> {
    let (small, large) = cases(args.quick);
    let mut out = String::from("# Planning several tasks at once: planner against first come, first served\n\nDemand 2, the model's generator (`generate --tasks K`); every plan re-checked with the independent check (`checked`). Plan time is wall time on the machine of the run.\n");
    let mut totals = [(0, 0.0, 0.0); 2];
    for c in &small {
        eprintln!(
            "plan-bench: {} robots, {} tasks, seed {}",
            c.robots, c.tasks, c.seed
        );
        run_case(c, &mut out, &mut totals);
    }
    let _ = writeln!(
        out,
        "\n**Totals over the {} cases above**: FCFS staffs {} tasks (summed arrival {:.1} s, slowest plan {:.3} s); the planner {} ({:.1} s, slowest plan {:.3} s).",
        small.len(),
        totals[0].0,
        totals[0].1,
        totals[0].2,
        totals[1].0,
        totals[1].1,
        totals[1].2
    );
    for c in &large {
        eprintln!("plan-bench: {} robots, {} tasks", c.robots, c.tasks);
        run_case(c, &mut out, &mut [(0, 0.0, 0.0); 2]);
    }
    if let Some(path) = &args.out {
        std::fs::write(path, &out).map_err(|source| CliError::Write {
            path: path.clone(),
            source,
        })?;
    }
    stdout.write_all(out.as_bytes())?;
    Ok(())
}
