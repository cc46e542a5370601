//! What every table builder of the report shares ([`super::tables`],
//! [`super::regret_tables`], [`super::claims`]): the table type, the number
//! formats, and the selection of raw records whose values fill a cell.
//!
//! Cells of repeated measurements are `median [min, max]` over the seeds, with
//! ` (k/n)` when only k of the n runs had a value (an empty front has no error
//! ratio, a front of fewer than 2 points no spacing) and `n/a` when none had.
use super::experiment_plan::{Config, Size};
use super::experiments::{long_config, scaling_configs};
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
    /// An empty table with these headers.
    pub(super) fn new<S: AsRef<str>>(id: &str, title: &str, header: &[S]) -> Table {
        Table {
            id: id.into(),
            title: title.into(),
            header: header.iter().map(|s| s.as_ref().to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// The table as Markdown: a marker comment, the caption in bold, the table.
    pub fn markdown(&self) -> String {
        let row = |cells: &[String]| {
            let cells: Vec<String> = cells.iter().map(|c| c.replace('|', "\\|")).collect();
            format!("| {} |\n", cells.join(" | "))
        };
        let mut out = format!("<!-- table: {} -->\n**{}**\n\n", self.id, self.title);
        out.push_str(&row(&self.header));
        out.push_str(&format!("|{}\n", " --- |".repeat(self.header.len())));
        for r in &self.rows {
            out.push_str(&row(r));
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

/// The seeds as `1, 2, 3`.
pub fn seed_list(seeds: &[u64]) -> String {
    let v: Vec<String> = seeds.iter().map(u64::to_string).collect();
    v.join(", ")
}

/// The seeds of the smallest size's scan that are used (or, with `used` false,
/// skipped).
pub fn scanned_seeds(raw: &RawData, used: bool) -> Vec<u64> {
    let scanned = raw.seed_scan.iter().filter(|s| s.used == used);
    scanned.map(|s| s.seed).collect()
}

/// The first columns of the quality tables: size, algorithm, front size and the
/// metrics against the union.
pub const QUALITY_COLUMNS: [&str; 5] = [
    "Robots (D)",
    "Algorithm",
    "Front points",
    "Hypervolume (union)",
    "Error ratio (union)",
];

/// The last columns of the quality tables: the cells of [`selection_cells`]
/// after the front size.
pub const SELECTION_COLUMNS: [&str; 4] = [
    "Selected time (s)",
    "Selected cost",
    "Selected robots",
    "Seeds with a selection",
];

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

/// The records of one experiment, reference set, size and configuration.
pub fn metric_of<'a>(
    experiment: &'a str,
    reference: &'a str,
    robots: usize,
    config: &'a str,
) -> impl Fn(&MetricRecord) -> bool + Copy + 'a {
    move |m| {
        m.experiment == experiment
            && m.reference == reference
            && m.robots == robots
            && m.config == config
    }
}

/// The runs of one experiment, size and configuration.
pub fn run_of<'a>(
    experiment: &'a str,
    robots: usize,
    config: &'a str,
) -> impl Fn(&RunRecord) -> bool + Copy + 'a {
    move |r| r.experiment == experiment && r.robots == robots && r.config == config
}

/// The median front size of the runs, then their selected coalition: median
/// time, cost and robots over the runs that selected one, and `selected/runs`.
pub fn selection_cells(raw: &RawData, run: impl Fn(&RunRecord) -> bool + Copy) -> [String; 5] {
    let runs = run_values(raw, run, |r| Some(r.front_size as f64));
    let selected = run_values(raw, run, |r| r.selected_time)
        .iter()
        .flatten()
        .count();
    [
        median_cell(&runs, COUNT),
        median_cell(&run_values(raw, run, |r| r.selected_time), OBJECTIVE),
        median_cell(&run_values(raw, run, |r| r.selected_cost), OBJECTIVE),
        median_cell(
            &run_values(raw, run, |r| r.selected_robots.map(|v| v as f64)),
            COUNT,
        ),
        format!("{selected}/{}", runs.len()),
    ]
}

/// Hypervolume and error ratio cells of the metric records matching `keep`.
pub fn hv_er_cells(raw: &RawData, keep: impl Fn(&MetricRecord) -> bool + Copy) -> [String; 2] {
    [
        cell(&metric_values(raw, keep, |m| m.hypervolume), RATIO),
        cell(&metric_values(raw, keep, |m| m.error_ratio), RATIO),
    ]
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

/// `part / whole`, none when the whole is 0.
pub fn share(part: f64, whole: f64) -> Option<f64> {
    (whole > 0.0).then(|| part / whole)
}
