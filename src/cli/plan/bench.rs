//! `coalition plan-bench`: the planner against first come, first served and the
//! exact joint program (warm-started with the planner's plan, within a wall
//! limit per case) on generated multi-task cases, in one run, as a Markdown
//! report: tasks staffed (per priority), summed and latest arrival, deadlines
//! met, plan time, whether every plan passed the independent check, and the
//! planner's summed arrival over the best known.
use super::{parse_seconds, run_planner, CliError, Planner};
use crate::core::multi_task::check::check_plan;
use crate::core::multi_task::exact::{joint, JointLimits, JointOutcome};
use crate::core::multi_task::waves::{generate_multi, MultiSpec};
use crate::core::multi_task::TaskPlan;
use crate::core::multi_task::{MultiScenario, Plan};
use clap::Args;
use std::fmt::Write as _;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Arguments of `plan-bench`.
#[derive(Debug, Args)]
pub struct PlanBenchArgs {
    /// Also write the report here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Leave out the 10,000-robot cases.
    #[arg(long)]
    pub quick: bool,
    /// Wall limit of the exact joint program per case, seconds [default: 30].
    #[arg(long, value_parser = parse_seconds)]
    pub exact_limit: Option<Duration>,
}

/// Totals over the cases: `[fcfs, planner, exact]` staffed, summed arrival,
/// slowest plan; cases where the planner staffs as the best known, and the
/// worst ratio of its summed arrival to the best known's.
#[derive(Default)]
struct Totals {
    sums: [(usize, f64, f64); 3],
    matched: usize,
    worst: f64,
    proven: usize,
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

/// The exact joint program's plan, warm-started with `start`.
fn exact(scenario: &MultiScenario, start: &Plan, limit: Duration) -> Option<(Plan, JointOutcome)> {
    let t0 = Instant::now();
    let known: Vec<_> = start.tasks.iter().map(|t| t.selected.clone()).collect();
    let limits = JointLimits {
        nodes: u64::MAX,
        time: limit,
    };
    let out = joint(scenario, Some(&known), limits).ok()?;
    let lines = scenario
        .tasks
        .iter()
        .zip(&out.selected)
        .map(|(t, s)| TaskPlan {
            id: t.task.id.clone(),
            priority: t.priority,
            selected: s.clone(),
            reason: String::new(),
        })
        .collect();
    let name = if out.optimal {
        "exact (proven)"
    } else {
        "exact (best found)"
    };
    Some((Plan::new(name, t0.elapsed().as_secs_f64(), lines), out))
}

fn run_case(c: &Case, out: &mut String, totals: &mut Totals, limit: Option<Duration>) {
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
    let plans: Vec<Plan> = [Planner::Fcfs, Planner::Planner]
        .into_iter()
        .map(|a| run_planner(&scenario, a, None, None))
        .collect();
    let best = limit.and_then(|l| exact(&scenario, &plans[1], l));
    for (i, plan) in plans.iter().chain(best.iter().map(|b| &b.0)).enumerate() {
        let _ = writeln!(out, "{}", row(&scenario, plan));
        totals.sums[i].0 += plan.staffed;
        totals.sums[i].1 += plan.sum_time;
        totals.sums[i].2 = totals.sums[i].2.max(plan.seconds);
    }
    if let Some((b, o)) = &best {
        compare(out, totals, &plans[1], b, o);
    }
}

/// The planner against the best known plan (the exact program's), with the
/// exact program's proven bounds.
fn compare(out: &mut String, totals: &mut Totals, planner: &Plan, best: &Plan, o: &JointOutcome) {
    let same = planner.score().levels == best.score().levels;
    let ratio = if best.sum_time > 0.0 {
        planner.sum_time / best.sum_time
    } else {
        1.0
    };
    totals.matched += usize::from(same);
    totals.proven += usize::from(o.optimal);
    if same {
        totals.worst = totals.worst.max(ratio);
    }
    let bound: Vec<String> = o
        .bound
        .levels
        .iter()
        .map(|(p, n)| format!("{p}:{n}"))
        .collect();
    let _ = writeln!(
        out,
        "\nPlanner staffs as the best known: {}; its summed arrival / the best known's: {ratio:.4}; exact proven: {}; proven bounds: staffed at most ({}), summed arrival at least {}.",
        if same { "yes" } else { "NO" },
        if o.optimal { "yes" } else { "no" },
        bound.join(" "),
        o.bound.sum_time.map_or("-".to_string(), |t| format!("{t:.1} s"))
    );
}

/// `coalition plan-bench`.
pub fn bench_cmd(args: &PlanBenchArgs, stdout: &mut dyn Write) -> Result<(), CliError> {
    let (small, large) = cases(args.quick);
    let mut out = String::from("# Planning several tasks at once: planner against first come, first served and the exact joint program\n\nDemand 2, the model's generator (`generate --tasks K`); every plan re-checked with the independent check (`checked`). Plan time is wall time on the machine of the run. `exact` is the joint 0-1 program warm-started with the planner's plan, within the exact limit per case: `(proven)` when it finished, else its best plan with the bounds it proved.\n");
    let mut totals = Totals::default();
    let limit = Some(args.exact_limit.unwrap_or(Duration::from_secs(30)));
    for c in &small {
        eprintln!(
            "plan-bench: {} robots, {} tasks, seed {}",
            c.robots, c.tasks, c.seed
        );
        run_case(c, &mut out, &mut totals, limit);
    }
    let [f, p, e] = totals.sums;
    let _ = writeln!(
        out,
        "\n**Totals over the {} cases above**: FCFS staffs {} tasks (summed arrival {:.1} s, slowest plan {:.3} s); the planner {} ({:.1} s, slowest plan {:.3} s); the exact program's best {} ({:.1} s, proven optimal in {} cases). The planner staffs as the best known in {} of {} cases; where it does, its summed arrival is at most {:.4} times the best known's.",
        small.len(), f.0, f.1, f.2, p.0, p.1, p.2, e.0, e.1, totals.proven, totals.matched, small.len(), totals.worst
    );
    for c in &large {
        eprintln!("plan-bench: {} robots, {} tasks", c.robots, c.tasks);
        run_case(c, &mut out, &mut Totals::default(), None);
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
