//! Golden fronts: the front and the selected coalition of every algorithm and
//! profile on fixed scenarios, pinned in `tests/data/golden/`, so that a change of
//! any optimizer's output fails here, naming the scenario and the run, instead of
//! resting on a by-hand diff.
//!
//! What is compared: each front coalition's members (ids), time and cost (relative
//! tolerance [`TOLERANCE`]) and size, in the printed order, and the selected
//! coalition's members and sub-task teams. Not compared: timings, evaluation
//! counts, notes.
//!
//! Re-bless on purpose (after a change that is meant to move fronts), then review
//! the diff of `tests/data/golden/` and commit it with the change. Blessing
//! prints each run's differences and refuses (writes nothing, fails) a front
//! that is empty, a front coalition or selection that fails the independent
//! model check (`oracle.rs`), or a hypervolume below the previous golden's:
//!
//! ```text
//! COALITION_BLESS=1 cargo test --release --test it golden
//! ```
//!
//! The runs are the rows of three tables: [`SCENARIOS`] (scenario files under
//! `tests/data/golden/scenarios/`), [`COVERAGES`] (a value written into the
//! scenario's task as `"coverage"`, or none) and [`RUNS`] (a `coalition` command
//! line). A new coverage mode or algorithm is one line there, then a re-bless.
use crate::oracle::Model;
use coalition::core::model::Scenario;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Relative tolerance on times and costs (the values are sums and maxima of the
/// same inputs, so only a changed summation order moves them, by an ulp or so).
const TOLERANCE: f64 = 1e-9;

/// The environment variable that re-writes the golden files instead of
/// comparing with them.
const BLESS: &str = "COALITION_BLESS";

/// Scenario files (`tests/data/golden/scenarios/NAME.json`) and whether they are
/// small enough to enumerate. small: `coalition generate --robots 16 --seed 3
/// --demand 2`; medium: `--robots 400 --seed 7 --demand 4`.
const SCENARIOS: &[(&str, bool)] = &[("small", true), ("medium", false)];

/// Coverage modes: `None` keeps the scenario's task as it is; `Some(mode)` sets
/// its `"coverage"` field to `mode` (e.g. `Some("task")`, `Some("subtasks")`).
const COVERAGES: &[Option<&str>] = &[Some("task"), Some("subtasks")];

/// One pinned run: a name (the golden file's), the `coalition` arguments before
/// the scenario path and after it, and whether it only runs on scenarios small
/// enough to enumerate.
struct Run {
    name: &'static str,
    command: &'static [&'static str],
    options: &'static [&'static str],
    small_only: bool,
}

/// The search settings every optimizer run uses (explicit, so that a change of
/// the CLI's defaults does not pass for a change of the algorithms).
const SEARCH: &[&str] = &[
    "--population",
    "50",
    "--iterations",
    "50",
    "--seed",
    "1",
    "--json",
];

const RUNS: &[Run] = &[
    Run {
        name: "qmopso-scaled",
        command: &["solve", "--algorithm", "qmopso", "--profile", "scaled"],
        options: SEARCH,
        small_only: false,
    },
    Run {
        name: "qmopso-paper",
        command: &["solve", "--algorithm", "qmopso", "--profile", "paper"],
        options: SEARCH,
        small_only: false,
    },
    Run {
        name: "nsga2-scaled",
        command: &["solve", "--algorithm", "nsga2", "--profile", "scaled"],
        options: SEARCH,
        small_only: false,
    },
    Run {
        name: "nsga2-paper",
        command: &["solve", "--algorithm", "nsga2", "--profile", "paper"],
        options: SEARCH,
        small_only: false,
    },
    Run {
        name: "spea2-scaled",
        command: &["solve", "--algorithm", "spea2", "--profile", "scaled"],
        options: SEARCH,
        small_only: false,
    },
    Run {
        name: "spea2-paper",
        command: &["solve", "--algorithm", "spea2", "--profile", "paper"],
        options: SEARCH,
        small_only: false,
    },
    Run {
        name: "enumerate",
        command: &["enumerate"],
        options: &["--json"],
        small_only: true,
    },
];

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/golden")
}

/// The scenario file to run: the committed one, or a copy with the task's
/// `"coverage"` set.
fn scenario_file(name: &str, coverage: Option<&str>) -> PathBuf {
    let base = golden_dir().join("scenarios").join(format!("{name}.json"));
    let Some(mode) = coverage else {
        return base;
    };
    let text = std::fs::read_to_string(&base).unwrap_or_else(|e| panic!("{base:?}: {e}"));
    let mut v: Value = serde_json::from_str(&text).expect("scenario JSON");
    v["task"]["coverage"] = Value::String(mode.to_string());
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("golden");
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let out = dir.join(format!("{name}-{mode}.json"));
    std::fs::write(&out, v.to_string()).expect("write scenario");
    out
}

/// The pinned part of a front file: the front and the selected coalition.
fn pinned(front_file: &Value) -> Value {
    let coalition = |c: &Value| {
        serde_json::json!({
            "robots": c["robots"],
            "time": c["time"],
            "cost": c["cost"],
            "robot_count": c["robot_count"],
        })
    };
    let front: Vec<Value> = front_file["front"]
        .as_array()
        .map(|f| f.iter().map(coalition).collect())
        .unwrap_or_default();
    let selected = &front_file["selected"];
    let teams: Vec<Value> = selected["subtasks"]
        .as_array()
        .map(|t| {
            t.iter()
                .map(|s| serde_json::json!({"name": s["name"], "robots": s["robots"]}))
                .collect()
        })
        .unwrap_or_default();
    serde_json::json!({
        "front": front,
        "selected": {"robots": selected["robots"], "teams": teams},
    })
}

fn close(a: &Value, b: &Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y || (x - y).abs() <= TOLERANCE * x.abs().max(y.abs()),
        _ => a == b,
    }
}

/// How `got` differs from `want` (empty: it does not).
fn differences(want: &Value, got: &Value) -> Vec<String> {
    let mut out = Vec::new();
    let empty = Vec::new();
    let (wf, gf) = (
        want["front"].as_array().unwrap_or(&empty),
        got["front"].as_array().unwrap_or(&empty),
    );
    if wf.len() != gf.len() {
        out.push(format!("front size {} (golden {})", gf.len(), wf.len()));
    }
    for (k, (w, g)) in wf.iter().zip(gf).enumerate() {
        let same = w["robots"] == g["robots"]
            && w["robot_count"] == g["robot_count"]
            && close(&w["time"], &g["time"])
            && close(&w["cost"], &g["cost"]);
        if !same {
            out.push(format!("front point {k}: {g} (golden {w})"));
        }
    }
    for part in ["robots", "teams"] {
        let (w, g) = (&want["selected"][part], &got["selected"][part]);
        if w != g {
            out.push(format!("selected {part} {g} (golden {w})"));
        }
    }
    out
}

/// Why a run's result must not become a golden file (empty: it may): an
/// empty front, a front coalition that does not cover the needs, a selection
/// (with its teams) that fails the model check or none while a front
/// coalition passes it, a hypervolume below the previous golden's.
fn refusals(scenario: &Path, got: &Value, full: &Value, previous: Option<&Value>) -> Vec<String> {
    let text = std::fs::read_to_string(scenario).unwrap_or_else(|e| panic!("{scenario:?}: {e}"));
    let sc: Scenario = serde_json::from_str(&text).expect("scenario");
    let model = Model::new(&sc.robots, &sc.task);
    let ids = |v: &Value| -> Vec<String> {
        v.as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|x| x.as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default()
    };
    let teams_of = |c: &Value| -> Vec<Vec<usize>> {
        match c["subtasks"].as_array() {
            Some(t) if !t.is_empty() => t.iter().map(|s| model.index(&ids(&s["robots"]))).collect(),
            _ => vec![model.index(&ids(&c["robots"]))],
        }
    };
    let mut out = Vec::new();
    let front = full["front"].as_array().cloned().unwrap_or_default();
    if front.is_empty() {
        out.push("an empty front".to_string());
    }
    for (k, c) in front.iter().enumerate() {
        if let Err(e) = model.covers(&teams_of(c)) {
            out.push(format!("front point {k} fails the model check: {e}"));
        }
    }
    if full["selected"].is_null() {
        if let Some(k) = front.iter().position(|c| model.check(&teams_of(c)).is_ok()) {
            out.push(format!(
                "no selection, but front point {k} passes the thresholds"
            ));
        }
    } else if let Err(e) = model.check(&teams_of(&full["selected"])) {
        out.push(format!("the selection fails the model check: {e}"));
    }
    if let Some(previous) = previous {
        let (was, now) = (points(previous), points(got));
        let reference = nadir(&was, &now);
        let (a, b) = (hypervolume(&was, reference), hypervolume(&now, reference));
        if b < a * (1.0 - TOLERANCE) {
            out.push(format!("hypervolume {b} below the golden's {a}"));
        }
    }
    out
}

/// The objective vectors (time, cost, count) of a pinned front.
fn points(pinned: &Value) -> Vec<[f64; 3]> {
    let num = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    pinned["front"]
        .as_array()
        .map(|f| {
            f.iter()
                .map(|c| [num(&c["time"]), num(&c["cost"]), num(&c["robot_count"])])
                .collect()
        })
        .unwrap_or_default()
}

/// A reference point beyond both fronts: each objective's largest value, plus one.
fn nadir(a: &[[f64; 3]], b: &[[f64; 3]]) -> [f64; 3] {
    let mut r = [0.0; 3];
    for p in a.iter().chain(b) {
        for k in 0..3 {
            r[k] = f64::max(r[k], p[k] + 1.0);
        }
    }
    r
}

/// The volume the points dominate up to `reference` (minimizing every
/// objective), by slices: over each slab of the third objective, the area the
/// points at or below it dominate in the first two.
fn hypervolume(points: &[[f64; 3]], reference: [f64; 3]) -> f64 {
    let mut levels: Vec<f64> = points.iter().map(|p| p[2]).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    let mut volume = 0.0;
    for (k, &z) in levels.iter().enumerate() {
        let top = levels.get(k + 1).copied().unwrap_or(reference[2]);
        let mut slice: Vec<[f64; 2]> = points
            .iter()
            .filter(|p| p[2] <= z)
            .map(|p| [p[0], p[1]])
            .collect();
        slice.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let (mut area, mut lowest) = (0.0, reference[1]);
        for (i, p) in slice.iter().enumerate() {
            lowest = lowest.min(p[1]);
            let next = slice.get(i + 1).map_or(reference[0], |q| q[0]);
            area += (next - p[0]) * (reference[1] - lowest);
        }
        volume += area * (top - z);
    }
    volume
}

fn run_coalition(args: &[&str], scenario: &Path, options: &[&str]) -> Value {
    let o = Command::new(env!("CARGO_BIN_EXE_coalition"))
        .args(args)
        .arg(scenario)
        .args(options)
        .output()
        .expect("run coalition");
    assert!(
        o.status.success(),
        "coalition {args:?} {scenario:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("front file JSON")
}

/// Every (scenario, coverage, run) of the tables against its golden file; with
/// `COALITION_BLESS=1`, the golden files are written instead.
#[test]
fn golden_fronts_are_unchanged() {
    let bless = std::env::var_os(BLESS).is_some_and(|v| v != "0" && !v.is_empty());
    let mut failures = Vec::new();
    let mut compared = 0;
    for &(scenario, small) in SCENARIOS {
        for &coverage in COVERAGES {
            let file = scenario_file(scenario, coverage);
            let case = match coverage {
                None => scenario.to_string(),
                Some(mode) => format!("{scenario}-{mode}"),
            };
            for run in RUNS.iter().filter(|r| small || !r.small_only) {
                let full = run_coalition(run.command, &file, run.options);
                let got = pinned(&full);
                let path = golden_dir().join(&case).join(format!("{}.json", run.name));
                let want = std::fs::read_to_string(&path)
                    .map(|t| serde_json::from_str::<Value>(&t).expect("golden JSON"));
                if bless {
                    let previous = want.as_ref().ok();
                    for d in previous.map(|w| differences(w, &got)).unwrap_or_default() {
                        eprintln!("{case} / {}: {d}", run.name);
                    }
                    let refused = refusals(&file, &got, &full, previous);
                    if refused.is_empty() {
                        std::fs::create_dir_all(path.parent().expect("parent")).expect("mkdir");
                        let text = serde_json::to_string_pretty(&got).expect("JSON") + "\n";
                        std::fs::write(&path, text).expect("write golden");
                    }
                    failures.extend(
                        refused
                            .iter()
                            .map(|r| format!("{case} / {}: not blessed: {r}", run.name)),
                    );
                    continue;
                }
                let want = match want {
                    Ok(w) => w,
                    Err(e) => {
                        failures.push(format!(
                            "{case} / {}: no golden file {path:?} ({e})",
                            run.name
                        ));
                        continue;
                    }
                };
                compared += 1;
                for d in differences(&want, &got) {
                    failures.push(format!("{case} / {}: {d}", run.name));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "golden fronts changed (re-bless on purpose with `{BLESS}=1 cargo test --release --test it golden`, then review the diff of tests/data/golden/):\n{}",
        failures.join("\n")
    );
    assert!(bless || compared > 0, "no golden file compared");
}

/// The comparison itself: a moved time, another member or another selection is
/// reported; an ulp of summation order is not.
#[test]
fn golden_comparison_sees_what_matters() {
    let front = |time: f64, robots: &[&str], selected: &[&str]| {
        serde_json::json!({
            "front": [{"robots": robots, "time": time, "cost": 5.0, "robot_count": robots.len()}],
            "selected": {"robots": selected, "teams": [{"name": "s1", "robots": selected}]},
        })
    };
    let want = front(100.0, &["r1", "r2"], &["r1", "r2"]);
    assert!(differences(
        &want,
        &front(100.0 * (1.0 + 1e-12), &["r1", "r2"], &["r1", "r2"])
    )
    .is_empty());
    assert_eq!(
        differences(&want, &front(100.001, &["r1", "r2"], &["r1", "r2"])).len(),
        1
    );
    assert_eq!(
        differences(&want, &front(100.0, &["r1", "r3"], &["r1", "r2"])).len(),
        1
    );
    assert_eq!(
        differences(&want, &front(100.0, &["r1", "r2"], &["r3"])).len(),
        2,
        "another selection: its members and its team"
    );
    let mut teams = want.clone();
    teams["selected"]["teams"] =
        serde_json::json!([{"name": "s1", "robots": ["r1"]}, {"name": "s2", "robots": ["r2"]}]);
    assert_eq!(
        differences(&want, &teams).len(),
        1,
        "another split of the same members"
    );
    let none = serde_json::json!({"front": [], "selected": null});
    assert_eq!(
        differences(&want, &none).len(),
        3,
        "{:?}",
        differences(&want, &none)
    );
}

/// Blessing refuses what must not become a golden file: an empty front, a
/// coalition the model check fails, a smaller hypervolume; it takes a front
/// as good as the golden.
#[test]
fn blessing_refuses_empty_infeasible_and_worse_fronts() {
    let file = scenario_file("small", Some("task"));
    let full = run_coalition(&["solve"], &file, SEARCH);
    let got = pinned(&full);
    assert!(
        refusals(&file, &got, &full, Some(&got)).is_empty(),
        "{:?}",
        refusals(&file, &got, &full, Some(&got))
    );
    let mut empty = full.clone();
    empty["front"] = serde_json::json!([]);
    assert!(refusals(&file, &pinned(&empty), &empty, None)
        .iter()
        .any(|r| r.contains("empty")));
    let mut infeasible = full.clone();
    infeasible["front"][0]["robots"] = serde_json::json!(["r0"]);
    infeasible["selected"]["robots"] = serde_json::json!(["r0"]);
    let why = refusals(&file, &pinned(&infeasible), &infeasible, None);
    assert!(
        why.iter().any(|r| r.contains("front point 0 fails")),
        "{why:?}"
    );
    assert!(why.iter().any(|r| r.contains("selection fails")), "{why:?}");
    let mut worse = got.clone();
    let t = worse["front"][0]["time"].as_f64().expect("a time");
    worse["front"][0]["time"] = serde_json::json!(t * 2.0);
    let why = refusals(&file, &worse, &full, Some(&got));
    assert!(why.iter().any(|r| r.contains("hypervolume")), "{why:?}");
    // The volume itself: one point (1, 1, 1) under (2, 3, 4) is 1 * 2 * 3.
    assert_eq!(hypervolume(&[[1.0, 1.0, 1.0]], [2.0, 3.0, 4.0]), 6.0);
    // A second point dominated by the first adds nothing.
    assert_eq!(
        hypervolume(&[[1.0, 1.0, 1.0], [1.5, 2.0, 2.0]], [2.0, 3.0, 4.0]),
        6.0
    );
    assert_eq!(
        hypervolume(&[[1.0, 2.0, 1.0], [1.5, 1.0, 1.0]], [2.0, 3.0, 2.0]),
        1.0 + 0.5
    );
}
