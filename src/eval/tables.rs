//! The report's tables, computed from the raw data only (so that the Markdown and
//! the raw files agree by construction, and a reader can recompute every cell).
//!
//! Cells of repeated measurements are `median [min, max]` over the seeds, with
//! ` (k/n)` when only k of the n runs had a value (an empty front has no error
//! ratio, a front of fewer than 2 points no spacing) and `n/a` when none had.
use super::claims;
use super::experiments::{long_config, scaling_configs};
use super::plan::{configs, Config, Size};
use super::raw::{MetricRecord, RawData, RunRecord};
use super::stats::{cell, median_cell, Format};
use crate::core::solve::Profile;
use serde::{Deserialize, Serialize};

/// Error ratio, set coverage and hypervolume: 3 decimals.
pub const RATIO: Format = Format::Fixed(3);
/// Spacing on raw objectives: 2 decimals (as the paper).
pub const SPACING: Format = Format::Fixed(2);
/// Seconds: 3 significant digits.
pub const SECONDS: Format = Format::Sig(3);
/// Counts and medians of counts: 1 decimal.
pub const COUNT: Format = Format::Fixed(1);
/// Objective values of a selected coalition: 1 decimal.
pub const OBJECTIVE: Format = Format::Fixed(1);

/// One table of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table {
    /// Id (the Markdown marks the table with `<!-- table: ID -->`).
    pub id: String,
    /// Caption.
    pub title: String,
    /// Column headers.
    pub header: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    pub(super) fn new(id: &str, title: &str, header: &[&str]) -> Table {
        Table {
            id: id.into(),
            title: title.into(),
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// The table as Markdown: a marker comment, the caption in bold, the table.
    pub fn markdown(&self) -> String {
        let esc = |s: &str| s.replace('|', "\\|");
        let mut out = format!("<!-- table: {} -->\n**{}**\n\n", self.id, self.title);
        out.push_str(&format!(
            "| {} |\n",
            self.header
                .iter()
                .map(|h| esc(h))
                .collect::<Vec<_>>()
                .join(" | ")
        ));
        out.push_str(&format!("|{}\n", " --- |".repeat(self.header.len())));
        for row in &self.rows {
            out.push_str(&format!(
                "| {} |\n",
                row.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | ")
            ));
        }
        out
    }
}

/// Every configuration that can appear in the raw data, for its label.
pub fn all_configs() -> Vec<Config> {
    let mut c = scaling_configs();
    c.push(long_config(Profile::Scaled));
    c.push(long_config(Profile::Paper));
    c
}

/// The label of a configuration id (the id itself when unknown).
pub fn label(id: &str) -> String {
    all_configs()
        .into_iter()
        .find(|c| c.id == id)
        .map_or_else(|| id.to_string(), |c| c.label)
}

/// Metric values of the records matching `keep`, one per record.
pub fn metric_values(
    raw: &RawData,
    keep: impl Fn(&MetricRecord) -> bool,
    field: impl Fn(&MetricRecord) -> Option<f64>,
) -> Vec<Option<f64>> {
    raw.metrics.iter().filter(|m| keep(m)).map(field).collect()
}

/// Run values of the runs matching `keep`, one per run.
pub fn run_values(
    raw: &RawData,
    keep: impl Fn(&RunRecord) -> bool,
    field: impl Fn(&RunRecord) -> Option<f64>,
) -> Vec<Option<f64>> {
    raw.runs.iter().filter(|r| keep(r)).map(field).collect()
}

/// Coverage values `SC(a, b)` of an experiment and size over the seeds.
pub fn coverage_values(
    raw: &RawData,
    experiment: &str,
    robots: usize,
    a: &str,
    b: &str,
) -> Vec<Option<f64>> {
    raw.coverage
        .iter()
        .filter(|c| c.experiment == experiment && c.robots == robots && c.a == a && c.b == b)
        .map(|c| c.value)
        .collect()
}

/// Error ratio, spacing (raw and normalized) and hypervolume of one metric group.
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
    let mut t = Table {
        id: id.into(),
        title: title.into(),
        header,
        rows: Vec::new(),
    };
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

/// The sizes of test case 1's larger problems: the quality sizes except the
/// smallest plan's size.
pub fn large_sizes(raw: &RawData) -> Vec<Size> {
    raw.plan.as_ref().map_or_else(Vec::new, |p| {
        p.quality_sizes
            .iter()
            .copied()
            .filter(|s| *s != p.small.size)
            .collect()
    })
}

/// Builds every table of the report from the raw data, in report order.
pub fn build(raw: &RawData) -> Vec<Table> {
    let Some(plan) = raw.plan.as_ref() else {
        return Vec::new();
    };
    let cs = configs();
    let mut tables = Vec::new();

    // Seeds of the smallest size.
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
    tables.push(t);

    // Table II.
    let used: Vec<String> = raw
        .seed_scan
        .iter()
        .filter(|s| s.used)
        .map(|s| s.seed.to_string())
        .collect();
    let mut t = Table::new(
        "table2",
        &format!(
            "Table II: {} robots, population {}, {} iterations, against the enumerated true front (seeds {})",
            plan.small.size.robots,
            plan.small.population,
            plan.small.iterations,
            used.join(", ")
        ),
        &["Algorithm", "Front points", "Error ratio", "Spacing", "Spacing (normalized)", "Hypervolume"],
    );
    for c in &cs {
        let mut row = vec![c.label.clone()];
        row.extend(metric_cells(raw, |m| {
            m.experiment == "small" && m.reference == "true" && m.config == c.id
        }));
        t.rows.push(row);
    }
    tables.push(t);
    tables.push(coverage_table(
        raw,
        "table2_sc",
        &format!("Table II (set coverage): {} robots, SC(row, column) = share of the column's front weakly dominated by the row's", plan.small.size.robots),
        "small",
        plan.small.size.robots,
    ));

    // Tables III and IV.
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
            plan.seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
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
        for c in &cs {
            let keep = |m: &MetricRecord| {
                m.experiment == "quality"
                    && m.reference == "union"
                    && m.robots == size.robots
                    && m.config == c.id
            };
            let cells = metric_cells(raw, keep);
            let exact = if exact_sizes.contains(&size.robots) {
                cell(
                    &metric_values(
                        raw,
                        |m| {
                            m.experiment == "exact"
                                && m.reference == "exact"
                                && m.robots == size.robots
                                && m.config == c.id
                        },
                        |m| m.error_ratio,
                    ),
                    RATIO,
                )
            } else {
                "not computed".into()
            };
            t.rows.push(vec![
                size.robots.to_string(),
                c.label.clone(),
                cells[0].clone(),
                cells[1].clone(),
                exact,
                cells[2].clone(),
                cells[3].clone(),
                cells[4].clone(),
            ]);
        }
    }
    tables.push(t);
    for size in large_sizes(raw) {
        tables.push(coverage_table(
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

    // Exact fronts.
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
            super::stats::num(e.seconds, SECONDS),
            e.union_size.to_string(),
            e.union_on_exact.to_string(),
            e.union_violations.to_string(),
        ]);
    }
    tables.push(t);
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
        for c in &cs {
            let ex = |m: &MetricRecord| {
                m.experiment == "exact"
                    && m.reference == "exact"
                    && m.robots == robots
                    && m.config == c.id
            };
            let un = |m: &MetricRecord| {
                (m.experiment == "exact" || m.experiment == "quality")
                    && m.reference == "union"
                    && m.robots == robots
                    && m.config == c.id
                    && seeds.contains(&m.seed)
            };
            t.rows.push(vec![
                robots.to_string(),
                c.label.clone(),
                cell(
                    &metric_values(raw, ex, |m| Some(m.front_size as f64)),
                    COUNT,
                ),
                cell(&metric_values(raw, ex, |m| m.error_ratio), RATIO),
                cell(&metric_values(raw, un, |m| m.error_ratio), RATIO),
                cell(&metric_values(raw, ex, |m| m.hypervolume), RATIO),
                cell(&metric_values(raw, un, |m| m.hypervolume), RATIO),
            ]);
        }
    }
    tables.push(t);

    // Quality benchmark.
    let mut t = Table::new(
        "quality",
        &format!(
            "Quality benchmark: population {}, {} iterations, seeds {}; hypervolume and error ratio against the union of the six fronts; selected coalition (PROMETHEE II, time weight 1) as medians over the seeds that selected one",
            plan.population,
            plan.iterations,
            plan.seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
        ),
        &[
            "Robots (D)",
            "Algorithm",
            "Front points",
            "Hypervolume (union)",
            "Error ratio (union)",
            "Selected time (s)",
            "Selected cost",
            "Selected robots",
            "Seeds with a selection",
        ],
    );
    for &size in &plan.quality_sizes {
        for c in &cs {
            let run = |r: &RunRecord| {
                r.experiment == "quality" && r.robots == size.robots && r.config == c.id
            };
            let met = |m: &MetricRecord| {
                m.experiment == "quality"
                    && m.reference == "union"
                    && m.robots == size.robots
                    && m.config == c.id
            };
            let runs = run_values(raw, run, |r| Some(r.front_size as f64));
            let selected = run_values(raw, run, |r| r.selected_time)
                .iter()
                .flatten()
                .count();
            t.rows.push(vec![
                format!("{} ({})", size.robots, size.demand),
                c.label.clone(),
                median_cell(&runs, COUNT),
                cell(&metric_values(raw, met, |m| m.hypervolume), RATIO),
                cell(&metric_values(raw, met, |m| m.error_ratio), RATIO),
                median_cell(&run_values(raw, run, |r| r.selected_time), OBJECTIVE),
                median_cell(&run_values(raw, run, |r| r.selected_cost), OBJECTIVE),
                median_cell(
                    &run_values(raw, run, |r| r.selected_robots.map(|v| v as f64)),
                    COUNT,
                ),
                format!("{selected}/{}", runs.len()),
            ]);
        }
    }
    tables.push(t);

    // Long runs.
    if let Some(largest) = plan.largest() {
        let mut t = Table::new(
            "long",
            &format!(
                "{} robots: the 100-iteration runs and NSGA-II run for {} generations, all against the union of all eight fronts",
                largest.robots, plan.long_generations
            ),
            &["Algorithm", "Iterations", "Evaluations", "Front points", "Hypervolume (union of all)", "Error ratio (union of all)", "Seconds"],
        );
        let mut ids: Vec<Config> = cs.clone();
        ids.push(long_config(Profile::Scaled));
        ids.push(long_config(Profile::Paper));
        for c in &ids {
            let met = |m: &MetricRecord| {
                m.experiment == "long" && m.reference == "union+long" && m.config == c.id
            };
            let run = |r: &RunRecord| {
                (r.experiment == "quality" || r.experiment == "long")
                    && r.robots == largest.robots
                    && r.config == c.id
            };
            t.rows.push(vec![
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
                cell(&metric_values(raw, met, |m| m.hypervolume), RATIO),
                cell(&metric_values(raw, met, |m| m.error_ratio), RATIO),
                cell(&run_values(raw, run, |r| Some(r.seconds)), SECONDS),
            ]);
        }
        tables.push(t);

        // Convergence.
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
        let mut t = Table {
            id: "convergence".into(),
            title: format!(
                "Convergence at {} robots: hypervolume of the front after some iterations (population {}), against the final union of all eight fronts; median [min, max] over the seeds",
                largest.robots, plan.population
            ),
            header,
            rows: Vec::new(),
        };
        for c in &ids {
            let mut row = vec![c.label.clone()];
            for &it in &marks {
                let v: Vec<Option<f64>> = raw
                    .convergence
                    .iter()
                    .filter(|r| r.config == c.id && r.iteration == it)
                    .map(|r| Some(r.hypervolume))
                    .collect();
                row.push(cell(&v, RATIO));
            }
            let mut last: Vec<Option<f64>> = Vec::new();
            for &seed in &plan.seeds {
                last.push(
                    raw.convergence
                        .iter()
                        .filter(|r| r.config == c.id && r.seed == seed)
                        .max_by_key(|r| r.iteration)
                        .map(|r| r.hypervolume),
                );
            }
            row.push(cell(&last, RATIO));
            t.rows.push(row);
        }
        tables.push(t);
    }

    // Fig. 1 hypervolumes.
    let mut header: Vec<String> = vec!["Algorithm".into()];
    header.extend(plan.fig1.at.iter().map(|i| format!("Iteration {i}")));
    let mut t = Table {
        id: "fig1_hv".into(),
        title: format!(
            "Fig. 1 data: {} robots, population {}: hypervolume (front points) of the front at each iteration, against the union of the final fronts",
            plan.fig1.size.robots, plan.fig1.population
        ),
        header,
        rows: Vec::new(),
    };
    for c in &cs {
        let mut row = vec![c.label.clone()];
        for &it in &plan.fig1.at {
            row.push(
                raw.snapshots
                    .iter()
                    .find(|s| s.config == c.id && s.iteration == it)
                    .map_or_else(
                        || "n/a".into(),
                        |s| {
                            format!(
                                "{} ({})",
                                super::stats::num(s.hypervolume, RATIO),
                                s.points.len()
                            )
                        },
                    ),
            );
        }
        t.rows.push(row);
    }
    tables.push(t);

    // Fig. 2.
    let mut header: Vec<String> = vec!["Algorithm".into()];
    header.extend(
        plan.scaling_sizes
            .iter()
            .map(|s| format!("{} robots (s)", s.robots)),
    );
    let mut t = Table {
        id: "fig2".into(),
        title: format!(
            "Fig. 2 data: processing time (filtering, search, ranking) in seconds, population {}, {} iterations, seeds {}",
            plan.population,
            plan.iterations,
            plan.timing_seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
        ),
        header,
        rows: Vec::new(),
    };
    for c in scaling_configs() {
        let mut row = vec![c.label.clone()];
        for s in &plan.scaling_sizes {
            row.push(cell(
                &run_values(
                    raw,
                    |r| r.experiment == "scaling" && r.robots == s.robots && r.config == c.id,
                    |r| Some(r.seconds),
                ),
                SECONDS,
            ));
        }
        t.rows.push(row);
    }
    tables.push(t);

    // Fig. 3.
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
    for profile in [Profile::Scaled, Profile::Paper] {
        let c = Config::new(crate::core::solve::Algorithm::Qmopso, profile);
        for &p in &plan.populations {
            let keep =
                |r: &RunRecord| r.experiment == "popsize" && r.population == p && r.config == c.id;
            t.rows.push(vec![
                c.label.clone(),
                p.to_string(),
                cell(&run_values(raw, keep, |r| Some(r.t_feasibility)), SECONDS),
                cell(&run_values(raw, keep, |r| Some(r.t_repository)), SECONDS),
                cell(
                    &run_values(raw, keep, |r| {
                        share(r.t_feasibility, r.t_feasibility + r.t_repository)
                    }),
                    RATIO,
                ),
                cell(&run_values(raw, keep, |r| Some(r.t_evaluate)), SECONDS),
                cell(&run_values(raw, keep, |r| Some(r.seconds)), SECONDS),
                cell(
                    &run_values(raw, keep, |r| share(r.t_feasibility, r.seconds)),
                    RATIO,
                ),
            ]);
        }
    }
    tables.push(t);

    // Fig. 4.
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
    for profile in [Profile::Scaled, Profile::Paper] {
        let c = Config::new(crate::core::solve::Algorithm::Qmopso, profile);
        for s in &plan.scaling_sizes {
            let keep = |r: &RunRecord| {
                r.experiment == "scaling" && r.robots == s.robots && r.config == c.id
            };
            t.rows.push(vec![
                c.label.clone(),
                s.robots.to_string(),
                cell(&run_values(raw, keep, |r| Some(r.t_filter)), SECONDS),
                cell(&run_values(raw, keep, |r| Some(r.seconds)), SECONDS),
                cell(
                    &run_values(raw, keep, |r| share(r.t_filter, r.seconds)),
                    Format::Sig(2),
                ),
            ]);
        }
    }
    tables.push(t);

    tables.extend(super::regret_tables::build(raw));
    tables.push(claims::table(raw));
    tables
}

/// `part / whole`, none when the whole is 0.
pub fn share(part: f64, whole: f64) -> Option<f64> {
    (whole > 0.0).then(|| part / whole)
}
