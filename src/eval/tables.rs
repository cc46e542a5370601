//! The report's tables, computed from the raw data only (so that the Markdown and
//! the raw files agree by construction, and a reader can recompute every cell).
//! [`build`] runs one small builder per table (or group of tables) in report
//! order; the cell formats are in [`super::cells`].
pub use super::cells::{all_configs, label, share, Table};
use super::cells::{
    coverage_values, hv_er_cells, large_sizes, metric_of, metric_values, run_of, run_values,
    scanned_seeds, seed_list, selection_cells, COUNT, QUALITY_COLUMNS, RATIO, SECONDS,
    SELECTION_COLUMNS, SPACING,
};
use super::experiment_plan::{configs, Config, Plan};
use super::experiments::{long_config, scaling_configs};
use super::raw::{MetricRecord, RawData, RunRecord};
use super::stats::{cell, median_cell, num, Format};
use super::{claims, regret_tables};
use crate::core::solve::{Algorithm, Profile};

/// One builder: appends its tables for the raw data of this plan.
type Section = fn(&RawData, &Plan, &mut Vec<Table>);

/// The builders in report order.
const SECTIONS: [Section; 13] = [
    seeds,
    table2,
    table3,
    exact,
    exact_metrics,
    quality,
    long_runs,
    convergence,
    fig1_hv,
    fig2,
    fig3,
    fig4,
    |raw, _, out| {
        out.extend(regret_tables::build(raw));
        out.push(claims::table(raw));
    },
];

/// Builds every table of the report from the raw data, in report order.
pub fn build(raw: &RawData) -> Vec<Table> {
    let mut tables = Vec::new();
    if let Some(plan) = raw.plan.as_ref() {
        for section in SECTIONS {
            section(raw, plan, &mut tables);
        }
    }
    tables
}

/// Front points, error ratio, spacing (raw and normalized) and hypervolume of one
/// metric group.
fn metric_cells(raw: &RawData, keep: impl Fn(&MetricRecord) -> bool + Copy) -> Vec<String> {
    vec![
        cell(
            &metric_values(raw, keep, |m| Some(m.front_size as f64)),
            COUNT,
        ),
        cell(&metric_values(raw, keep, |m| m.error_ratio), RATIO),
        cell(&metric_values(raw, keep, |m| m.spacing), SPACING),
        cell(&metric_values(raw, keep, |m| m.spacing_normalized), RATIO),
        cell(&metric_values(raw, keep, |m| m.hypervolume), RATIO),
    ]
}

fn coverage_table(raw: &RawData, id: &str, title: &str, experiment: &str, robots: usize) -> Table {
    let cs = configs();
    let mut header = vec!["SC(row, column)".to_string()];
    header.extend(cs.iter().map(|c| c.label.clone()));
    let mut t = Table::new(id, title, &header);
    for a in &cs {
        let mut row = vec![a.label.clone()];
        for b in &cs {
            row.push(if a.id == b.id {
                "-".into()
            } else {
                cell(
                    &coverage_values(raw, experiment, robots, &a.id, &b.id),
                    Format::Fixed(2),
                )
            });
        }
        t.rows.push(row);
    }
    t
}

/// The seeds scanned at the smallest size.
fn seeds(raw: &RawData, plan: &Plan, out: &mut Vec<Table>) {
    let mut t = Table::new(
        "seeds",
        &format!(
            "Seeds scanned at {} robots (D = {}): true front by exhaustive enumeration, and whether the exact method gives the same front",
            plan.small.size.robots, plan.small.size.demand
        ),
        &["Seed", "Candidates", "True front points", "Exact = enumerated", "Used"],
    );
    for s in &raw.seed_scan {
        t.rows.push(vec![
            s.seed.to_string(),
            s.candidates.to_string(),
            s.true_front_size.to_string(),
            if s.exact_matches { "yes" } else { "NO" }.into(),
            if s.used {
                "yes"
            } else {
                "no (no feasible coalition)"
            }
            .into(),
        ]);
    }
    out.push(t);
}

/// Table II and its set coverage.
fn table2(raw: &RawData, plan: &Plan, out: &mut Vec<Table>) {
    let used = scanned_seeds(raw, true);
    let mut t = Table::new(
        "table2",
        &format!(
            "Table II: {} robots, population {}, {} iterations, against the enumerated true front (seeds {})",
            plan.small.size.robots,
            plan.small.population,
            plan.small.iterations,
            seed_list(&used)
        ),
        &["Algorithm", "Front points", "Error ratio", "Spacing", "Spacing (normalized)", "Hypervolume"],
    );
    for c in &configs() {
        let mut row = vec![c.label.clone()];
        row.extend(metric_cells(raw, |m| {
            m.experiment == "small" && m.reference == "true" && m.config == c.id
        }));
        t.rows.push(row);
    }
    out.push(t);
    out.push(coverage_table(
        raw,
        "table2_sc",
        &format!("Table II (set coverage): {} robots, SC(row, column) = share of the column's front weakly dominated by the row's", plan.small.size.robots),
        "small",
        plan.small.size.robots,
    ));
}

/// Tables III and IV, and Table III's set coverage per size.
fn table3(raw: &RawData, plan: &Plan, out: &mut Vec<Table>) {
    let exact_sizes: Vec<usize> = raw
        .exact
        .iter()
        .filter(|e| e.front_size.is_some())
        .map(|e| e.robots)
        .collect();
    let mut t = Table::new(
        "table3",
        &format!(
            "Tables III and IV: population {}, {} iterations, seeds {}; error ratio against the union of the six fronts and, where computed, against the exact front",
            plan.population,
            plan.iterations,
            seed_list(&plan.seeds)
        ),
        &[
            "Robots",
            "Algorithm",
            "Front points",
            "Error ratio (union)",
            "Error ratio (exact)",
            "Spacing",
            "Spacing (normalized)",
            "Hypervolume (union)",
        ],
    );
    for size in large_sizes(raw) {
        for c in &configs() {
            let cells = metric_cells(raw, metric_of("quality", "union", size.robots, &c.id));
            let exact = if exact_sizes.contains(&size.robots) {
                let keep = metric_of("exact", "exact", size.robots, &c.id);
                cell(&metric_values(raw, keep, |m| m.error_ratio), RATIO)
            } else {
                "not computed".into()
            };
            let mut row = vec![size.robots.to_string(), c.label.clone()];
            row.extend([cells[0].clone(), cells[1].clone(), exact]);
            row.extend(cells[2..].iter().cloned());
            t.rows.push(row);
        }
    }
    out.push(t);
    for size in large_sizes(raw) {
        out.push(coverage_table(
            raw,
            &format!("table3_sc_{}", size.robots),
            &format!(
                "Table III (set coverage): {} robots, SC(row, column)",
                size.robots
            ),
            "quality",
            size.robots,
        ));
    }
}

/// The exact reference fronts.
fn exact(raw: &RawData, _: &Plan, out: &mut Vec<Table>) {
    let mut t = Table::new(
        "exact",
        "Exact reference fronts (epsilon-constraint sweep over arrival time and robot count, integer programs by microlp)",
        &[
            "Robots",
            "D",
            "Seed",
            "Candidates",
            "Exact front points",
            "Integer programs",
            "Seconds",
            "Union points",
            "Union points on the exact front",
            "Union points not dominated by it",
        ],
    );
    for e in &raw.exact {
        t.rows.push(vec![
            e.robots.to_string(),
            e.demand.to_string(),
            e.seed.to_string(),
            e.candidates.to_string(),
            e.front_size.map_or_else(
                || format!("failed: {}", e.error.clone().unwrap_or_default()),
                |v| v.to_string(),
            ),
            e.subproblems.map_or_else(|| "-".into(), |v| v.to_string()),
            num(e.seconds, SECONDS),
            e.union_size.to_string(),
            e.union_on_exact.to_string(),
            e.union_violations.to_string(),
        ]);
    }
    out.push(t);
}

/// Every configuration against the exact fronts (and the union on their seeds).
fn exact_metrics(raw: &RawData, plan: &Plan, out: &mut Vec<Table>) {
    let mut sizes: Vec<usize> = raw.exact.iter().map(|e| e.robots).collect();
    sizes.dedup();
    let mut t = Table::new(
        "exact_metrics",
        &format!(
            "Against the exact front (population {}, {} iterations)",
            plan.population, plan.iterations
        ),
        &[
            "Robots",
            "Algorithm",
            "Front points",
            "Error ratio (exact)",
            "Error ratio (union)",
            "Hypervolume (exact)",
            "Hypervolume (union)",
        ],
    );
    for &robots in &sizes {
        let seeds: Vec<u64> = raw
            .exact
            .iter()
            .filter(|e| e.robots == robots && e.front_size.is_some())
            .map(|e| e.seed)
            .collect();
        for c in &configs() {
            let ex = metric_of("exact", "exact", robots, &c.id);
            let un = |m: &MetricRecord| {
                (m.experiment == "exact" || m.experiment == "quality")
                    && m.reference == "union"
                    && m.robots == robots
                    && m.config == c.id
                    && seeds.contains(&m.seed)
            };
            let ([hv_ex, er_ex], [hv_un, er_un]) = (hv_er_cells(raw, ex), hv_er_cells(raw, un));
            t.rows.push(vec![
                robots.to_string(),
                c.label.clone(),
                cell(
                    &metric_values(raw, ex, |m| Some(m.front_size as f64)),
                    COUNT,
                ),
                er_ex,
                er_un,
                hv_ex,
                hv_un,
            ]);
        }
    }
    out.push(t);
}

/// The quality benchmark.
fn quality(raw: &RawData, plan: &Plan, out: &mut Vec<Table>) {
    let mut t = Table::new(
        "quality",
        &format!(
            "Quality benchmark: population {}, {} iterations, seeds {}; hypervolume and error ratio against the union of the six fronts; selected coalition (PROMETHEE II, time weight 1) as medians over the seeds that selected one",
            plan.population,
            plan.iterations,
            seed_list(&plan.seeds)
        ),
        &[&QUALITY_COLUMNS[..], &SELECTION_COLUMNS].concat(),
    );
    for &size in &plan.quality_sizes {
        for c in &configs() {
            let [front, selection @ ..] =
                selection_cells(raw, run_of("quality", size.robots, &c.id));
            let mut row = vec![
                format!("{} ({})", size.robots, size.demand),
                c.label.clone(),
                front,
            ];
            row.extend(hv_er_cells(
                raw,
                metric_of("quality", "union", size.robots, &c.id),
            ));
            row.extend(selection);
            t.rows.push(row);
        }
    }
    out.push(t);
}

/// The configurations of the long runs' tables: the six and the long NSGA-II runs.
fn long_ids() -> Vec<Config> {
    let mut ids = configs();
    ids.push(long_config(Profile::Scaled));
    ids.push(long_config(Profile::Paper));
    ids
}

/// The 100-iteration runs and the long NSGA-II runs at the largest size.
fn long_runs(raw: &RawData, plan: &Plan, out: &mut Vec<Table>) {
    let Some(largest) = plan.largest() else {
        return;
    };
    let mut t = Table::new(
        "long",
        &format!(
            "{} robots: the 100-iteration runs and NSGA-II run for {} generations, all against the union of all eight fronts",
            largest.robots, plan.long_generations
        ),
        &["Algorithm", "Iterations", "Evaluations", "Front points", "Hypervolume (union of all)", "Error ratio (union of all)", "Seconds"],
    );
    for c in &long_ids() {
        let met = |m: &MetricRecord| {
            m.experiment == "long" && m.reference == "union+long" && m.config == c.id
        };
        let run = |r: &RunRecord| {
            (r.experiment == "quality" || r.experiment == "long")
                && r.robots == largest.robots
                && r.config == c.id
        };
        let mut row = vec![
            c.label.clone(),
            median_cell(
                &run_values(raw, run, |r| Some(r.iterations as f64)),
                Format::Fixed(0),
            ),
            median_cell(
                &run_values(raw, run, |r| Some(r.evaluations as f64)),
                Format::Fixed(0),
            ),
            cell(
                &metric_values(raw, met, |m| Some(m.front_size as f64)),
                COUNT,
            ),
        ];
        row.extend(hv_er_cells(raw, met));
        row.push(cell(&run_values(raw, run, |r| Some(r.seconds)), SECONDS));
        t.rows.push(row);
    }
    out.push(t);
}

/// Hypervolume after some iterations at the largest size.
fn convergence(raw: &RawData, plan: &Plan, out: &mut Vec<Table>) {
    let Some(largest) = plan.largest() else {
        return;
    };
    let mut marks: Vec<usize> = [0usize, 10, 20, 50, 100]
        .into_iter()
        .filter(|&i| i <= plan.iterations)
        .collect();
    if !marks.contains(&plan.iterations) {
        marks.push(plan.iterations);
    }
    let mut header: Vec<String> = vec!["Algorithm".into()];
    header.extend(marks.iter().map(|i| format!("HV at iteration {i}")));
    header.push("HV at the end".into());
    let mut t = Table::new(
        "convergence",
        &format!(
            "Convergence at {} robots: hypervolume of the front after some iterations (population {}), against the final union of all eight fronts; median [min, max] over the seeds",
            largest.robots, plan.population
        ),
        &header,
    );
    for c in &long_ids() {
        let of = |it: usize| -> Vec<Option<f64>> {
            let at = raw
                .convergence
                .iter()
                .filter(|r| r.config == c.id && r.iteration == it);
            at.map(|r| Some(r.hypervolume)).collect()
        };
        let mut row = vec![c.label.clone()];
        row.extend(marks.iter().map(|&it| cell(&of(it), RATIO)));
        let last: Vec<Option<f64>> = plan
            .seeds
            .iter()
            .map(|&seed| {
                let runs = raw
                    .convergence
                    .iter()
                    .filter(|r| r.config == c.id && r.seed == seed);
                runs.max_by_key(|r| r.iteration).map(|r| r.hypervolume)
            })
            .collect();
        row.push(cell(&last, RATIO));
        t.rows.push(row);
    }
    out.push(t);
}

/// Fig. 1's hypervolumes.
fn fig1_hv(raw: &RawData, plan: &Plan, out: &mut Vec<Table>) {
    let mut header: Vec<String> = vec!["Algorithm".into()];
    header.extend(plan.fig1.at.iter().map(|i| format!("Iteration {i}")));
    let mut t = Table::new(
        "fig1_hv",
        &format!(
            "Fig. 1 data: {} robots, population {}: hypervolume (front points) of the front at each iteration, against the union of the final fronts",
            plan.fig1.size.robots, plan.fig1.population
        ),
        &header,
    );
    for c in &configs() {
        let mut row = vec![c.label.clone()];
        for &it in &plan.fig1.at {
            let snapshot = raw
                .snapshots
                .iter()
                .find(|s| s.config == c.id && s.iteration == it);
            row.push(snapshot.map_or_else(
                || "n/a".into(),
                |s| format!("{} ({})", num(s.hypervolume, RATIO), s.points.len()),
            ));
        }
        t.rows.push(row);
    }
    out.push(t);
}

/// Fig. 2's processing times.
fn fig2(raw: &RawData, plan: &Plan, out: &mut Vec<Table>) {
    let mut header: Vec<String> = vec!["Algorithm".into()];
    header.extend(
        plan.scaling_sizes
            .iter()
            .map(|s| format!("{} robots (s)", s.robots)),
    );
    let mut t = Table::new(
        "fig2",
        &format!(
            "Fig. 2 data: processing time (filtering, search, ranking) in seconds, population {}, {} iterations, seeds {}",
            plan.population,
            plan.iterations,
            seed_list(&plan.timing_seeds)
        ),
        &header,
    );
    for c in scaling_configs() {
        let mut row = vec![c.label.clone()];
        for s in &plan.scaling_sizes {
            let keep = run_of("scaling", s.robots, &c.id);
            row.push(cell(&run_values(raw, keep, |r| Some(r.seconds)), SECONDS));
        }
        t.rows.push(row);
    }
    out.push(t);
}

/// QMOPSO in both profiles (the configurations of Figs. 3 and 4).
fn qmopso_configs() -> [Config; 2] {
    [Profile::Scaled, Profile::Paper].map(|p| Config::new(Algorithm::Qmopso, p))
}

/// Fig. 3's feasibility check against the repository update.
fn fig3(raw: &RawData, plan: &Plan, out: &mut Vec<Table>) {
    let mut t = Table::new(
        "fig3",
        &format!(
            "Fig. 3 data: {} robots, {} iterations: seconds per run spent in the feasibility check and in the repository (archive) update",
            plan.popsize_size.robots, plan.iterations
        ),
        &[
            "Algorithm",
            "Population",
            "Feasibility check (s)",
            "Repository update (s)",
            "Feasibility share of the two",
            "Whole evaluation (s)",
            "Processing time (s)",
            "Feasibility share of processing time",
        ],
    );
    for c in qmopso_configs() {
        for &p in &plan.populations {
            let keep =
                |r: &RunRecord| r.experiment == "popsize" && r.population == p && r.config == c.id;
            let values = |f: fn(&RunRecord) -> Option<f64>| run_values(raw, keep, f);
            t.rows.push(vec![
                c.label.clone(),
                p.to_string(),
                cell(&values(|r| Some(r.t_feasibility)), SECONDS),
                cell(&values(|r| Some(r.t_repository)), SECONDS),
                cell(
                    &values(|r| share(r.t_feasibility, r.t_feasibility + r.t_repository)),
                    RATIO,
                ),
                cell(&values(|r| Some(r.t_evaluate)), SECONDS),
                cell(&values(|r| Some(r.seconds)), SECONDS),
                cell(&values(|r| share(r.t_feasibility, r.seconds)), RATIO),
            ]);
        }
    }
    out.push(t);
}

/// Fig. 4's filtering time against the processing time.
fn fig4(raw: &RawData, plan: &Plan, out: &mut Vec<Table>) {
    let mut t = Table::new(
        "fig4",
        "Fig. 4 data: filtering time against the whole processing time (QMOPSO, filter on)",
        &[
            "Algorithm",
            "Robots",
            "Filtering (s)",
            "Processing time (s)",
            "Filtering share",
        ],
    );
    for c in qmopso_configs() {
        for s in &plan.scaling_sizes {
            let values = |f: fn(&RunRecord) -> Option<f64>| {
                run_values(raw, run_of("scaling", s.robots, &c.id), f)
            };
            t.rows.push(vec![
                c.label.clone(),
                s.robots.to_string(),
                cell(&values(|r| Some(r.t_filter)), SECONDS),
                cell(&values(|r| Some(r.seconds)), SECONDS),
                cell(&values(|r| share(r.t_filter, r.seconds)), Format::Sig(2)),
            ]);
        }
    }
    out.push(t);
}
