//! The Markdown report: the tables of [`super::tables::build`], the figures and
//! the text around them (which states the setup and computed facts only).
use super::cells::{large_sizes, scanned_seeds, seed_list, Table};
use super::experiment_plan::Plan;
use super::raw::RawData;
use std::fmt::Write as _;

fn find<'a>(tables: &'a [Table], id: &str) -> Option<&'a Table> {
    tables.iter().find(|t| t.id == id)
}

fn put(out: &mut String, tables: &[Table], id: &str) {
    if let Some(t) = find(tables, id) {
        out.push_str(&t.markdown());
        out.push('\n');
    }
}

fn figure(out: &mut String, raw: &RawData, id: &str) {
    if let Some(f) = raw.figures.iter().find(|f| f.id == id) {
        let file = |ext: &str| f.files.iter().find(|p| p.ends_with(ext)).cloned();
        let (png, svg) = (
            file(".png").unwrap_or_default(),
            file(".svg").unwrap_or_default(),
        );
        let _ = writeln!(
            out,
            "![{}]({png})\n\n*{}* ([SVG]({svg}))\n",
            f.title, f.title
        );
    }
}

/// The quality benchmark alone (written as `quality.md`).
pub fn quality(tables: &[Table]) -> String {
    let mut out = String::from("# Quality benchmark\n\n");
    out.push_str(
        "Scenarios from `generate(robots, seed, D)`; for each algorithm and profile the median front size, \
         the hypervolume and error ratio against the non-dominated union of the six fronts of the same scenario, \
         and the coalition PROMETHEE II selects (time weight 1). Part of the evaluation report (`report.md`), \
         from the same raw data.\n\n",
    );
    put(&mut out, tables, "quality");
    put(&mut out, tables, "long");
    regret_sections(&mut out, tables);
    out
}

fn regret_sections(out: &mut String, tables: &[Table]) {
    out.push_str("## Regret of the selected coalition\n\n");
    out.push_str(
        "For each size and seed, every algorithm runs once per weight vector (time, cost, robots) with the task's \
         `criteria_weights` set to it, and its PROMETHEE II selection is compared with the reference choice under the \
         same weights: the exact front's choice where the exact front finished within its limit, else the exact \
         single-objective optima (the fastest coalition by the nearest-first rule, the cheapest and the smallest by \
         the exact extreme searches), else, where an optimum is not proven (a limit reached, as it often is in \
         coverage subtasks, where the programs carry a variable per robot and sub-task), the best value known (that bound and every front of the \
         scenario). A ratio of 1 is the optimum; the worst seed is the bracket's upper end. The nearest-first rule \
         (candidates in arrival order until the prefix is feasible, then redundant members dropped, never the \
         prefix's last) gives one coalition for every weight vector.\n\n",
    );
    put(out, tables, "regret_task");
    put(out, tables, "regret_subtasks");
    out.push_str("## Coverage subtasks\n\n");
    out.push_str(
        "In coverage subtasks a feasible coalition staffs every sub-task with its own team (the assignment is part \
         of feasibility). The quality benchmark in this mode, and how often the coverage task selection (the paper's \
         model) staffs every sub-task, decided by an exact assignment check on the same scenario.\n\n",
    );
    put(out, tables, "quality_subtasks");
    put(out, tables, "staffing");
}

/// One part of the report: appends its text for the raw data of this plan and
/// the tables of [`super::tables::build`].
type Section = fn(&mut String, &RawData, &Plan, &[Table]);

/// The parts in report order.
const SECTIONS: [Section; 9] = [
    intro,
    setup,
    claims,
    test_case_1,
    larger_sizes,
    exact,
    quality_sections,
    figures,
    raw_files,
];

/// The whole report.
pub fn markdown(raw: &RawData, tables: &[Table]) -> String {
    let Some(plan) = raw.plan.as_ref() else {
        return "# Evaluation report\n\nNo plan was run.\n".into();
    };
    let mut out = String::new();
    for section in SECTIONS {
        section(&mut out, raw, plan, tables);
    }
    out
}

/// The title and where the numbers come from.
fn intro(out: &mut String, raw: &RawData, plan: &Plan, _: &[Table]) {
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    let _ = writeln!(out, "# Evaluation report ({} mode)\n", plan.mode);
    let _ = writeln!(
        out,
        "Produced by `{}` in {:.1} s of wall time on a machine with {cores} cores (other work may have run on it at \
         the same time, so the timings carry that noise). Every number below comes from the files in `raw/`: \
         `raw.json` holds all records, the CSV files the same records by kind (`runs.csv`, `metrics.csv`, \
         `coverage.csv`, `convergence.csv`, `snapshots.csv`, `exact.csv`, `seeds.csv`, `regret.csv`, `staffing.csv`), and `tables.json` the tables \
         of this page, which are recomputed from `raw.json` by `coalition::eval::tables::build` (the quick mode's \
         integration test checks that they agree).\n",
        raw.command, raw.wall_seconds
    );
}

/// The setup: scenarios, configurations, sizes, metrics.
fn setup(out: &mut String, _: &RawData, plan: &Plan, _: &[Table]) {
    out.push_str("## Setup\n\n");
    let _ = writeln!(
        out,
        "- Scenarios: `generate(robots, seed, D)` (spec `problem.md`: 3 sensing and 3 actuating kinds, 3 sub-tasks, \
         `same` constraints s1=a1, s2=a2, s3=a3, battery filter 0.4, max_robots 50). The optimizer's seed is the scenario's seed.\n\
         - Configurations: QMOPSO in the `scaled` and `paper` profiles; NSGA-II and SPEA-II with the `scaled` (sparse) and \
         `paper` (uniform, eqs. 17-20) initializations. Each QMOPSO is compared with the baselines of the same initialization.\n\
         - Test case 1 at {} robots (D = {}): population {}, {} iterations, against the enumerated true front.\n\
         - Quality benchmark and test case 1 at the larger sizes: {} robots; population {}, {} iterations; seeds {}.\n\
         - Metrics (spec): error ratio, set coverage SC(A, B) for every ordered pair, Schott spacing (raw and normalized), \
         hypervolume normalized by the reference set's ideal and nadir with reference point 1.1 (at most 1.331). \
         Reference sets: the true front at {} robots; else the non-dominated union of the six fronts of the scenario \
         (`union`); and the exact front where computed.\n\
         - Spread: cells are `median [min, max]` over the seeds; `(k/n)` when only k of n runs had a value (an empty front has \
         no error ratio, fewer than 2 points no spacing); `n/a` when none had.\n\
         - Schott's spacing measures how even the gaps between neighbouring points are, not how far the front \
         extends: every 2-point front has spacing 0, so a small front can have a low spacing.\n",
        plan.small.size.robots,
        plan.small.size.demand,
        plan.small.population,
        plan.small.iterations,
        plan.quality_sizes.iter().map(|s| format!("{} (D = {})", s.robots, s.demand)).collect::<Vec<_>>().join(", "),
        plan.population,
        plan.iterations,
        seed_list(&plan.seeds),
        plan.small.size.robots,
    );
}

/// The paper's claims beside ours.
fn claims(out: &mut String, _: &RawData, _: &Plan, tables: &[Table]) {
    out.push_str("## The paper side by side\n\n");
    out.push_str(
        "Each claim of the paper, its numbers, ours (medians) and a verdict computed by the rule in the claim's text. \
         Q, N, S are QMOPSO, NSGA-II and SPEA-II of the same profile.\n\n",
    );
    put(out, tables, "claims");
}

/// Test case 1 at the smallest size (Table II) and the seeds scanned.
fn test_case_1(out: &mut String, raw: &RawData, plan: &Plan, tables: &[Table]) {
    out.push_str("## Test case 1: convergence and diversity (Tables II-IV)\n\n");
    let (used, empty) = (scanned_seeds(raw, true), scanned_seeds(raw, false));
    let _ = writeln!(
        out,
        "### {} robots\n\nAt {} robots with D = {} many scenarios have no feasible coalition at all. Seeds were scanned from {} upwards \
         until {} had a non-empty true front: seeds **{}** are used; seeds {} have an empty true front and were skipped. \
         On every scanned seed the exact method of `src/core/exact.rs` was also run and compared with the enumeration.\n",
        plan.small.size.robots,
        plan.small.size.robots,
        plan.small.size.demand,
        plan.seeds.first().copied().unwrap_or(1),
        plan.small.seeds,
        seed_list(&used),
        if empty.is_empty() { "none".to_string() } else { seed_list(&empty) },
    );
    let sizes: Vec<usize> = raw
        .seed_scan
        .iter()
        .filter(|s| s.used)
        .map(|s| s.true_front_size)
        .collect();
    if let (Some(lo), Some(hi)) = (sizes.iter().min(), sizes.iter().max()) {
        let _ = writeln!(
            out,
            "The true fronts of the seeds used have {lo} to {hi} points{}\n",
            if *hi <= 1 {
                ": with a single Pareto-optimal vector per scenario, error ratio and set coverage can only \
                 say whether an algorithm found it, and spacing is undefined (it needs 2 points)."
            } else {
                "."
            }
        );
    }
    put(out, tables, "seeds");
    put(out, tables, "table2");
    put(out, tables, "table2_sc");
}

/// Test case 1 at the larger sizes (Tables III and IV).
fn larger_sizes(out: &mut String, raw: &RawData, _: &Plan, tables: &[Table]) {
    let large = large_sizes(raw);
    let _ = writeln!(
        out,
        "### {} robots\n",
        large
            .iter()
            .map(|s| s.robots.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    put(out, tables, "table3");
    for s in &large {
        put(out, tables, &format!("table3_sc_{}", s.robots));
    }
}

/// The exact reference fronts.
fn exact(out: &mut String, raw: &RawData, plan: &Plan, tables: &[Table]) {
    out.push_str("## Exact reference fronts (beyond the paper)\n\n");
    let violations: usize = raw.exact.iter().map(|e| e.union_violations).sum();
    let failed = raw.exact.iter().filter(|e| e.front_size.is_none()).count();
    let _ = writeln!(
        out,
        "The exact front of a scenario, within its thresholds, is computed by the exact algorithm (`src/core/exact/`, \
         `coalition solve --algorithm exact`): an epsilon-constraint sweep where, for every candidate h (in arrival-time \
         order) and robot bound K, an integer program finds the cheapest coalition whose last member is h with at most K \
         members, subject to the linear covering constraints of the capability sums and the `same` constraints; a staircase \
         of the best cost known per member count, with linear-relaxation bounds, lowers K or settles the level without an \
         integer program. The solver is `microlp` (pure Rust, branch and bound); every solution is re-checked by \
         `Problem::evaluate`, and a front cut short by the time limit counts as failed. The method is \
         exact for problems without `different` constraints (the generator has none), was checked against exhaustive \
         enumeration on every scanned {}-robot seed above and in the unit tests, and is limited to {:.0} s per instance. \
         Sizes in quick mode are small; in full mode the 1,000-robot instances are the quality benchmark's own scenarios. \
         Over all instances {} union points are outside the exact fronts' dominated region (0 means no optimizer found \
         anything the exact method missed); {} instance(s) failed.\n",
        plan.small.size.robots, plan.exact.limit_seconds, violations, failed
    );
    put(out, tables, "exact");
    put(out, tables, "exact_metrics");
}

/// The quality benchmark, the regret and coverage subtasks.
fn quality_sections(out: &mut String, _: &RawData, _: &Plan, tables: &[Table]) {
    out.push_str("## Quality benchmark\n\n");
    out.push_str(
        "The quality table (also written alone as `quality.md`). The 10-robot rows use seeds as given, \
         so seeds without a feasible coalition count as runs without a selection.\n\n",
    );
    put(out, tables, "quality");
    put(out, tables, "long");
    regret_sections(out, tables);
}

/// Figs. 1-4 and the convergence, each with its table.
fn figures(out: &mut String, raw: &RawData, _: &Plan, tables: &[Table]) {
    out.push_str("## Fig. 1: fronts at several iterations\n\n");
    for c in super::experiment_plan::configs() {
        figure(out, raw, &format!("fig1_{}", c.id));
    }
    put(out, tables, "fig1_hv");

    out.push_str("## Fig. 2: processing time against the number of robots\n\n");
    out.push_str("Median over the seeds, whiskers from the fastest to the slowest run.\n\n");
    figure(out, raw, "fig2");
    put(out, tables, "fig2");

    out.push_str("## Fig. 3: feasibility check against repository update\n\n");
    out.push_str(
        "The feasibility check is the computation of sat_T and sat_C inside every evaluation; the repository update is \
         offering the evaluated coalitions to the archive (constraint-domination comparisons and insertions). Seconds \
         summed over a whole run.\n\n",
    );
    figure(out, raw, "fig3");
    put(out, tables, "fig3");

    out.push_str("## Fig. 4: filtering time against processing time\n\n");
    figure(out, raw, "fig4");
    put(out, tables, "fig4");

    out.push_str("## Convergence: hypervolume against evaluations\n\n");
    out.push_str(
        "The archive of every run recorded after each iteration (every 10th generation for the long runs), its hypervolume \
         computed at the end against the union of all eight final fronts of the scenario.\n\n",
    );
    figure(out, raw, "convergence");
    put(out, tables, "convergence");
}

/// What the raw files hold.
fn raw_files(out: &mut String, _: &RawData, _: &Plan, _: &[Table]) {
    out.push_str("## Raw files\n\n");
    out.push_str(
        "- `raw/raw.json`: the plan, every run, metric, coverage pair, convergence point, snapshot, exact front record, seed \
         scan, the final fronts (objective vectors) and the figure list.\n\
         - `raw/runs.csv`: one row per optimizer run (times in seconds: `seconds` is the processing time, `t_*` its parts).\n\
         - `raw/metrics.csv`: one row per run and reference set. `raw/coverage.csv`: SC(a, b) per scenario.\n\
         - `raw/convergence.csv`, `raw/snapshots.csv`, `raw/exact.csv`, `raw/seeds.csv`, `raw/regret.csv` (one row per selection of the regret runs), `raw/staffing.csv`, `raw/tables.json`.\n",
    );
}
