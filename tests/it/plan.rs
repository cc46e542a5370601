//! `coalition plan` and `generate --tasks`: the plan file as the spec has it,
//! every coalition valid for the independent check, and bad input named.
use coalition::core::multi_task::check::check_plan;
use coalition::core::multi_task::{MultiScenario, Plan};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A wall-time cap no plan here reaches, so each stops at its work budget
/// alone (the default 2 s cap could cut a plan on a loaded machine).
const DAY: &str = "86400";

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_coalition"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("it-plan-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn plan_writes_the_spec_plan_file() {
    let dir = scratch("file");
    let multi = dir.join("multi.json");
    let out = dir.join("plan.json");
    let m = multi.to_str().expect("utf-8");
    ok(&run(&[
        "generate",
        "--robots",
        "120",
        "--seed",
        "2",
        "--tasks",
        "6",
        "--priority-levels",
        "2",
        "--out",
        m,
    ]));
    let path = out.to_str().expect("utf-8");
    let o = run(&["plan", m, "--out", path, "--json", "--time-limit", DAY]);
    ok(&o);
    let v: Value = serde_json::from_slice(&o.stdout).expect("json");
    for key in [
        "algorithm",
        "seconds",
        "optimal",
        "staffed",
        "staffed_by_priority",
        "sum_time",
        "sum_cost",
        "tasks",
    ] {
        assert!(v.get(key).is_some(), "{key} missing");
    }
    let tasks = v["tasks"].as_array().expect("tasks");
    assert_eq!(tasks.len(), 6);
    assert_eq!(v["staffed"], 6, "120 robots staff the six tasks");
    for t in tasks {
        assert!(t["id"].is_string() && t["priority"].is_u64() && t["reason"].is_string());
        for key in ["robots", "time", "cost", "robot_count", "subtasks"] {
            assert!(t["selected"].get(key).is_some(), "{key} missing");
        }
    }
    let plan: Plan =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("plan file")).expect("plan");
    let scenario =
        MultiScenario::from_json(&std::fs::read_to_string(&multi).expect("read")).expect("valid");
    check_plan(&scenario, &plan).expect("every coalition valid");
    let base = run(&["plan", m, "--algorithm", "fcfs", "--json"]);
    ok(&base);
    let base: Plan = serde_json::from_slice(&base.stdout).expect("fcfs plan");
    assert!(
        !plan.score().compare(&base.score()).is_lt(),
        "the planner's {:?} is worse than first come first served's {:?}",
        plan.score(),
        base.score()
    );
}

#[test]
fn bad_multi_task_input_names_the_field() {
    let dir = scratch("bad");
    let multi = dir.join("bad.json");
    let m = multi.to_str().expect("utf-8");
    ok(&run(&[
        "generate", "--robots", "5", "--seed", "1", "--tasks", "2", "--out", m,
    ]));
    let mut v: Value =
        serde_json::from_str(&std::fs::read_to_string(&multi).expect("read")).expect("json");
    v["tasks"][1]["deadline"] = serde_json::json!("soon");
    std::fs::write(&multi, v.to_string()).expect("write");
    let o = run(&["plan", m]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with(&format!("error: {m}: tasks[1].deadline: ")),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1);
}

#[test]
fn planning_twice_gives_the_same_plan_file_but_its_seconds() {
    let dir = scratch("twice");
    let multi = dir.join("multi.json");
    let m = multi.to_str().expect("utf-8");
    ok(&run(&[
        "generate", "--robots", "150", "--seed", "4", "--tasks", "8", "--out", m,
    ]));
    let plans: Vec<Value> = (0..2)
        .map(|_| {
            let o = run(&["plan", m, "--json", "--time-limit", DAY]);
            ok(&o);
            let mut v: Value = serde_json::from_slice(&o.stdout).expect("json");
            assert!(v["seconds"].as_f64().is_some_and(|s| s >= 0.0));
            v["seconds"] = Value::Null;
            v
        })
        .collect();
    assert_eq!(plans[0], plans[1]);
}
