//! An independent check of a plan, written from the spec alone (it does not use
//! [`crate::core::problem::Problem`]): every robot in at most one coalition, and
//! every coalition feasible for its own task: known members that pass
//! `min_battery`, the reported time and cost equal to the members' (arrival of the
//! last member, summed cost), the thresholds and the deadline, and the capability
//! requirement with the locational constraints in the task's coverage mode
//! (`subtasks`: every reported sub-task team covers its own sub-task; `task`: the
//! whole coalition covers the task).
use super::{MultiScenario, Plan, PlanTask};
use crate::core::model::{Coverage, Relation, Robot, Task};
use crate::core::solve::CoalitionSummary;
use std::collections::HashMap;

/// Tolerance of the capability sums (the spec's 1e-9).
const EPS: f64 = 1e-9;

/// Why a plan is not valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanCheckError {
    /// The plan's tasks are not the scenario's (count or ids).
    #[error("the plan's tasks are not the scenario's")]
    Tasks,
    /// A coalition names a robot the fleet does not have.
    #[error("task {task}: unknown robot {robot}")]
    UnknownRobot {
        /// Task id.
        task: String,
        /// Robot id.
        robot: String,
    },
    /// A robot serves two tasks (or twice in one).
    #[error("robot {robot} is in the coalitions of {first} and {second}")]
    Shared {
        /// Robot id.
        robot: String,
        /// The first task.
        first: String,
        /// The second task.
        second: String,
    },
    /// A coalition breaks a rule of its task.
    #[error("task {task}: {what}")]
    Infeasible {
        /// Task id.
        task: String,
        /// Which rule, and by how much.
        what: String,
    },
}

/// Checks `plan` against `scenario` (see the module docs).
pub fn check_plan(scenario: &MultiScenario, plan: &Plan) -> Result<(), PlanCheckError> {
    if plan.tasks.len() != scenario.tasks.len()
        || plan
            .tasks
            .iter()
            .zip(&scenario.tasks)
            .any(|(p, t)| p.id != t.task.id)
    {
        return Err(PlanCheckError::Tasks);
    }
    let index: HashMap<&str, &Robot> = scenario.robots.iter().map(|r| (r.id.as_str(), r)).collect();
    let mut owner: HashMap<&str, &str> = HashMap::new();
    for (line, task) in plan.tasks.iter().zip(&scenario.tasks) {
        let Some(sel) = &line.selected else { continue };
        let mut members = Vec::with_capacity(sel.robots.len());
        for id in &sel.robots {
            let robot = index
                .get(id.as_str())
                .ok_or_else(|| PlanCheckError::UnknownRobot {
                    task: line.id.clone(),
                    robot: id.clone(),
                })?;
            if let Some(first) = owner.insert(id, &line.id) {
                return Err(PlanCheckError::Shared {
                    robot: id.clone(),
                    first: first.to_string(),
                    second: line.id.clone(),
                });
            }
            members.push(*robot);
        }
        check_coalition(task, sel, &members).map_err(|what| PlanCheckError::Infeasible {
            task: line.id.clone(),
            what,
        })?;
    }
    Ok(())
}

/// One coalition against its task; the error says which rule fails.
fn check_coalition(
    pt: &PlanTask,
    sel: &CoalitionSummary,
    members: &[&Robot],
) -> Result<(), String> {
    let task = &pt.task;
    if members.is_empty() {
        return Err("empty coalition".into());
    }
    if let Some(r) = members.iter().find(|r| r.battery < task.min_battery) {
        return Err(format!(
            "{} has battery {} < min_battery {}",
            r.id, r.battery, task.min_battery
        ));
    }
    let time = members
        .iter()
        .map(|r| r.travel_time(task.target))
        .fold(0.0, f64::max);
    let cost: f64 = members.iter().map(|r| r.cost).sum();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * (1.0 + a.abs().max(b.abs()));
    if !close(time, sel.time) || !close(cost, sel.cost) || sel.robot_count != members.len() {
        return Err(format!(
            "reported time/cost/count differ from the members' ({time}, {cost}, {})",
            members.len()
        ));
    }
    let limit = pt.deadline.map_or(task.max_time, |d| d.min(task.max_time));
    if time > limit + EPS {
        return Err(format!(
            "arrival {time} s after the limit {limit} s (max_time or deadline)"
        ));
    }
    if cost > task.max_cost + EPS || members.len() > task.max_robots {
        return Err("over max_cost or max_robots".into());
    }
    match task.coverage {
        Coverage::Task => {
            let (s, a) = task.requirement();
            covers(&s, &a, task, members).map_err(|e| format!("coalition: {e}"))
        }
        Coverage::Subtasks => check_teams(task, sel, members),
    }
}

/// Coverage `subtasks`: the reported teams split the members, each covering its
/// own sub-task.
fn check_teams(task: &Task, sel: &CoalitionSummary, members: &[&Robot]) -> Result<(), String> {
    if task.subtasks.len() == 1 && sel.subtasks.is_empty() {
        let st = &task.subtasks[0];
        return covers(&st.sensing, &st.actuating, task, members);
    }
    if sel.subtasks.len() != task.subtasks.len() {
        return Err("the sub-task split does not list every sub-task".into());
    }
    let mut seen = 0;
    for (split, st) in sel.subtasks.iter().zip(&task.subtasks) {
        let team: Vec<&Robot> = members
            .iter()
            .copied()
            .filter(|r| split.robots.contains(&r.id))
            .collect();
        if team.len() != split.robots.len() {
            return Err(format!(
                "sub-task {} names robots outside the coalition",
                st.name
            ));
        }
        seen += team.len();
        covers(&st.sensing, &st.actuating, task, &team)
            .map_err(|e| format!("sub-task {}: {e}", st.name))?;
    }
    if seen != members.len() {
        return Err("the sub-task teams do not split the coalition".into());
    }
    Ok(())
}

/// Whether `team` supplies `(s, a)` and meets every locational constraint for it.
fn covers(s: &[f64], a: &[f64], task: &Task, team: &[&Robot]) -> Result<(), String> {
    for (j, &need) in s.iter().enumerate() {
        let got: f64 = team.iter().map(|r| r.sensing[j]).sum();
        if got + EPS < need {
            return Err(format!("sensing {j}: {got} < {need}"));
        }
    }
    for (l, &need) in a.iter().enumerate() {
        let got: f64 = team.iter().map(|r| r.actuating[l]).sum();
        if got + EPS < need {
            return Err(format!("actuating {l}: {got} < {need}"));
        }
    }
    for c in &task.locational_constraints {
        let (ns, na) = (s[c.sensor], a[c.actuator]);
        let ok = match c.relation {
            Relation::Same => {
                let both = team
                    .iter()
                    .filter(|r| r.sensing[c.sensor] > 0.0 && r.actuating[c.actuator] > 0.0);
                let (gs, ga) = both.fold((0.0, 0.0), |(x, y), r| {
                    (x + r.sensing[c.sensor], y + r.actuating[c.actuator])
                });
                (ns <= 0.0 || gs + EPS >= ns) && (na <= 0.0 || ga + EPS >= na)
            }
            Relation::Different => splits(team, c.sensor, c.actuator, ns, na),
        };
        if !ok {
            return Err(format!(
                "locational constraint (sensor {}, actuator {}) fails",
                c.sensor, c.actuator
            ));
        }
    }
    Ok(())
}

/// `different`: the team splits into a group supplying `ns` of sensing `j` and a
/// disjoint one supplying `na` of actuating `l` (members carrying both go to either
/// side; decided by trying every side for them, up to 20 such members).
fn splits(team: &[&Robot], j: usize, l: usize, ns: f64, na: f64) -> bool {
    let (mut base_s, mut base_a, mut both) = (0.0, 0.0, Vec::new());
    for r in team {
        match (r.sensing[j] > 0.0, r.actuating[l] > 0.0) {
            (true, true) => both.push((r.sensing[j], r.actuating[l])),
            (true, false) => base_s += r.sensing[j],
            (false, true) => base_a += r.actuating[l],
            (false, false) => {}
        }
    }
    if both.len() > 20 {
        let all_s: f64 = both.iter().map(|b| b.0).sum();
        let all_a: f64 = both.iter().map(|b| b.1).sum();
        return crate::core::problem::can_split(
            (ns - base_s).max(0.0),
            (na - base_a).max(0.0),
            &mut both,
        ) || (base_s + all_s + EPS >= ns && base_a + EPS >= na)
            || (base_a + all_a + EPS >= na && base_s + EPS >= ns);
    }
    (0u32..1 << both.len()).any(|mask| {
        let (mut gs, mut ga) = (base_s, base_a);
        for (k, b) in both.iter().enumerate() {
            if mask >> k & 1 == 1 {
                gs += b.0
            } else {
                ga += b.1
            }
        }
        (ns <= 0.0 || gs + EPS >= ns) && (na <= 0.0 || ga + EPS >= na)
    })
}
