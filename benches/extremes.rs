//! Quality benchmark of the default solve's single-objective answers: with the
//! weights (0, 1, 0) and (0, 0, 1), the selected coalition's cost and robot count
//! against the exact cheapest and smallest coalitions (the exact extremes without
//! any limit, proven), in coverage `task`, on `coalition generate` scenarios at
//! 1,000, 5,000 and 10,000 robots (demand 4, 10, 20), seeds 1-5. Prints a
//! Markdown table (ratios to the optimum; the solve's wall time, both cores).
//!
//! Then the same for the robot count in coverage `subtasks` (the smallest count
//! proven by the type programs' bound), and for the cost there (the cheapest
//! coalition found team by team, `core::exact::teamwise`, without a limit).
//!
//!   cargo bench --bench extremes            # every size
//!   cargo bench --bench extremes -- 10000   # one size
use coalition::core::exact::single_objective::{min_cost, min_count};
use coalition::core::exact::teamwise::min_cost_by_teams;
use coalition::core::exact::ExactLimits;
use coalition::core::generate::generate;
use coalition::core::model::{Coverage, CriteriaWeights, Scenario};
use coalition::core::problem::{filter_robots, FeasibilityWeights, Problem};
use coalition::core::solve::{solve, SolverConfig};
use std::process::ExitCode;

const SIZES: [(usize, u32); 3] = [(1000, 4), (5000, 10), (10_000, 20)];
const SEEDS: std::ops::RangeInclusive<u64> = 1..=5;

fn main() -> ExitCode {
    // `cargo bench` passes `--bench`; any other argument filters the sizes.
    let only: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    println!("| robots | seed | cheapest | selected cost (0,1,0) | ratio | smallest | selected count (0,0,1) | solve s (0,1,0) | solve s (0,0,1) |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let mut misses = 0;
    for (robots, seed, demand) in cases(&only) {
        let (sc, p) = scenario(robots, seed, demand, Coverage::Task);
        let (Ok(cheapest), Ok(smallest)) = (
            min_cost(&p, &ExactLimits::none()),
            min_count(&p, &ExactLimits::none()),
        ) else {
            eprintln!("{robots} robots, seed {seed}: the exact extremes failed");
            return ExitCode::FAILURE;
        };
        let (Some(a), Some(b)) = (cheapest.best, smallest.best) else {
            eprintln!("{robots} robots, seed {seed}: no feasible coalition");
            continue;
        };
        let (cost, count) = (a.eval.point[1], b.eval.point[2]);
        let mut picks = Vec::new();
        for (w_cost, w_count) in [(1.0, 0.0), (0.0, 1.0)] {
            let mut task = sc.task.clone();
            task.criteria_weights = CriteriaWeights {
                time: 0.0,
                cost: w_cost,
                robots: w_count,
            };
            let out = solve(&sc.robots, &task, &SolverConfig::default());
            let Some(sel) = out.selected else {
                eprintln!("{robots} robots, seed {seed}: nothing selected");
                return ExitCode::FAILURE;
            };
            picks.push((sel.cost, sel.robot_count, out.seconds));
        }
        let ratio = picks[0].0 / cost;
        misses += usize::from(ratio > 1.01) + usize::from(picks[1].1 as f64 != count);
        println!(
                "| {robots} | {seed} | {cost:.2}{} | {:.2} | {ratio:.4} | {count}{} | {} | {:.3} | {:.3} |",
                if cheapest.proven { "" } else { " (not proven)" },
                picks[0].0,
                if smallest.proven { "" } else { " (not proven)" },
                picks[1].1,
                picks[0].2,
                picks[1].2,
            );
    }
    println!("\nCases off target (cost above 1.01 of the cheapest, or a count other than the smallest): {misses}");
    match subtasks_counts(&only) {
        Some(off) => println!("\nCases off target (a count other than the smallest): {off}"),
        None => return ExitCode::FAILURE,
    }
    match subtasks_costs(&only) {
        Some(off) => println!("\nCases off target (cost above 1.01 of the cheapest): {off}"),
        None => return ExitCode::FAILURE,
    }
    ExitCode::SUCCESS
}

/// The (robots, seed, demand) cases, of the sizes in `only` (all when empty).
fn cases(only: &[usize]) -> impl Iterator<Item = (usize, u64, u32)> + '_ {
    SIZES
        .into_iter()
        .filter(|(robots, _)| only.is_empty() || only.contains(robots))
        .flat_map(|(robots, demand)| SEEDS.map(move |seed| (robots, seed, demand)))
}

/// The generated scenario of a case in `coverage`, and its problem.
fn scenario(robots: usize, seed: u64, demand: u32, coverage: Coverage) -> (Scenario, Problem) {
    let mut sc = generate(robots, seed, demand);
    sc.task.coverage = coverage;
    let c = filter_robots(&sc.robots, sc.task.min_battery);
    let p = Problem::new(&sc.robots, &c, &sc.task, FeasibilityWeights::default());
    (sc, p)
}

/// Coverage `subtasks`, weights (0, 0, 1): the selected count against the
/// smallest count, whose proof is the type programs' bound (teams one at a
/// time meeting the sum of every team's own fewest members). Returns the
/// cases off target, `None` when a case failed.
fn subtasks_counts(only: &[usize]) -> Option<usize> {
    println!("\nCoverage subtasks, weights (0, 0, 1):\n");
    println!("| robots | seed | smallest | selected count | solve s |");
    println!("| --- | --- | --- | --- | --- |");
    let limits = ExactLimits {
        candidates: Some(0),
        ..ExactLimits::default()
    };
    let mut misses = 0;
    for (robots, seed, demand) in cases(only) {
        let (mut sc, p) = scenario(robots, seed, demand, Coverage::Subtasks);
        let smallest = min_count(&p, &limits).ok()?;
        let Some(best) = smallest.best.map(|b| b.eval.point[2]) else {
            eprintln!("{robots} robots, seed {seed}: no feasible coalition");
            continue;
        };
        let proven = smallest.bound == best;
        sc.task.criteria_weights = CriteriaWeights {
            time: 0.0,
            cost: 0.0,
            robots: 1.0,
        };
        let out = solve(&sc.robots, &sc.task, &SolverConfig::default());
        let Some(sel) = out.selected else {
            eprintln!("{robots} robots, seed {seed}: nothing selected");
            return None;
        };
        misses += usize::from(sel.robot_count as f64 != best);
        println!(
            "| {robots} | {seed} | {best}{} | {} | {:.3} |",
            if proven { "" } else { " (not proven)" },
            sel.robot_count,
            out.seconds
        );
    }
    Some(misses)
}

/// Coverage `subtasks`, weights (0, 1, 0): the selected cost against the
/// cheapest coalition found team by team without a limit (proven, or the best
/// found with its bound when the search expanded its most nodes). Returns the
/// cases off target (above 1.01 of the cheapest), `None` when a case failed.
fn subtasks_costs(only: &[usize]) -> Option<usize> {
    println!("\nCoverage subtasks, weights (0, 1, 0):\n");
    println!("| robots | seed | cheapest (bound) | s | selected cost | ratio | solve s |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    let mut misses = 0;
    for (robots, seed, demand) in cases(only) {
        let (mut sc, p) = scenario(robots, seed, demand, Coverage::Subtasks);
        let t = std::time::Instant::now();
        let r = min_cost_by_teams(&p, &ExactLimits::none())?.ok()?;
        let secs = t.elapsed().as_secs_f64();
        let Some(best) = r.best.map(|b| b.eval.point[1]) else {
            eprintln!("{robots} robots, seed {seed}: no feasible coalition");
            continue;
        };
        sc.task.criteria_weights = CriteriaWeights {
            time: 0.0,
            cost: 1.0,
            robots: 0.0,
        };
        let out = solve(&sc.robots, &sc.task, &SolverConfig::default());
        let Some(sel) = out.selected else {
            eprintln!("{robots} robots, seed {seed}: nothing selected");
            return None;
        };
        let ratio = sel.cost / best;
        misses += usize::from(ratio > 1.01);
        let proof = match r.proven {
            true => String::new(),
            false => format!(" (not proven, bound {:.2})", r.bound),
        };
        println!(
            "| {robots} | {seed} | {best:.2}{proof} | {secs:.2} | {:.2} | {ratio:.4} | {:.3} |",
            sel.cost, out.seconds
        );
    }
    Some(misses)
}
