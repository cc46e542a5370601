//! Runs the built `coalition` binary: bad input gives one clear error and exit
//! code 2; the good paths write files that parse.
use coalition::core::model::Scenario;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_coalition"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("it-cli-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstderr: {}",
        o.status.code(),
        stderr(o)
    );
}

/// Asserts exit code 2 and a single `error: FILE: PATH: ...` line.
fn assert_bad_input(o: &Output, file: &Path, path: &str, fragment: Option<&str>) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{}: stderr {err}", file.display());
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    let want = format!("error: {}: {path}: ", file.display());
    assert!(err.starts_with(&want), "expected {want:?} in {err:?}");
    if let Some(f) = fragment {
        assert!(err.contains(f), "expected {f:?} in {err:?}");
    }
    assert!(o.stdout.is_empty(), "nothing on stdout");
}

#[test]
fn every_bad_scenario_is_rejected_with_its_path() {
    let dir = data("bad");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/data/bad")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    assert!(files.len() >= 20, "{} files", files.len());
    for file in &files {
        let expect = std::fs::read_to_string(file.with_extension("expect"))
            .unwrap_or_else(|_| panic!("{} has no .expect sibling", file.display()));
        let mut lines = expect.lines();
        let path = lines.next().expect("a path line").trim();
        let fragment = lines.next().map(str::trim).filter(|l| !l.is_empty());
        let f = file.to_str().expect("utf-8 path");
        assert_bad_input(&run(&["solve", f]), file, path, fragment);
        assert_bad_input(&run(&["enumerate", f]), file, path, fragment);
    }
}

#[test]
fn the_valid_fixture_is_valid() {
    let text = std::fs::read_to_string(data("small.json")).expect("small.json");
    let s = Scenario::from_json(&text).expect("valid");
    assert_eq!(s.robots.len(), 5);
}

#[test]
fn missing_file_exits_2() {
    let missing = data("no/such/file.json");
    let m = missing.to_str().expect("utf-8");
    for args in [vec!["solve", m], vec!["enumerate", m], vec!["metrics", m]] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2));
        let err = stderr(&o);
        assert!(
            err.starts_with(&format!("error: {m}: cannot read")),
            "{err}"
        );
        assert!(!err.contains("panicked"));
    }
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(run(&["solve"]).status.code(), Some(2));
    assert_eq!(run(&["frobnicate"]).status.code(), Some(2));
    let f = data("small.json");
    let o = run(&["solve", f.to_str().expect("utf-8"), "--algorithm", "pso"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("pso"));
    assert!(run(&["--help"]).status.success());
}

#[test]
fn bad_front_files_name_file_and_path() {
    let dir = scratch("bad-front");
    let cases = [
        ("empty.json", "", "$"),
        ("no_front.json", r#"{"algorithm": "x"}"#, "$"),
        (
            "negative.json",
            r#"{"front": [{"robots": ["a"], "time": 1, "cost": -3, "robot_count": 1}]}"#,
            "front[0].cost",
        ),
        (
            "count.json",
            r#"{"front": [{"robots": ["a"], "time": 1, "cost": 3, "robot_count": 1},
                          {"robots": ["a", "b"], "time": 1, "cost": 3, "robot_count": 3}]}"#,
            "front[1].robot_count",
        ),
        (
            "type.json",
            r#"{"front": [{"time": "late", "cost": 3, "robot_count": 1}]}"#,
            "front[0].time",
        ),
    ];
    let good = dir.join("good.json");
    std::fs::write(
        &good,
        r#"{"front": [{"time": 1, "cost": 1, "robot_count": 1}]}"#,
    )
    .expect("write");
    for (name, text, path) in cases {
        let file = dir.join(name);
        std::fs::write(&file, text).expect("write");
        let f = file.to_str().expect("utf-8");
        let g = good.to_str().expect("utf-8");
        assert_bad_input(&run(&["metrics", g, f]), &file, path, None);
        assert_bad_input(&run(&["metrics", g, "--reference", f]), &file, path, None);
    }
}

#[test]
fn generate_is_deterministic_and_valid() {
    let dir = scratch("generate");
    let a = run(&["generate", "--robots", "25", "--seed", "9", "--demand", "3"]);
    let b = run(&["generate", "--robots", "25", "--seed", "9", "--demand", "3"]);
    assert_ok(&a);
    assert_eq!(a.stdout, b.stdout, "byte-identical");
    let out = dir.join("s.json");
    assert_ok(&run(&[
        "generate",
        "--robots",
        "25",
        "--seed",
        "9",
        "--demand",
        "3",
        "--out",
        out.to_str().expect("utf-8"),
    ]));
    assert_eq!(
        std::fs::read(&out).expect("written"),
        a.stdout,
        "--out writes the same bytes"
    );
    let s = Scenario::from_json(&stdout(&a)).expect("valid scenario");
    assert_eq!(s.robots.len(), 25);
    assert_eq!(s.task.id, "t9");
    let other = run(&[
        "generate", "--robots", "25", "--seed", "10", "--demand", "3",
    ]);
    assert_ne!(other.stdout, a.stdout);
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).expect("front file written");
    serde_json::from_str(&text).expect("front file is JSON")
}

/// Checks the shape of a front file and returns its points.
fn check_front(v: &Value) -> Vec<[f64; 3]> {
    for key in [
        "algorithm",
        "seed",
        "population",
        "iterations",
        "candidates",
        "evaluations",
        "seconds",
        "timings",
        "front",
        "selected",
        "selection_note",
    ] {
        assert!(v.get(key).is_some(), "front file lacks {key}: {v}");
    }
    for key in ["filter", "evaluate", "feasibility", "repository", "ranking"] {
        assert!(v["timings"][key].is_number(), "timings.{key}");
    }
    let front = v["front"].as_array().expect("front is an array");
    front
        .iter()
        .map(|p| {
            let robots = p["robots"].as_array().expect("robots");
            let count = p["robot_count"].as_u64().expect("robot_count");
            assert_eq!(robots.len() as u64, count, "{p}");
            assert!(count >= 1);
            let time = p["time"].as_f64().expect("time");
            let cost = p["cost"].as_f64().expect("cost");
            assert!(
                time.is_finite()
                    && time >= 0.0
                    && cost.is_finite()
                    && cost >= 1.0 * count as f64 - 1e-9
            );
            [time, cost, count as f64]
        })
        .collect()
}

/// A generated 10-robot scenario that has a feasible coalition (seed 1, demand 1;
/// not every seed does, see the spec).
fn ten_robots(dir: &Path) -> PathBuf {
    let s = dir.join("ten.json");
    assert_ok(&run(&[
        "generate",
        "--robots",
        "10",
        "--seed",
        "1",
        "--demand",
        "1",
        "--out",
        s.to_str().expect("utf-8"),
    ]));
    s
}

#[test]
fn solve_enumerate_and_metrics_on_ten_robots() {
    let dir = scratch("ten");
    let scenario = ten_robots(&dir);
    let sc = scenario.to_str().expect("utf-8");
    let truth = dir.join("true.json");
    let o = run(&["enumerate", sc, "--out", truth.to_str().expect("utf-8")]);
    assert_ok(&o);
    assert!(stdout(&o).contains("enumerate"), "summary: {}", stdout(&o));
    let t = read_json(&truth);
    let true_points = check_front(&t);
    assert_eq!(t["algorithm"], "enumerate");
    let n = t["candidates"].as_u64().expect("candidates");
    assert_eq!(t["evaluations"].as_u64(), Some((1u64 << n) - 1));
    assert!(!true_points.is_empty(), "seed 1 has a feasible coalition");
    assert!(t["selected"].is_object());

    let mut fronts = Vec::new();
    for alg in ["qmopso", "nsga2", "spea2"] {
        let out = dir.join(format!("{alg}.json"));
        let o = run(&[
            "solve",
            sc,
            "--algorithm",
            alg,
            "--population",
            "20",
            "--iterations",
            "20",
            "--seed",
            "3",
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        assert_ok(&o);
        let text = stdout(&o);
        assert!(text.contains(alg) && text.contains("selected"), "{text}");
        let v = read_json(&out);
        assert_eq!(v["algorithm"], alg);
        let pts = check_front(&v);
        // The true front covers every point an optimizer reports.
        for p in &pts {
            assert!(
                true_points
                    .iter()
                    .any(|q| (0..3).all(|k| q[k] <= p[k] + 1e-9)),
                "{alg} point {p:?} beats the true front"
            );
        }
        fronts.push(out);
    }

    // metrics: table and JSON, coverage for both ordered pairs.
    let a = fronts[0].to_str().expect("utf-8");
    let b = fronts[1].to_str().expect("utf-8");
    let o = run(&["metrics", a, b]);
    assert_ok(&o);
    assert!(stdout(&o).contains("set coverage"));
    let o = run(&[
        "metrics",
        a,
        b,
        "--reference",
        truth.to_str().expect("utf-8"),
        "--json",
    ]);
    assert_ok(&o);
    let m: Value = serde_json::from_str(&stdout(&o)).expect("metrics JSON");
    assert_eq!(m["reference_is_true_front"], true);
    let cov = m["coverage"].as_array().expect("coverage");
    assert_eq!(cov.len(), 2);
    assert!(cov[0][1].is_number() && cov[1][0].is_number(), "{m}");
    assert_eq!(m["fronts"].as_array().expect("fronts").len(), 2);
    assert_eq!(m["algorithms"][1], "nsga2");
    // The true front against itself: no errors, full coverage.
    let tf = truth.to_str().expect("utf-8");
    let o = run(&["metrics", tf, a, "--reference", tf, "--json"]);
    assert_ok(&o);
    let m: Value = serde_json::from_str(&stdout(&o)).expect("metrics JSON");
    assert_eq!(m["fronts"][0]["error_ratio"], 0.0);
    assert_eq!(m["coverage"][0][1], 1.0);
}

#[test]
fn exact_solve_gives_the_enumerated_front_proven_optimal() {
    let dir = scratch("exact");
    let cases = ["task", "subtasks"]
        .into_iter()
        .flat_map(|c| ["1", "2", "4"].map(move |s| (c, s)));
    for (coverage, seed) in cases {
        let scenario = dir.join(format!("s{seed}-{coverage}.json"));
        let sc = scenario.to_str().expect("utf-8");
        assert_ok(&run(&[
            "generate",
            "--robots",
            "16",
            "--seed",
            seed,
            "--demand",
            "1",
            "--coverage",
            coverage,
            "--out",
            sc,
        ]));
        let truth = dir.join(format!("true{seed}-{coverage}.json"));
        assert_ok(&run(&[
            "enumerate",
            sc,
            "--out",
            truth.to_str().expect("utf-8"),
        ]));
        let exact = dir.join(format!("exact{seed}-{coverage}.json"));
        let o = run(&[
            "solve",
            sc,
            "--algorithm",
            "exact",
            "--time-limit",
            "600",
            "--out",
            exact.to_str().expect("utf-8"),
        ]);
        assert_ok(&o);
        assert!(stdout(&o).contains("proven optimal"), "{}", stdout(&o));
        let (t, e) = (read_json(&truth), read_json(&exact));
        assert_eq!(e["algorithm"], "exact");
        assert_eq!(e["optimal"], true);
        let (mut tp, mut ep) = (check_front(&t), check_front(&e));
        let key = |p: &[f64; 3]| (p[0].to_bits(), p[1].to_bits(), p[2].to_bits());
        tp.sort_by_key(key);
        ep.sort_by_key(key);
        assert_eq!(tp.len(), ep.len(), "{coverage} seed {seed}");
        for (a, b) in tp.iter().zip(&ep) {
            assert!(
                (0..3).all(|k| (a[k] - b[k]).abs() <= 1e-9),
                "{coverage} seed {seed}: {a:?} {b:?}"
            );
        }
        // The same coalition; its teams may differ where several staff it.
        for field in ["robots", "cost", "time", "robot_count"] {
            assert_eq!(
                t["selected"][field], e["selected"][field],
                "{coverage} seed {seed}: selected {field}"
            );
        }
    }
    // A limit that is not a positive number of seconds is a usage error.
    let sc = dir.join("s1-task.json");
    let sc = sc.to_str().expect("utf-8");
    for bad in ["0", "-1", "nan", "soon"] {
        let o = run(&["solve", sc, "--algorithm", "exact", "--time-limit", bad]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "--time-limit {bad}: {}",
            stderr(&o)
        );
    }
}

#[test]
fn solve_json_output_is_the_front_file() {
    let dir = scratch("json");
    let scenario = ten_robots(&dir);
    let out = dir.join("f.json");
    let o = run(&[
        "solve",
        scenario.to_str().expect("utf-8"),
        "--population",
        "10",
        "--iterations",
        "5",
        "--json",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert_ok(&o);
    let printed: Value = serde_json::from_str(&stdout(&o)).expect("--json prints JSON");
    check_front(&printed);
    assert_eq!(printed, read_json(&out));
    assert_eq!(printed["algorithm"], "qmopso");
    assert_eq!(printed["population"], 10);
    // Same seed, same front.
    let again = run(&[
        "solve",
        scenario.to_str().expect("utf-8"),
        "--population",
        "10",
        "--iterations",
        "5",
        "--json",
    ]);
    let again: Value = serde_json::from_str(&stdout(&again)).expect("JSON");
    assert_eq!(again["front"], printed["front"]);
    let e = run(&["enumerate", scenario.to_str().expect("utf-8"), "--json"]);
    assert_ok(&e);
    let e: Value = serde_json::from_str(&stdout(&e)).expect("JSON");
    assert_eq!(e["algorithm"], "enumerate");
}

#[test]
fn small_fixture_solves_to_the_feasible_pair() {
    let f = data("small.json");
    let o = run(&["enumerate", f.to_str().expect("utf-8"), "--json"]);
    assert_ok(&o);
    let v: Value = serde_json::from_str(&stdout(&o)).expect("JSON");
    // r4 is filtered out (battery 0.2); 4 candidates.
    assert_eq!(v["candidates"], 4);
    // Worked by hand: the task needs sensing (2, 1, 0) and actuating (1, 0, 0),
    // sensor 0 and actuator 0 on the same robots. r3 alone carries it (time
    // 400 sqrt 2 / 2, cost 9); r1 + r2 carry it together (both have sensor 0
    // and actuator 0; time 200 sqrt 2 / 0.8 of r2, cost 5). Every other feasible
    // coalition contains r3 and is dominated by it; r0 has no actuator 0.
    let coalition = |c: &Value| -> (Vec<String>, f64, f64, u64) {
        let ids = c["robots"].as_array().expect("robots");
        (
            ids.iter()
                .map(|r| r.as_str().expect("id").to_string())
                .collect(),
            c["time"].as_f64().expect("time"),
            c["cost"].as_f64().expect("cost"),
            c["robot_count"].as_u64().expect("robot_count"),
        )
    };
    let mut front: Vec<_> = v["front"]
        .as_array()
        .expect("front")
        .iter()
        .map(coalition)
        .collect();
    front.sort_by_key(|a| a.3);
    let want = [
        (vec!["r3".to_string()], 400.0 * 2f64.sqrt() / 2.0, 9.0, 1),
        (
            vec!["r1".to_string(), "r2".to_string()],
            200.0 * 2f64.sqrt() / 0.8,
            5.0,
            2,
        ),
    ];
    assert_eq!(front.len(), want.len(), "{v}");
    for (got, want) in front.iter().zip(&want) {
        assert_eq!(got.0, want.0, "{v}");
        assert!(
            (got.1 - want.1).abs() < 1e-9,
            "time {} vs {}",
            got.1,
            want.1
        );
        assert_eq!((got.2, got.3), (want.2, want.3), "{v}");
    }
    // Time weight 1 only: PROMETHEE II picks the faster coalition, {r3}.
    assert_eq!(coalition(&v["selected"]), front[0], "{v}");
    assert_eq!(v["subtasks"][0]["robots"], serde_json::json!(["r3"]), "{v}");
}

#[test]
fn too_many_candidates_to_enumerate() {
    let dir = scratch("big");
    let s = dir.join("big.json");
    assert_ok(&run(&[
        "generate",
        "--robots",
        "200",
        "--seed",
        "1",
        "--out",
        s.to_str().expect("utf-8"),
    ]));
    let o = run(&["enumerate", s.to_str().expect("utf-8")]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("big.json") && err.contains("at most 22"),
        "{err}"
    );
}
