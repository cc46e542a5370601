//! The raw numbers of an evaluation: every run, every metric, every coverage pair,
//! every snapshot. They are written to `DIR/raw/` as JSON (all of it, in
//! `raw.json`) and as CSV (one file per record kind), and every table of the
//! report is computed from them ([`super::tables::build`]).
use super::experiment_plan::Plan;
use crate::core::metrics::Point;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// One optimizer run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Unique id: `experiment/robots/seed/config[/population][/rREPEAT]`.
    pub id: String,
    /// Which run of a repeated timing case (0: the first, or not repeated).
    #[serde(default)]
    pub repeat: usize,
    /// `small`, `quality`, `long`, `exact`, `fig1`, `scaling`, `popsize`.
    pub experiment: String,
    /// Robots in the fleet.
    pub robots: usize,
    /// Generator demand.
    pub demand: u32,
    /// Scenario seed (also the optimizer's seed).
    pub seed: u64,
    /// Configuration id ([`super::experiment_plan::Config::id`]).
    pub config: String,
    /// Population size.
    pub population: usize,
    /// Iterations done.
    pub iterations: usize,
    /// Candidates the optimizer saw (after filtering, if on).
    pub candidates: usize,
    /// Coalitions evaluated.
    pub evaluations: u64,
    /// Processing time (filtering, search, ranking), seconds.
    pub seconds: f64,
    /// CPU time of the solving thread, seconds (the timing experiments only;
    /// see [`super::cpu`]).
    #[serde(default)]
    pub cpu_seconds: Option<f64>,
    /// Filtering, seconds.
    pub t_filter: f64,
    /// Evaluation (objectives and feasibility), seconds.
    pub t_evaluate: f64,
    /// Feasibility check inside the evaluation, seconds.
    pub t_feasibility: f64,
    /// Repository / archive updates, seconds.
    pub t_repository: f64,
    /// PROMETHEE II ranking, seconds.
    pub t_ranking: f64,
    /// Repair and trim (scaled QMOPSO), seconds.
    pub t_repair: f64,
    /// Points on the final front.
    pub front_size: usize,
    /// Arrival time of the selected coalition, seconds (none selected: empty).
    pub selected_time: Option<f64>,
    /// Cost of the selected coalition.
    pub selected_cost: Option<f64>,
    /// Members of the selected coalition.
    pub selected_robots: Option<usize>,
}

/// The metrics of one run's front against one reference set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricRecord {
    /// The run ([`RunRecord::id`]).
    pub run: String,
    /// Experiment of the run.
    pub experiment: String,
    /// Robots.
    pub robots: usize,
    /// Scenario seed.
    pub seed: u64,
    /// Configuration id.
    pub config: String,
    /// `true` (enumerated), `exact` (integer programming), `union` (of the six
    /// configurations) or `union+long` (with the long NSGA-II runs).
    pub reference: String,
    /// Points of the reference set.
    pub reference_size: usize,
    /// Distinct non-dominated points of the front.
    pub front_size: usize,
    /// Error ratio (empty front: none).
    pub error_ratio: Option<f64>,
    /// Schott spacing on raw objectives (fewer than 2 points: none).
    pub spacing: Option<f64>,
    /// Spacing on objectives normalized by the reference's ideal and nadir.
    pub spacing_normalized: Option<f64>,
    /// Hypervolume normalized by the reference's ideal and nadir, reference
    /// point 1.1 (empty reference: none).
    pub hypervolume: Option<f64>,
}

/// Set coverage `SC(a, b)` on one scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoverageRecord {
    /// Experiment.
    pub experiment: String,
    /// Robots.
    pub robots: usize,
    /// Scenario seed.
    pub seed: u64,
    /// Covering configuration.
    pub a: String,
    /// Covered configuration.
    pub b: String,
    /// Share of b's points weakly dominated by a point of a (b empty: none).
    pub value: Option<f64>,
}

/// One point of a hypervolume-against-evaluations curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceRecord {
    /// Experiment (`quality` for the 100-iteration runs, `long` for the long ones).
    pub experiment: String,
    /// Robots.
    pub robots: usize,
    /// Scenario seed.
    pub seed: u64,
    /// Configuration id.
    pub config: String,
    /// Iteration after which the front was taken.
    pub iteration: usize,
    /// Coalitions evaluated until then.
    pub evaluations: u64,
    /// Hypervolume of the front then, against the final `union+long` reference.
    pub hypervolume: f64,
    /// Points on the front then.
    pub front_size: usize,
}

/// A front recorded at one iteration (Fig. 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SnapshotRecord {
    /// Configuration id.
    pub config: String,
    /// Robots.
    pub robots: usize,
    /// Scenario seed.
    pub seed: u64,
    /// Iteration (0 = after initialization).
    pub iteration: usize,
    /// Coalitions evaluated until then.
    pub evaluations: u64,
    /// Hypervolume against the union of the final fronts of all configurations.
    pub hypervolume: f64,
    /// The front's objective vectors `[time s, cost, robots]`.
    pub points: Vec<Point>,
}

/// One exact reference front.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExactRecord {
    /// Robots.
    pub robots: usize,
    /// Demand.
    pub demand: u32,
    /// Scenario seed.
    pub seed: u64,
    /// Candidates after filtering.
    pub candidates: usize,
    /// Points on the exact front (none when it failed).
    pub front_size: Option<usize>,
    /// Integer programs solved.
    pub subproblems: Option<u64>,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Why it failed, if it did.
    pub error: Option<String>,
    /// Points of the union of the six configurations' fronts.
    pub union_size: usize,
    /// Union points that are on the exact front.
    pub union_on_exact: usize,
    /// Union points that no exact point weakly dominates (0 unless the exact
    /// method is wrong).
    pub union_violations: usize,
    /// For enumerable instances: whether the exact front equals the enumerated one.
    pub matches_enumeration: Option<bool>,
}

/// One seed scanned at the smallest size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedRecord {
    /// Robots.
    pub robots: usize,
    /// Demand.
    pub demand: u32,
    /// Seed.
    pub seed: u64,
    /// Candidates after filtering.
    pub candidates: usize,
    /// Points on the enumerated true front (0: no feasible coalition).
    pub true_front_size: usize,
    /// Whether the exact method gave the same front.
    pub exact_matches: bool,
    /// Whether the seed is used for Table II.
    pub used: bool,
}

/// A front kept in the raw files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrontRecord {
    /// A run id, or `true/ROBOTS/SEED`, `exact/ROBOTS/SEED`.
    pub id: String,
    /// Objective vectors.
    pub points: Vec<Point>,
}

/// A figure written by the evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FigureRecord {
    /// Short id (`fig2`, ...), also the file stem under `figures/`.
    pub id: String,
    /// Title drawn on the figure.
    pub title: String,
    /// Paths relative to the output folder (SVG, then PNG).
    pub files: Vec<String>,
}

/// Everything measured, as written to `raw/raw.json`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RawData {
    /// The plan that was run.
    pub plan: Option<Plan>,
    /// The command line.
    pub command: String,
    /// Wall time of the whole evaluation, seconds.
    pub wall_seconds: f64,
    /// Every optimizer run.
    pub runs: Vec<RunRecord>,
    /// Every metric record.
    pub metrics: Vec<MetricRecord>,
    /// Every coverage pair.
    pub coverage: Vec<CoverageRecord>,
    /// Hypervolume-against-evaluations curves.
    pub convergence: Vec<ConvergenceRecord>,
    /// Fig. 1 snapshots.
    pub snapshots: Vec<SnapshotRecord>,
    /// Exact reference fronts.
    pub exact: Vec<ExactRecord>,
    /// The smallest size's seed scan.
    pub seed_scan: Vec<SeedRecord>,
    /// Final fronts and reference fronts.
    pub fronts: Vec<FrontRecord>,
    /// The figures.
    pub figures: Vec<FigureRecord>,
    /// The regret of every selected coalition.
    #[serde(default)]
    pub regret: Vec<RegretRecord>,
    /// Whether each selected coalition of the regret runs staffs every sub-task.
    #[serde(default)]
    pub staffing: Vec<StaffingRecord>,
}

/// The selected coalition of one algorithm under one weight vector against the
/// reference choice under the same weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegretRecord {
    /// Coverage mode (`task` or `subtasks`).
    pub coverage: String,
    /// Robots.
    pub robots: usize,
    /// Demand.
    pub demand: u32,
    /// Scenario seed.
    pub seed: u64,
    /// Configuration id, or `nearest-first`.
    pub config: String,
    /// Weight vector (time, cost, robots) as `1-0-0`.
    pub weights: String,
    /// `exact front` (the exact front's PROMETHEE II choice), `exact extremes`
    /// (the proven single-objective optima) or `best found` (some extreme not
    /// proven: the best value known, from the extremes and every front of the
    /// scenario).
    pub reference: String,
    /// Selected time, cost and robot count (`None`: nothing selected).
    pub selected: Option<Point>,
    /// Reference value of each objective the weight vector puts first.
    pub optimal: [Option<f64>; 3],
    /// `selected / optimal` of each objective the weight vector puts first.
    pub ratio: [Option<f64>; 3],
}

/// Whether a selected coalition staffs every sub-task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StaffingRecord {
    /// Coverage mode the coalition was selected in.
    pub coverage: String,
    /// Robots.
    pub robots: usize,
    /// Demand.
    pub demand: u32,
    /// Scenario seed.
    pub seed: u64,
    /// Configuration id, or `nearest-first`.
    pub config: String,
    /// Weight vector as `1-0-0`.
    pub weights: String,
    /// The answer's sub-task split has every sub-task `covered`.
    pub split_covered: bool,
    /// An assignment of the members to the sub-tasks covers every sub-task,
    /// locational constraints included (decided exactly, coverage `subtasks`).
    pub staffable: bool,
}

/// A value as a CSV field: `None` is empty, floats in Rust's shortest round-trip
/// form.
pub trait CsvField {
    /// The field's text.
    fn field(&self) -> String;
}

impl CsvField for f64 {
    fn field(&self) -> String {
        format!("{self}")
    }
}
impl CsvField for u64 {
    fn field(&self) -> String {
        self.to_string()
    }
}
impl CsvField for usize {
    fn field(&self) -> String {
        self.to_string()
    }
}
impl CsvField for u32 {
    fn field(&self) -> String {
        self.to_string()
    }
}
impl CsvField for bool {
    fn field(&self) -> String {
        self.to_string()
    }
}
impl CsvField for String {
    fn field(&self) -> String {
        if self.contains([',', '"', '\n']) {
            format!("\"{}\"", self.replace('"', "\"\""))
        } else {
            self.clone()
        }
    }
}
impl<T: CsvField> CsvField for Option<T> {
    fn field(&self) -> String {
        self.as_ref().map(CsvField::field).unwrap_or_default()
    }
}

/// Builds CSV text from a header and rows of fields.
fn csv(header: &[&str], rows: impl Iterator<Item = Vec<String>>) -> String {
    let mut out = header.join(",");
    out.push('\n');
    for row in rows {
        let _ = writeln!(out, "{}", row.join(","));
    }
    out
}

/// The CSV of `records` with one column per named field, headed by the field
/// names.
macro_rules! fields_csv {
    ($records:expr => $($field:ident),+ $(,)?) => {
        csv(
            &[$(stringify!($field)),+],
            $records.iter().map(|r| vec![$(r.$field.field()),+]),
        )
    };
}

impl RawData {
    /// `regret.csv`: the selection's and the reference's objectives and their
    /// ratios as three columns each.
    fn regret_csv(&self) -> String {
        let header = "coverage,robots,demand,seed,config,weights,reference,\
            selected_time,selected_cost,selected_robots,optimal_time,optimal_cost,optimal_robots,\
            ratio_time,ratio_cost,ratio_robots";
        csv(
            &[header],
            self.regret.iter().map(|r| {
                let mut row = vec![
                    r.coverage.field(),
                    r.robots.field(),
                    r.demand.field(),
                    r.seed.field(),
                    r.config.field(),
                    r.weights.field(),
                    r.reference.field(),
                ];
                row.extend((0..3).map(|k| r.selected.map(|p| p[k]).field()));
                row.extend(r.optimal.iter().map(CsvField::field));
                row.extend(r.ratio.iter().map(CsvField::field));
                row
            }),
        )
    }

    /// `snapshots.csv`: one row per point of each snapshot.
    fn snapshots_csv(&self) -> String {
        let header = "config,robots,seed,iteration,evaluations,hypervolume,time,cost,robot_count";
        let rows = self.snapshots.iter().flat_map(|s| {
            s.points.iter().map(move |p| {
                let mut row = vec![s.config.field(), s.robots.field(), s.seed.field()];
                row.extend([
                    s.iteration.field(),
                    s.evaluations.field(),
                    s.hypervolume.field(),
                ]);
                row.extend(p.iter().map(CsvField::field));
                row
            })
        });
        csv(&[header], rows)
    }

    /// The CSV files of the raw data: `(file name, contents)`.
    pub fn csv_files(&self) -> Vec<(&'static str, String)> {
        let staffing = fields_csv!(self.staffing =>
            coverage, robots, demand, seed, config, weights, split_covered, staffable);
        let runs = fields_csv!(self.runs =>
            id, experiment, robots, demand, seed, config, population, iterations, candidates,
            evaluations, seconds, cpu_seconds, t_filter, t_evaluate, t_feasibility, t_repository,
            t_ranking, t_repair, front_size, selected_time, selected_cost, selected_robots);
        let metrics = fields_csv!(self.metrics =>
            run, experiment, robots, seed, config, reference, reference_size, front_size,
            error_ratio, spacing, spacing_normalized, hypervolume);
        let coverage = fields_csv!(self.coverage => experiment, robots, seed, a, b, value);
        let convergence = fields_csv!(self.convergence =>
            experiment, robots, seed, config, iteration, evaluations, hypervolume, front_size);
        let exact = fields_csv!(self.exact =>
            robots, demand, seed, candidates, front_size, subproblems, seconds, error, union_size,
            union_on_exact, union_violations, matches_enumeration);
        let seeds = fields_csv!(self.seed_scan =>
            robots, demand, seed, candidates, true_front_size, exact_matches, used);
        vec![
            ("regret.csv", self.regret_csv()),
            ("staffing.csv", staffing),
            ("runs.csv", runs),
            ("metrics.csv", metrics),
            ("coverage.csv", coverage),
            ("convergence.csv", convergence),
            ("snapshots.csv", self.snapshots_csv()),
            ("exact.csv", exact),
            ("seeds.csv", seeds),
        ]
    }
}
