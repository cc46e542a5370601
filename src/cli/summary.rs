//! Human-readable summaries printed by the CLI.
use crate::core::metrics::MetricsReport;
use crate::core::solve::{CoalitionSummary, Outcome};
use std::fmt::Write as _;

/// At most this many member ids are listed in a summary line.
const MAX_IDS: usize = 12;

fn ids(robots: &[String]) -> String {
    if robots.len() <= MAX_IDS {
        robots.join(", ")
    } else {
        format!(
            "{}, ... (+{} more)",
            robots[..MAX_IDS].join(", "),
            robots.len() - MAX_IDS
        )
    }
}

fn coalition(c: &CoalitionSummary) -> String {
    format!(
        "{} robots, time {:.1} s, cost {:.2}: {}",
        c.robot_count,
        c.time,
        c.cost,
        ids(&c.robots)
    )
}

fn opt(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_string(), |v| format!("{v:.4}"))
}

/// The summary of a solve or an enumeration.
pub fn outcome(o: &Outcome, fleet: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "algorithm    {} (profile {}, seed {})",
        o.algorithm, o.profile, o.seed
    );
    let _ = writeln!(s, "candidates   {} of {} robots", o.candidates, fleet);
    let _ = writeln!(s, "{}", work(o));
    let _ = writeln!(
        s,
        "front        {} feasible non-dominated coalitions",
        o.front.len()
    );
    let selected = o.selected.as_ref().map_or_else(|| "none".into(), coalition);
    let _ = writeln!(s, "selected     {selected}");
    let _ = writeln!(s, "note         {}", o.selection_note);
    for st in &o.subtasks {
        let _ = writeln!(
            s,
            "sub-task     {}: {} ({})",
            st.name,
            if st.robots.is_empty() {
                "no members".to_string()
            } else {
                ids(&st.robots)
            },
            if st.covered { "covered" } else { "NOT covered" }
        );
    }
    let t = &o.timings;
    let _ = writeln!(
        s,
        "timings      total {:.4} s: filter {:.4}, evaluate {:.4} (feasibility {:.4}), repository {:.4}, ranking {:.4}",
        o.seconds, t.filter, t.evaluate, t.feasibility, t.repository, t.ranking
    );
    s
}

/// The line of the work done: subsets enumerated, integer programs solved, or
/// coalitions evaluated.
fn work(o: &Outcome) -> String {
    if o.algorithm == "enumerate" {
        format!("evaluations  {} subsets (exhaustive)", o.evaluations)
    } else if let Some(optimal) = o.optimal {
        format!(
            "programs     {} integer programs and relaxations; front {}",
            o.evaluations,
            if optimal {
                "proven optimal"
            } else {
                "NOT proven optimal (limit reached: the best found so far)"
            }
        )
    } else {
        format!(
            "evaluations  {} (population {}, {} iterations)",
            o.evaluations, o.population, o.iterations
        )
    }
}

/// The metrics table: one row per front, then the set-coverage matrix.
pub fn metrics(
    report: &MetricsReport,
    algorithms: &[Option<String>],
    reference: Option<&str>,
) -> String {
    let mut s = match reference {
        Some(r) => format!("reference: the true front of {r}"),
        None => "reference: the non-dominated union of the fronts".to_string(),
    };
    let _ = writeln!(s, " ({} points)", report.reference_size);
    let width = report
        .fronts
        .iter()
        .map(|f| f.name.chars().count())
        .max()
        .unwrap_or(0)
        .max(5);
    let _ = writeln!(
        s,
        "{:<width$}  {:<10}  {:>5}  {:>11}  {:>12}  {:>12}  {:>11}",
        "front", "algorithm", "size", "error_ratio", "spacing", "spacing_norm", "hypervolume"
    );
    for (i, f) in report.fronts.iter().enumerate() {
        let alg = algorithms
            .get(i)
            .cloned()
            .flatten()
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            s,
            "{:<width$}  {:<10}  {:>5}  {:>11}  {:>12}  {:>12}  {:>11}",
            f.name,
            alg,
            f.size,
            opt(f.error_ratio),
            opt(f.spacing),
            opt(f.spacing_normalized),
            opt(f.hypervolume)
        );
    }
    coverage_matrix(&mut s, report, width);
    s
}

/// The set-coverage matrix of the metrics table (`width`: of its name column).
fn coverage_matrix(s: &mut String, report: &MetricsReport, width: usize) {
    let _ = writeln!(
        s,
        "\nset coverage SC(row, column): share of column's points weakly dominated by row's"
    );
    let col = width.max(8);
    let _ = write!(s, "{:<width$}", "");
    for f in &report.fronts {
        let _ = write!(s, "  {:>col$}", f.name);
    }
    let _ = writeln!(s);
    for (i, f) in report.fronts.iter().enumerate() {
        let _ = write!(s, "{:<width$}", f.name);
        for j in 0..report.fronts.len() {
            let v = report
                .coverage
                .get(i)
                .and_then(|r| r.get(j))
                .copied()
                .flatten();
            let _ = write!(s, "  {:>col$}", opt(v));
        }
        let _ = writeln!(s);
    }
}
