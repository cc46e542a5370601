//! Builds the report's figures from the raw data and writes them (SVG and PNG)
//! under `DIR/figures/`.
use super::cells::{all_configs, label};
use super::experiment_plan::{configs, Config, Plan};
use super::experiments::scaling_configs;
use super::plots::{
    file_error, save, sequential, Figure, FrontSeries, FrontsChart, Legend, LineChart, Marker,
    PlotError, Series,
};
use super::raw::{FigureRecord, RawData, RunRecord};
use super::stats::median;
use crate::core::solve::{Algorithm, Profile};
use plotters::style::RGBColor;
use std::path::Path;

/// Colour, marker and dash of a configuration, the same in every figure.
pub fn style(id: &str) -> (RGBColor, Marker, bool) {
    let paper = id.contains("-paper");
    let marker = if paper {
        Marker::Triangle
    } else {
        Marker::Circle
    };
    let color = if id.ends_with("-nofilter") {
        return (
            RGBColor(255, 127, 14),
            if paper { Marker::Cross } else { Marker::Square },
            paper,
        );
    } else if id.ends_with("-long") {
        return (
            RGBColor(148, 103, 189),
            if paper { Marker::Cross } else { Marker::Square },
            paper,
        );
    } else if id.starts_with("qmopso") {
        RGBColor(214, 39, 40)
    } else if id.starts_with("nsga2") {
        RGBColor(31, 119, 180)
    } else {
        RGBColor(44, 160, 44)
    };
    (color, marker, paper)
}

fn series(
    id: &str,
    points: Vec<(f64, f64)>,
    whiskers: Vec<(f64, f64, f64)>,
    marker_every: usize,
) -> Series {
    let (color, marker, dashed) = style(id);
    Series {
        label: label(id),
        color,
        dashed,
        marker,
        marker_every,
        points,
        whiskers,
    }
}

/// Median and min-max of `values` (none when empty).
fn mmm(values: &[f64]) -> Option<(f64, f64, f64)> {
    let m = median(values)?;
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((m, lo, hi))
}

/// One figure builder: its figures (file stem and drawing) for the raw data of
/// this plan.
type Builder = fn(&RawData, &Plan) -> Vec<(String, Figure)>;

/// The builders in report order.
const FIGURES: [Builder; 5] = [fig1, fig2, fig3, fig4, convergence];

/// Writes every figure and returns their records.
pub fn write_all(raw: &RawData, dir: &Path) -> Result<Vec<FigureRecord>, PlotError> {
    let Some(plan) = raw.plan.as_ref() else {
        return Ok(Vec::new());
    };
    std::fs::create_dir_all(dir).map_err(|e| file_error(dir, e))?;
    let mut out = Vec::new();
    for (id, fig) in FIGURES.iter().flat_map(|build| build(raw, plan)) {
        let title = match &fig {
            Figure::Lines(c) => c.title.clone(),
            Figure::Fronts(c) => c.title.clone(),
        };
        save(&fig, &dir.join(&id))?;
        out.push(FigureRecord {
            files: vec![format!("figures/{id}.svg"), format!("figures/{id}.png")],
            id,
            title,
        });
    }
    Ok(out)
}

/// A line chart with the legend in the upper left corner.
fn lines(
    title: String,
    x_label: &str,
    y_label: &str,
    log: (bool, bool),
    series: Vec<Series>,
) -> Figure {
    Figure::Lines(LineChart {
        title,
        x_label: x_label.into(),
        y_label: y_label.into(),
        log_x: log.0,
        log_y: log.1,
        series,
        legend: Legend::UpperLeft,
    })
}

/// Vertical whiskers `(x, low, high)` of a series.
type Whiskers = Vec<(f64, f64, f64)>;

/// Median and min-max whiskers of `value` over the runs `keep` takes at each x.
fn curve(
    raw: &RawData,
    xs: &[usize],
    keep: impl Fn(&RunRecord, usize) -> bool,
    value: fn(&RunRecord) -> f64,
) -> (Vec<(f64, f64)>, Whiskers) {
    let mut pts = Vec::new();
    let mut wh = Vec::new();
    for &x in xs {
        let v: Vec<f64> = raw.runs.iter().filter(|r| keep(r, x)).map(value).collect();
        if let Some((m, lo, hi)) = mmm(&v) {
            pts.push((x as f64, m));
            wh.push((x as f64, lo, hi));
        }
    }
    (pts, wh)
}

/// Fig. 1: one figure of fronts by iteration per configuration.
fn fig1(raw: &RawData, plan: &Plan) -> Vec<(String, Figure)> {
    let mut out = Vec::new();
    for c in configs() {
        let snaps: Vec<_> = raw.snapshots.iter().filter(|s| s.config == c.id).collect();
        let n = snaps.len();
        let fronts: Vec<FrontSeries> = snaps
            .iter()
            .enumerate()
            .map(|(k, s)| FrontSeries {
                label: format!("iteration {} ({} points)", s.iteration, s.points.len()),
                color: sequential(k, n),
                points: s.points.clone(),
            })
            .collect();
        if fronts.is_empty() {
            continue;
        }
        let title = format!(
            "Fig. 1: {} fronts by iteration, {} robots, population {}",
            c.label, plan.fig1.size.robots, plan.fig1.population
        );
        out.push((
            format!("fig1_{}", c.id),
            Figure::Fronts(FrontsChart { title, fronts }),
        ));
    }
    out
}

fn robots(plan: &Plan) -> Vec<usize> {
    plan.scaling_sizes.iter().map(|s| s.robots).collect()
}

/// Fig. 2: processing time against the fleet size.
fn fig2(raw: &RawData, plan: &Plan) -> Vec<(String, Figure)> {
    let series = scaling_configs()
        .iter()
        .map(|c| {
            let keep =
                |r: &RunRecord, n| r.experiment == "scaling" && r.robots == n && r.config == c.id;
            let (pts, wh) = curve(raw, &robots(plan), keep, |r| r.seconds);
            self::series(&c.id, pts, wh, 1)
        })
        .collect();
    let title = format!(
        "Fig. 2: processing time against fleet size (population {}, {} iterations)",
        plan.population, plan.iterations
    );
    let (x, y) = (
        "robots in the fleet (count, log scale)",
        "processing time (s, log scale)",
    );
    vec![("fig2".into(), lines(title, x, y, (true, true), series))]
}

/// A part of QMOPSO's time: its name, colour, marker and value.
type Part = (&'static str, RGBColor, Marker, fn(&RunRecord) -> f64);

/// Two parts of QMOPSO's time in both profiles (dashed, with triangles: paper)
/// against `xs` (the runs `keep` takes at an x).
fn part_lines(
    raw: &RawData,
    xs: &[usize],
    keep: fn(&RunRecord, usize, &str) -> bool,
    parts: [Part; 2],
) -> Vec<Series> {
    let mut out = Vec::new();
    for profile in [Profile::Scaled, Profile::Paper] {
        let c = Config::new(Algorithm::Qmopso, profile);
        let dashed = profile == Profile::Paper;
        for (what, color, marker, value) in parts {
            let (points, whiskers) = curve(raw, xs, |r, x| keep(r, x, &c.id), value);
            out.push(Series {
                label: format!("{what}, {}", c.label),
                color,
                dashed,
                marker: if dashed { Marker::Triangle } else { marker },
                marker_every: 1,
                points,
                whiskers,
            });
        }
    }
    out
}

/// Fig. 3: the feasibility check against the repository update by population.
fn fig3(raw: &RawData, plan: &Plan) -> Vec<(String, Figure)> {
    let series = part_lines(
        raw,
        &plan.populations,
        |r, p, id| r.experiment == "popsize" && r.population == p && r.config == id,
        [
            (
                "feasibility check",
                RGBColor(214, 39, 40),
                Marker::Circle,
                |r| r.t_feasibility,
            ),
            (
                "repository update",
                RGBColor(23, 190, 207),
                Marker::Square,
                |r| r.t_repository,
            ),
        ],
    );
    let title = format!(
        "Fig. 3: feasibility check vs repository update, {} robots, {} iterations",
        plan.popsize_size.robots, plan.iterations
    );
    let (x, y) = ("population (particles)", "time per run (s, log scale)");
    vec![("fig3".into(), lines(title, x, y, (false, true), series))]
}

/// Fig. 4: the filtering time against the whole processing time by fleet size.
fn fig4(raw: &RawData, plan: &Plan) -> Vec<(String, Figure)> {
    let series = part_lines(
        raw,
        &robots(plan),
        |r, n, id| r.experiment == "scaling" && r.robots == n && r.config == id,
        [
            ("filtering", RGBColor(255, 127, 14), Marker::Circle, |r| {
                r.t_filter
            }),
            (
                "whole processing",
                RGBColor(214, 39, 40),
                Marker::Circle,
                |r| r.seconds,
            ),
        ],
    );
    let title = format!(
        "Fig. 4: filtering time vs whole processing time (QMOPSO, population {})",
        plan.population
    );
    let (x, y) = (
        "robots in the fleet (count, log scale)",
        "time per run (s, log scale)",
    );
    vec![("fig4".into(), lines(title, x, y, (true, true), series))]
}

/// Hypervolume against evaluations at the largest size (medians over the seeds).
fn convergence(raw: &RawData, plan: &Plan) -> Vec<(String, Figure)> {
    let Some(largest) = plan.largest() else {
        return Vec::new();
    };
    let mut series = Vec::new();
    for c in all_configs() {
        let recs: Vec<_> = raw
            .convergence
            .iter()
            .filter(|r| r.config == c.id)
            .collect();
        if recs.is_empty() {
            continue;
        }
        let mut iters: Vec<usize> = recs.iter().map(|r| r.iteration).collect();
        iters.sort_unstable();
        iters.dedup();
        let mut pts = Vec::new();
        for it in &iters {
            let at: Vec<_> = recs.iter().filter(|r| r.iteration == *it).collect();
            let ev: Vec<f64> = at.iter().map(|r| r.evaluations as f64).collect();
            let hv: Vec<f64> = at.iter().map(|r| r.hypervolume).collect();
            if let (Some(x), Some(y)) = (median(&ev), median(&hv)) {
                pts.push((x, y));
            }
        }
        let every = (pts.len() / 10).max(1);
        series.push(self::series(&c.id, pts, Vec::new(), every));
    }
    let title = format!(
        "Hypervolume against evaluations, {} robots (population {}, median over seeds)",
        largest.robots, plan.population
    );
    let (x, y) = (
        "coalitions evaluated (count, log scale)",
        "hypervolume (normalized, reference point 1.1)",
    );
    vec![(
        "convergence".into(),
        lines(title, x, y, (true, false), series),
    )]
}
