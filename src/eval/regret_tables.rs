//! The report's tables of the regret experiment and of coverage `subtasks`:
//! the regret of the selected coalition per coverage mode, how often the
//! selection staffs every sub-task, and the quality benchmark in coverage
//! `subtasks`. Computed from the raw data only, like [`super::tables`], which lists them
//! after its own.
use super::cells::{
    hv_er_cells, metric_of, run_of, seed_list, selection_cells, Table, QUALITY_COLUMNS,
    SELECTION_COLUMNS,
};
use super::experiment_plan::{configs, Size};
use super::raw::{RawData, RegretRecord, StaffingRecord};
use super::regret::{regret_configs, weights_id, NEAREST, WEIGHTS};
use super::stats::cell;
use super::subtasks::EXPERIMENT;

/// Ratios: 3 decimals.
const REGRET: super::stats::Format = super::stats::Format::Fixed(3);

/// The algorithms of the regret tables: ids and labels.
fn algorithms() -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = regret_configs()
        .into_iter()
        .map(|c| (c.id, c.label))
        .collect();
    v.push((NEAREST.into(), "nearest-first rule".into()));
    v
}

/// The sizes of the records, in order of first appearance.
fn sizes<'a>(items: impl Iterator<Item = (usize, u32)> + 'a) -> Vec<Size> {
    let mut out: Vec<Size> = Vec::new();
    for (robots, demand) in items {
        if !out.iter().any(|s| s.robots == robots) {
            out.push(Size { robots, demand });
        }
    }
    out
}

/// `kind: k/n` of the references of one size's records (one per seed and
/// weight vector).
fn references(records: &[&RegretRecord]) -> String {
    let mut kinds: Vec<(&str, usize)> = Vec::new();
    for r in records {
        match kinds.iter_mut().find(|(k, _)| *k == r.reference) {
            Some((_, n)) => *n += 1,
            None => kinds.push((&r.reference, 1)),
        }
    }
    kinds
        .iter()
        .map(|(k, n)| format!("{k} {n}/{}", records.len()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The regret table of one coverage mode (`None` when it has no records).
fn regret_table(raw: &RawData, coverage: &str) -> Option<Table> {
    let recs: Vec<&RegretRecord> = raw
        .regret
        .iter()
        .filter(|r| r.coverage == coverage)
        .collect();
    if recs.is_empty() {
        return None;
    }
    let mut t = Table::new(
        &format!("regret_{coverage}"),
        &format!(
            "Regret in coverage {coverage}: selected / reference of the objective the weight vector (time, cost, robots) puts first, median [best, worst] over the seeds (k/n: seeds with a selection and a reference); the Reference column counts the (seed, weight vector) pairs of each kind: the reference is the exact front's PROMETHEE II choice under the same weights where it finished, else the exact single-objective optima, else (not proven) the best value known"
        ),
        &[
            "Robots (D)",
            "Reference",
            "Algorithm",
            "Time, (1,0,0)",
            "Cost, (0,1,0)",
            "Robots, (0,0,1)",
            "Time, (1,1,1)",
            "Cost, (1,1,1)",
            "Robots, (1,1,1)",
        ],
    );
    let columns: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (3, 0), (3, 1), (3, 2)];
    for size in sizes(recs.iter().map(|r| (r.robots, r.demand))) {
        let of_size: Vec<&RegretRecord> = recs
            .iter()
            .copied()
            .filter(|r| r.robots == size.robots)
            .collect();
        let refs: Vec<&RegretRecord> = of_size
            .iter()
            .copied()
            .filter(|r| r.config == NEAREST)
            .collect();
        for (id, label) in algorithms() {
            let mut row = vec![
                format!("{} ({})", size.robots, size.demand),
                references(&refs),
                label,
            ];
            for (w, k) in columns {
                let wid = weights_id(WEIGHTS[w]);
                let v: Vec<Option<f64>> = of_size
                    .iter()
                    .filter(|r| r.config == id && r.weights == wid)
                    .map(|r| r.ratio[k])
                    .collect();
                row.push(cell(&v, REGRET));
            }
            t.rows.push(row);
        }
    }
    Some(t)
}

/// How often the coverage-`task` selection staffs every sub-task.
fn staffing_table(raw: &RawData) -> Option<Table> {
    let recs: Vec<&StaffingRecord> = raw
        .staffing
        .iter()
        .filter(|s| s.coverage == "task")
        .collect();
    if recs.is_empty() {
        return None;
    }
    let mut t = Table::new(
        "staffing",
        "Coverage task: seeds whose selected coalition can staff every sub-task with its own team (an exact assignment check, locational constraints included), per weight vector (time, cost, robots); and seeds whose reported sub-task split has every sub-task covered, weights (1,0,0)",
        &[
            "Robots (D)",
            "Algorithm",
            "Staffed, (1,0,0)",
            "Staffed, (0,1,0)",
            "Staffed, (0,0,1)",
            "Staffed, (1,1,1)",
            "Split covered, (1,0,0)",
        ],
    );
    for size in sizes(recs.iter().map(|s| (s.robots, s.demand))) {
        for (id, label) in algorithms() {
            // `k/n`: of the n records of this size, algorithm and weights, k pass.
            let count = |w: [f64; 3], pass: fn(&StaffingRecord) -> bool| {
                let wid = weights_id(w);
                let v: Vec<&&StaffingRecord> = recs
                    .iter()
                    .filter(|s| s.robots == size.robots && s.config == id && s.weights == wid)
                    .collect();
                format!("{}/{}", v.iter().filter(|s| pass(s)).count(), v.len())
            };
            let mut row = vec![format!("{} ({})", size.robots, size.demand), label];
            row.extend(WEIGHTS.map(|w| count(w, |s| s.staffable)));
            row.push(count(WEIGHTS[0], |s| s.split_covered));
            t.rows.push(row);
        }
    }
    Some(t)
}

/// The quality benchmark in coverage `subtasks` (the columns of the
/// coverage-`task` quality table, plus the exact-front columns).
fn quality_table(raw: &RawData) -> Option<Table> {
    let plan = raw.plan.as_ref()?;
    if plan.subtasks_sizes.is_empty() {
        return None;
    }
    let mut t = Table::new(
        "quality_subtasks",
        &format!(
            "Quality benchmark in coverage subtasks: population {}, {} iterations, seeds {}; hypervolume and error ratio against the union of the six fronts and against the exact front where it finished within its limit (tried up to the exact experiment's sizes; n/a elsewhere); selected coalition (time weight 1) as medians over the seeds that selected one",
            plan.population,
            plan.iterations,
            seed_list(&plan.seeds)
        ),
        &[
            &QUALITY_COLUMNS[..],
            &["Hypervolume (exact)", "Error ratio (exact)"],
            &SELECTION_COLUMNS,
        ]
        .concat(),
    );
    for &size in &plan.subtasks_sizes {
        for c in configs() {
            let [front, selection @ ..] =
                selection_cells(raw, run_of(EXPERIMENT, size.robots, &c.id));
            let mut row = vec![format!("{} ({})", size.robots, size.demand), c.label, front];
            for reference in ["union", "exact"] {
                let met = metric_of(EXPERIMENT, reference, size.robots, &c.id);
                row.extend(hv_er_cells(raw, met));
            }
            row.extend(selection);
            t.rows.push(row);
        }
    }
    Some(t)
}

/// The tables of this module that have data: `regret_task`, `regret_subtasks`,
/// `staffing`, `quality_subtasks`.
pub fn build(raw: &RawData) -> Vec<Table> {
    [
        regret_table(raw, "task"),
        regret_table(raw, "subtasks"),
        staffing_table(raw),
        quality_table(raw),
    ]
    .into_iter()
    .flatten()
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(config: &str, weights: &str, seed: u64, ratio: [Option<f64>; 3]) -> RegretRecord {
        RegretRecord {
            coverage: "task".into(),
            robots: 100,
            demand: 2,
            seed,
            config: config.into(),
            weights: weights.into(),
            reference: "exact front".into(),
            selected: Some([1.0, 1.0, 1.0]),
            optimal: [Some(1.0); 3],
            ratio,
        }
    }

    #[test]
    fn regret_cells_are_median_best_worst_of_the_records() {
        let mut raw = RawData::default();
        for (seed, v) in [(1, 1.0), (2, 1.5), (3, 1.2)] {
            raw.regret
                .push(rec("qmopso-scaled", "1-0-0", seed, [Some(v), None, None]));
            raw.regret
                .push(rec(NEAREST, "1-0-0", seed, [Some(1.0), None, None]));
        }
        let t = regret_table(&raw, "task").unwrap();
        assert!(regret_table(&raw, "subtasks").is_none());
        let q = t.rows.iter().find(|r| r[2] == "QMOPSO (scaled)").unwrap();
        assert_eq!(q[3], "1.200 [1.000, 1.500]");
        assert_eq!(q[4], "n/a");
        assert_eq!(q[1], "exact front 3/3");
        let n = t
            .rows
            .iter()
            .find(|r| r[2] == "nearest-first rule")
            .unwrap();
        assert_eq!(n[3], "1.000 [1.000, 1.000]");
    }
}
