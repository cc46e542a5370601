//! Coverage `subtasks`: every selected coalition staffs every sub-task with its
//! own team. The teams' sums and locational constraints are recomputed here from
//! the scenario itself (not through the solver's model code), on generated fleets
//! of 1,000, 5,000 and 10,000 robots; and a hand-worked case where the paper's
//! `task` mode is feasible and `subtasks` is not.
use coalition::core::generate::generate;
use coalition::core::model::{Coverage, Relation, Robot, Scenario, SubTask, Task};
use coalition::core::solve::{solve, Outcome, SolverConfig};
use std::collections::{HashMap, HashSet};

const TOL: f64 = 1e-9;

/// Whether `team` covers `st` (sums and every locational constraint within the
/// team), from the robots' own vectors.
fn team_covers(team: &[&Robot], st: &SubTask, task: &Task) -> Result<(), String> {
    for (k, &need) in st.sensing.iter().enumerate() {
        let got: f64 = team.iter().map(|r| r.sensing[k]).sum();
        if got < need - TOL {
            return Err(format!("sensing {k}: {got} < {need}"));
        }
    }
    for (k, &need) in st.actuating.iter().enumerate() {
        let got: f64 = team.iter().map(|r| r.actuating[k]).sum();
        if got < need - TOL {
            return Err(format!("actuating {k}: {got} < {need}"));
        }
    }
    for lc in &task.locational_constraints {
        let (ns, na) = (st.sensing[lc.sensor], st.actuating[lc.actuator]);
        let carrier = |r: &&&Robot| r.sensing[lc.sensor] > 0.0 && r.actuating[lc.actuator] > 0.0;
        match lc.relation {
            Relation::Same => {
                let s: f64 = team
                    .iter()
                    .filter(carrier)
                    .map(|r| r.sensing[lc.sensor])
                    .sum();
                let a: f64 = team
                    .iter()
                    .filter(carrier)
                    .map(|r| r.actuating[lc.actuator])
                    .sum();
                if (ns > 0.0 && s < ns - TOL) || (na > 0.0 && a < na - TOL) {
                    return Err(format!(
                        "same ({}, {}): carriers give {s}, {a}",
                        lc.sensor, lc.actuator
                    ));
                }
            }
            Relation::Different => {
                // Brute force over the carriers of both (small teams only).
                let both: Vec<&&Robot> = team.iter().filter(carrier).collect();
                assert!(both.len() <= 20, "team too large for the brute force");
                let s_only: f64 = team
                    .iter()
                    .filter(|r| r.sensing[lc.sensor] > 0.0 && r.actuating[lc.actuator] == 0.0)
                    .map(|r| r.sensing[lc.sensor])
                    .sum();
                let a_only: f64 = team
                    .iter()
                    .filter(|r| r.sensing[lc.sensor] == 0.0 && r.actuating[lc.actuator] > 0.0)
                    .map(|r| r.actuating[lc.actuator])
                    .sum();
                let ok = (0u32..1 << both.len()).any(|mask| {
                    let (mut s, mut a) = (s_only, a_only);
                    for (i, r) in both.iter().enumerate() {
                        if mask & (1 << i) != 0 {
                            s += r.sensing[lc.sensor];
                        } else {
                            a += r.actuating[lc.actuator];
                        }
                    }
                    s >= ns - TOL && a >= na - TOL
                });
                if !ok {
                    return Err(format!("different ({}, {})", lc.sensor, lc.actuator));
                }
            }
        }
    }
    Ok(())
}

/// Every sub-task of the selected coalition is staffed by its own team: the teams
/// are disjoint, they make up the coalition, and each covers its sub-task.
fn check_selected(sc: &Scenario, out: &Outcome) -> Result<(), String> {
    let sel = out.selected.as_ref().ok_or("nothing selected")?;
    let by_id: HashMap<&str, &Robot> = sc.robots.iter().map(|r| (r.id.as_str(), r)).collect();
    if out.subtasks.len() != sc.task.subtasks.len() {
        return Err(format!(
            "{} teams for {} sub-tasks",
            out.subtasks.len(),
            sc.task.subtasks.len()
        ));
    }
    let mut seen = HashSet::new();
    for (team, st) in out.subtasks.iter().zip(&sc.task.subtasks) {
        if team.name != st.name || !team.covered {
            return Err(format!("team {} (covered {})", team.name, team.covered));
        }
        let robots: Vec<&Robot> = team
            .robots
            .iter()
            .map(|id| {
                by_id
                    .get(id.as_str())
                    .copied()
                    .ok_or(format!("unknown robot {id}"))
            })
            .collect::<Result<_, _>>()?;
        for id in &team.robots {
            if !seen.insert(id.clone()) {
                return Err(format!("{id} is in two teams"));
            }
        }
        team_covers(&robots, st, &sc.task).map_err(|e| format!("team {}: {e}", st.name))?;
    }
    let members: HashSet<String> = sel.robots.iter().cloned().collect();
    if members != seen {
        return Err("the teams are not the selected coalition".into());
    }
    Ok(())
}

#[test]
fn every_selected_coalition_staffs_every_sub_task() {
    for (robots, demand) in [(1000, 4), (5000, 10), (10_000, 20)] {
        for seed in 1..=3 {
            let sc = generate(robots, seed, demand);
            assert_eq!(sc.task.coverage, Coverage::Subtasks, "the default");
            let out = solve(&sc.robots, &sc.task, &SolverConfig::default());
            if let Err(e) = check_selected(&sc, &out) {
                panic!("{robots} robots, seed {seed}: {e} ({})", out.selection_note);
            }
            // Every front point is staffed too.
            for (k, c) in out.front.iter().enumerate() {
                let as_selected = Outcome {
                    selected: Some(c.clone()),
                    subtasks: c.subtasks.clone(),
                    ..out.clone()
                };
                if let Err(e) = check_selected(&sc, &as_selected) {
                    panic!("{robots} robots, seed {seed}, front point {k}: {e}");
                }
            }
        }
    }
}

#[test]
fn task_mode_feasible_where_subtasks_is_not() {
    // Two sub-tasks each needing s0 = 2 (one sensing, one actuating kind, no
    // constraint). r0 alone has s0 = 4: it covers the task's sum (4 >= 2 + 2) but
    // can serve only one sub-task; r1 (s0 = 2) is slower. Task mode selects {r0};
    // sub-task mode must take r0 and r1, one per sub-task.
    let robot = |id: &str, s: f64, x: f64| Robot {
        id: id.into(),
        sensing: vec![s],
        actuating: vec![0.0],
        battery: 1.0,
        speed: 1.0,
        cost: 1.0,
        position: [x, 0.0, 0.0],
    };
    let sub = |name: &str| SubTask {
        name: name.into(),
        sensing: vec![2.0],
        actuating: vec![0.0],
    };
    let mut sc = generate(10, 1, 1);
    sc.robots = vec![robot("r0", 4.0, 10.0), robot("r1", 2.0, 30.0)];
    sc.task.subtasks = vec![sub("a"), sub("b")];
    sc.task.locational_constraints.clear();
    sc.task.min_battery = 0.0;
    sc.task.coverage = Coverage::Task;
    let cfg = SolverConfig::default();
    let task_mode = solve(&sc.robots, &sc.task, &cfg);
    let sel = task_mode.selected.as_ref().expect("task mode is feasible");
    assert_eq!(sel.robots, vec!["r0".to_string()]);
    assert!(
        task_mode.subtasks.iter().any(|s| !s.covered),
        "one sub-task has nobody"
    );
    sc.task.coverage = Coverage::Subtasks;
    let teams = solve(&sc.robots, &sc.task, &cfg);
    let sel = teams.selected.as_ref().expect("two robots staff both");
    assert_eq!(sel.robots, vec!["r0".to_string(), "r1".to_string()]);
    check_selected(&sc, &teams).expect("teams");
    // Without r1, sub-task mode is infeasible, and the reason says so.
    sc.robots.truncate(1);
    let none = solve(&sc.robots, &sc.task, &cfg);
    assert!(none.selected.is_none());
    assert!(
        none.selection_note.contains("staffs every sub-task"),
        "{}",
        none.selection_note
    );
}
