//! Golden fronts: the front and the selected coalition of every algorithm and
//! profile on fixed scenarios, pinned in `tests/data/golden/`, so that a change of
//! any optimizer's output fails here, naming the scenario and the run, instead of
//! resting on a by-hand diff.
//!
//! What is compared: each front coalition's members (ids), time and cost (relative
//! tolerance [`TOLERANCE`]) and size, in the printed order, and the selected
//! coalition's members. Not compared: timings, evaluation counts, notes.
//!
//! Re-bless on purpose (after a change that is meant to move fronts), then review
//! the diff of `tests/data/golden/` and commit it with the change:
//!
//! ```text
//! COALITION_BLESS=1 cargo test --release --test it golden
//! ```
//!
//! The runs are the rows of three tables: [`SCENARIOS`] (scenario files under
//! `tests/data/golden/scenarios/`), [`COVERAGES`] (a value written into the
//! scenario's task as `"coverage"`, or none) and [`RUNS`] (a `coalition` command
//! line). A new coverage mode or algorithm is one line there, then a re-bless.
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
    serde_json::json!({
        "front": front,
        "selected": front_file["selected"]["robots"],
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
    if want["selected"] != got["selected"] {
        out.push(format!(
            "selected {} (golden {})",
            got["selected"], want["selected"]
        ));
    }
    out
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
                let got = pinned(&run_coalition(run.command, &file, run.options));
                let path = golden_dir().join(&case).join(format!("{}.json", run.name));
                if bless {
                    std::fs::create_dir_all(path.parent().expect("parent")).expect("mkdir");
                    let text = serde_json::to_string_pretty(&got).expect("JSON") + "\n";
                    std::fs::write(&path, text).expect("write golden");
                    continue;
                }
                let want = match std::fs::read_to_string(&path) {
                    Ok(t) => serde_json::from_str::<Value>(&t).expect("golden JSON"),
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
            "selected": selected,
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
        1
    );
    let none = serde_json::json!({"front": [], "selected": null});
    assert_eq!(
        differences(&want, &none).len(),
        2,
        "{:?}",
        differences(&want, &none)
    );
}
