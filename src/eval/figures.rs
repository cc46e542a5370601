//! Builds the report's figures from the raw data and writes them (SVG and PNG)
//! under `DIR/figures/`.
use super::experiments::scaling_configs;
use super::plan::Config;
use super::plots::{
    save, sequential, Figure, FrontSeries, FrontsChart, Legend, LineChart, Marker, Series,
};
use super::raw::{FigureRecord, RawData};
use super::stats::median;
use super::tables::{all_configs, label};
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

/// Writes every figure and returns their records.
pub fn write_all(raw: &RawData, dir: &Path) -> Result<Vec<FigureRecord>, String> {
    let Some(plan) = raw.plan.as_ref() else {
        return Ok(Vec::new());
    };
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut out = Vec::new();
    let mut emit = |id: String, fig: Figure| -> Result<(), String> {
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
        Ok(())
    };

    // Fig. 1: one figure per configuration.
    for c in super::plan::configs() {
        let snaps: Vec<_> = raw.snapshots.iter().filter(|s| s.config == c.id).collect();
        if snaps.is_empty() {
            continue;
        }
        let n = snaps.len();
        let fronts = snaps
            .iter()
            .enumerate()
            .map(|(k, s)| FrontSeries {
                label: format!("iteration {} ({} points)", s.iteration, s.points.len()),
                color: sequential(k, n),
                points: s.points.clone(),
            })
            .collect();
        emit(
            format!("fig1_{}", c.id),
            Figure::Fronts(FrontsChart {
                title: format!(
                    "Fig. 1: {} fronts by iteration, {} robots, population {}",
                    c.label, plan.fig1.size.robots, plan.fig1.population
                ),
                fronts,
            }),
        )?;
    }

    // Fig. 2.
    let mut lines = Vec::new();
    for c in scaling_configs() {
        let mut pts = Vec::new();
        let mut wh = Vec::new();
        for s in &plan.scaling_sizes {
            let v: Vec<f64> = raw
                .runs
                .iter()
                .filter(|r| r.experiment == "scaling" && r.robots == s.robots && r.config == c.id)
                .map(|r| r.seconds)
                .collect();
            if let Some((m, lo, hi)) = mmm(&v) {
                pts.push((s.robots as f64, m));
                wh.push((s.robots as f64, lo, hi));
            }
        }
        lines.push(series(&c.id, pts, wh, 1));
    }
    emit(
        "fig2".into(),
        Figure::Lines(LineChart {
            title: format!(
                "Fig. 2: processing time against fleet size (population {}, {} iterations)",
                plan.population, plan.iterations
            ),
            x_label: "robots in the fleet (count, log scale)".into(),
            y_label: "processing time (s, log scale)".into(),
            log_x: true,
            log_y: true,
            series: lines,
            legend: Legend::UpperLeft,
        }),
    )?;

    // Fig. 3.
    let mut lines = Vec::new();
    for profile in [Profile::Scaled, Profile::Paper] {
        let c = Config::new(Algorithm::Qmopso, profile);
        let dashed = profile == Profile::Paper;
        for (what, color, marker, get) in [
            (
                "feasibility check",
                RGBColor(214, 39, 40),
                Marker::Circle,
                (|r: &super::raw::RunRecord| r.t_feasibility) as fn(&super::raw::RunRecord) -> f64,
            ),
            (
                "repository update",
                RGBColor(23, 190, 207),
                Marker::Square,
                |r: &super::raw::RunRecord| r.t_repository,
            ),
        ] {
            let mut pts = Vec::new();
            let mut wh = Vec::new();
            for &p in &plan.populations {
                let v: Vec<f64> = raw
                    .runs
                    .iter()
                    .filter(|r| r.experiment == "popsize" && r.population == p && r.config == c.id)
                    .map(get)
                    .collect();
                if let Some((m, lo, hi)) = mmm(&v) {
                    pts.push((p as f64, m));
                    wh.push((p as f64, lo, hi));
                }
            }
            lines.push(Series {
                label: format!("{what}, {}", c.label),
                color,
                dashed,
                marker: if dashed { Marker::Triangle } else { marker },
                marker_every: 1,
                points: pts,
                whiskers: wh,
            });
        }
    }
    emit(
        "fig3".into(),
        Figure::Lines(LineChart {
            title: format!(
                "Fig. 3: feasibility check vs repository update, {} robots, {} iterations",
                plan.popsize_size.robots, plan.iterations
            ),
            x_label: "population (particles)".into(),
            y_label: "time per run (s, log scale)".into(),
            log_x: false,
            log_y: true,
            series: lines,
            legend: Legend::UpperLeft,
        }),
    )?;

    // Fig. 4.
    let mut lines = Vec::new();
    for profile in [Profile::Scaled, Profile::Paper] {
        let c = Config::new(Algorithm::Qmopso, profile);
        let dashed = profile == Profile::Paper;
        for (what, color, get) in [
            (
                "filtering",
                RGBColor(255, 127, 14),
                (|r: &super::raw::RunRecord| r.t_filter) as fn(&super::raw::RunRecord) -> f64,
            ),
            (
                "whole processing",
                RGBColor(214, 39, 40),
                |r: &super::raw::RunRecord| r.seconds,
            ),
        ] {
            let mut pts = Vec::new();
            let mut wh = Vec::new();
            for s in &plan.scaling_sizes {
                let v: Vec<f64> = raw
                    .runs
                    .iter()
                    .filter(|r| {
                        r.experiment == "scaling" && r.robots == s.robots && r.config == c.id
                    })
                    .map(get)
                    .collect();
                if let Some((m, lo, hi)) = mmm(&v) {
                    pts.push((s.robots as f64, m));
                    wh.push((s.robots as f64, lo, hi));
                }
            }
            lines.push(Series {
                label: format!("{what}, {}", c.label),
                color,
                dashed,
                marker: if dashed {
                    Marker::Triangle
                } else {
                    Marker::Circle
                },
                marker_every: 1,
                points: pts,
                whiskers: wh,
            });
        }
    }
    emit(
        "fig4".into(),
        Figure::Lines(LineChart {
            title: format!(
                "Fig. 4: filtering time vs whole processing time (QMOPSO, population {})",
                plan.population
            ),
            x_label: "robots in the fleet (count, log scale)".into(),
            y_label: "time per run (s, log scale)".into(),
            log_x: true,
            log_y: true,
            series: lines,
            legend: Legend::UpperLeft,
        }),
    )?;

    // Convergence.
    if let Some(largest) = plan.largest() {
        let mut lines = Vec::new();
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
            lines.push(series(&c.id, pts, Vec::new(), every));
        }
        emit(
            "convergence".into(),
            Figure::Lines(LineChart {
                title: format!(
                    "Hypervolume against evaluations, {} robots (population {}, median over seeds)",
                    largest.robots, plan.population
                ),
                x_label: "coalitions evaluated (count, log scale)".into(),
                y_label: "hypervolume (normalized, reference point 1.1)".into(),
                log_x: true,
                log_y: false,
                series: lines,
                legend: Legend::UpperLeft,
            }),
        )?;
    }
    Ok(out)
}
