//! A map of one task for people without RViz (`coalition solve --map`,
//! `coalition map`, the demo): the fleet seen from above (x, y), the target,
//! and the selected team of each sub-task in a colour of its own with a line
//! from each member to the target. SVG, drawn with plotters and the embedded
//! font of [`super::plots`].
use std::collections::HashMap;
use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::core::model::Robot;
use crate::core::solve::SubTaskSplit;

use super::plots::{file_error, register_font, PlotError, FONT};

/// Colours of the sub-task teams, in order (then repeated).
const TEAM_COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(227, 119, 194),
];

/// What a map shows.
#[derive(Debug, Clone)]
pub struct MapInput<'a> {
    /// Title line.
    pub title: String,
    /// The fleet.
    pub robots: &'a [Robot],
    /// The task's target.
    pub target: [f64; 3],
    /// The team of each sub-task (empty: no coalition).
    pub teams: &'a [SubTaskSplit],
}

/// The x and y ranges holding every robot and the target, with a margin.
fn bounds(m: &MapInput) -> ((f64, f64), (f64, f64)) {
    let xs = m.robots.iter().map(|r| r.position[0]).chain([m.target[0]]);
    let ys = m.robots.iter().map(|r| r.position[1]).chain([m.target[1]]);
    let range = |v: Vec<f64>| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let pad = ((hi - lo) * 0.05).max(1.0);
        (lo - pad, hi + pad)
    };
    (range(xs.collect()), range(ys.collect()))
}

/// Writes the map of `m` to `path` (SVG).
pub fn write_map(m: &MapInput, path: &Path) -> Result<(), PlotError> {
    register_font()?;
    let fail = |e: &dyn std::fmt::Display| file_error(path, e);
    let root = SVGBackend::new(path, (900, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let ((x0, x1), (y0, y1)) = bounds(m);
    let mut chart = ChartBuilder::on(&root)
        .caption(&m.title, (FONT, 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style((FONT, 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| fail(&e))?;
    draw_robots(&mut chart, m).map_err(|e| fail(&e))?;
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))
}

type MapChart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The fleet in grey, each team in its colour with lines to the target, and the
/// target, each with its legend entry.
fn draw_robots(
    chart: &mut MapChart,
    m: &MapInput,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let team_of: HashMap<&str, usize> = m
        .teams
        .iter()
        .enumerate()
        .flat_map(|(k, t)| t.robots.iter().map(move |r| (r.as_str(), k)))
        .collect();
    let xy = |p: [f64; 3]| (p[0], p[1]);
    let others = m
        .robots
        .iter()
        .filter(|r| !team_of.contains_key(r.id.as_str()));
    chart
        .draw_series(
            others.map(|r| Circle::new(xy(r.position), 2, RGBColor(170, 170, 170).filled())),
        )?
        .label(format!("fleet ({} robots)", m.robots.len()))
        .legend(|(x, y)| Circle::new((x + 10, y), 3, RGBColor(170, 170, 170).filled()));
    for (k, team) in m.teams.iter().enumerate() {
        let color = TEAM_COLORS[k % TEAM_COLORS.len()];
        let members: Vec<&Robot> = m
            .robots
            .iter()
            .filter(|r| team_of.get(r.id.as_str()) == Some(&k))
            .collect();
        chart.draw_series(members.iter().map(|r| {
            PathElement::new(
                vec![xy(r.position), xy(m.target)],
                color.mix(0.5).stroke_width(1),
            )
        }))?;
        let covered = if team.covered { "" } else { ", NOT covered" };
        chart
            .draw_series(
                members
                    .iter()
                    .map(|r| Circle::new(xy(r.position), 5, color.filled())),
            )?
            .label(format!(
                "{}: {} robot(s){covered}",
                team.name,
                members.len()
            ))
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
    }
    chart
        .draw_series([Cross::new(xy(m.target), 10, RED.stroke_width(3))])?
        .label("target")
        .legend(|(x, y)| Cross::new((x + 10, y), 6, RED.stroke_width(3)));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(id: &str, x: f64, y: f64) -> Robot {
        Robot {
            id: id.into(),
            sensing: vec![1.0],
            actuating: vec![0.0],
            battery: 1.0,
            speed: 1.0,
            cost: 1.0,
            position: [x, y, 0.0],
        }
    }

    #[test]
    fn the_map_shows_fleet_target_and_teams() {
        let robots = vec![
            robot("a", 0.0, 0.0),
            robot("b", 100.0, 50.0),
            robot("c", 30.0, 80.0),
        ];
        let teams = vec![SubTaskSplit {
            name: "search".into(),
            robots: vec!["b".into()],
            covered: true,
        }];
        let dir = std::env::temp_dir().join(format!("coalition-map-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("map.svg");
        let m = MapInput {
            title: "task t1".into(),
            robots: &robots,
            target: [60.0, 60.0, 0.0],
            teams: &teams,
        };
        write_map(&m, &path).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.contains("task t1"));
        assert!(svg.contains("search: 1 robot(s)"));
        assert!(svg.contains("fleet (3 robots)"));
        assert!(svg.contains("target"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
