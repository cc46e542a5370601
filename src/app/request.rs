//! From a [`Request`] to a domain [`Task`], and from a solver [`Outcome`] to
//! an [`Answer`].
//!
//! Validation names the request's own fields (`subtasks[1].sensing`,
//! `locational_constraints[0].relation`, `weight_cost`, ...). Conversion rules:
//! `max_robots` 0 means no limit (`usize::MAX`), `max_time` / `max_cost` 0 mean
//! no limit (`f64::MAX`), a `deadline` (0: none) bounds the arrival like
//! `max_time` (the smaller applies), a negative `min_battery` means the node's
//! `min_battery` parameter, and all three weights 0 mean the node's
//! `weight_*` parameters.
use crate::core::model::{
    not_finite_nonneg, Coverage, CriteriaWeights, LocationalConstraint as Lc, Relation, SubTask,
    Task,
};
use crate::core::solve::Outcome;

use super::interface::{coverage, Answer, Constraint, Need, Request, Stamp, Status, Team};
use super::params::Params;

/// Why a request gets no solve.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// Invalid: the field and what is wrong (answered `REJECTED`).
    Rejected {
        /// The field, in request terms.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// Valid but unanswerable (answered `INFEASIBLE`).
    Infeasible(String),
}

impl Verdict {
    /// A rejection naming `field`.
    pub fn rejected(field: impl Into<String>, message: impl Into<String>) -> Verdict {
        Verdict::Rejected {
            field: field.into(),
            message: message.into(),
        }
    }

    /// The answer's `reason` text.
    pub fn reason(&self) -> String {
        match self {
            Verdict::Rejected { field, message } => format!("{field}: {message}"),
            Verdict::Infeasible(r) => r.clone(),
        }
    }
}

fn finite_nonneg(field: &str, x: f64) -> Result<(), Verdict> {
    not_finite_nonneg(x).map_or(Ok(()), |m| Err(Verdict::rejected(field, m)))
}

/// Validates `req` against the fleet's vector lengths (`None`: no robot known
/// yet) and converts it, filling the defaults from `params`.
pub fn to_task(
    req: &Request,
    dims: Option<(usize, usize)>,
    params: &Params,
) -> Result<Task, Verdict> {
    check_fields(req)?;
    let Some((r, d)) = dims else {
        return Err(Verdict::Infeasible(
            "no robots known: no valid RobotCapabilities received yet".into(),
        ));
    };
    check_lengths(&req.subtasks, r, d)?;
    let constraints = req
        .locational_constraints
        .iter()
        .enumerate()
        .map(|(k, c)| constraint(k, c, r, d))
        .collect::<Result<Vec<_>, _>>()?;
    let unlimited = |x: f64| if x == 0.0 { f64::MAX } else { x };
    let min_battery = f64::from(req.min_battery);
    Ok(Task {
        id: req.task_id.clone(),
        target: req.target,
        subtasks: req.subtasks.iter().map(subtask).collect(),
        locational_constraints: constraints,
        max_robots: if req.max_robots == 0 {
            usize::MAX
        } else {
            req.max_robots as usize
        },
        max_time: unlimited(req.max_time).min(unlimited(req.deadline)),
        max_cost: unlimited(req.max_cost),
        min_battery: if min_battery < 0.0 {
            params.min_battery
        } else {
            min_battery
        },
        criteria_weights: weights(req, params),
        coverage: coverage_of(req.coverage, params)?,
    })
}

/// The checks that need no fleet: ids, numbers, sub-tasks, relations.
fn check_fields(req: &Request) -> Result<(), Verdict> {
    if req.task_id.trim().is_empty() {
        return Err(Verdict::rejected("task_id", "must be a non-empty string"));
    }
    for (axis, x) in ["x", "y", "z"].into_iter().zip(req.target) {
        if !x.is_finite() {
            return Err(Verdict::rejected(
                format!("target.{axis}"),
                format!("must be finite, got {x}"),
            ));
        }
    }
    check_needs(&req.subtasks)?;
    for (k, c) in req.locational_constraints.iter().enumerate() {
        if c.relation != Constraint::SAME && c.relation != Constraint::DIFFERENT {
            return Err(Verdict::rejected(
                format!("locational_constraints[{k}].relation"),
                format!("must be SAME (0) or DIFFERENT (1), got {}", c.relation),
            ));
        }
    }
    finite_nonneg("max_time", req.max_time)?;
    finite_nonneg("max_cost", req.max_cost)?;
    finite_nonneg("deadline", req.deadline)?;
    let min_battery = f64::from(req.min_battery);
    if min_battery.is_nan() || min_battery > 1.0 {
        return Err(Verdict::rejected(
            "min_battery",
            format!("must be in [0, 1] (or < 0 for the node's default), got {min_battery}"),
        ));
    }
    finite_nonneg("weight_time", req.weight_time)?;
    finite_nonneg("weight_cost", req.weight_cost)?;
    finite_nonneg("weight_robots", req.weight_robots)
}

/// At least one sub-task, every entry finite and >= 0, one of them > 0.
fn check_needs(needs: &[Need]) -> Result<(), Verdict> {
    if needs.is_empty() {
        return Err(Verdict::rejected(
            "subtasks",
            "must hold at least one sub-task",
        ));
    }
    let mut any_positive = false;
    for (k, st) in needs.iter().enumerate() {
        for (side, v) in [("sensing", &st.sensing), ("actuating", &st.actuating)] {
            for (i, &x) in v.iter().enumerate() {
                if !x.is_finite() || x < 0.0 {
                    return Err(Verdict::rejected(
                        format!("subtasks[{k}].{side}"),
                        format!("entry {i} must be a finite number >= 0, got {x}"),
                    ));
                }
                any_positive |= x > 0.0;
            }
        }
    }
    if !any_positive {
        return Err(Verdict::rejected(
            "subtasks",
            "no positive requirement: at least one sensing or actuating entry must be > 0",
        ));
    }
    Ok(())
}

/// Every sub-task's vectors as long as the fleet's (`r` sensing, `d` actuating).
fn check_lengths(needs: &[Need], r: usize, d: usize) -> Result<(), Verdict> {
    for (k, st) in needs.iter().enumerate() {
        for (side, len, want) in [
            ("sensing", st.sensing.len(), r),
            ("actuating", st.actuating.len(), d),
        ] {
            if len != want {
                return Err(Verdict::rejected(
                    format!("subtasks[{k}].{side}"),
                    format!("has length {len}, the fleet's {side} vectors have length {want}"),
                ));
            }
        }
    }
    Ok(())
}

/// Constraint `k`, its indices checked against the fleet's `r` and `d` kinds.
fn constraint(k: usize, c: &Constraint, r: usize, d: usize) -> Result<Lc, Verdict> {
    for (side, index, kinds, what) in [
        ("sensor", c.sensor, r, "sensing"),
        ("actuator", c.actuator, d, "actuating"),
    ] {
        if index as usize >= kinds {
            return Err(Verdict::rejected(
                format!("locational_constraints[{k}].{side}"),
                format!("index {index} out of range (the fleet has {kinds} {what} kinds)"),
            ));
        }
    }
    Ok(Lc {
        sensor: c.sensor as usize,
        actuator: c.actuator as usize,
        relation: if c.relation == Constraint::SAME {
            Relation::Same
        } else {
            Relation::Different
        },
    })
}

fn subtask(s: &Need) -> SubTask {
    SubTask {
        name: s.name.clone(),
        sensing: s.sensing.clone(),
        actuating: s.actuating.clone(),
    }
}

/// The request's weights, or the node's when all three are 0.
fn weights(req: &Request, params: &Params) -> CriteriaWeights {
    if req.weight_time + req.weight_cost + req.weight_robots > 0.0 {
        CriteriaWeights {
            time: req.weight_time,
            cost: req.weight_cost,
            robots: req.weight_robots,
        }
    } else {
        CriteriaWeights {
            time: params.weight_time,
            cost: params.weight_cost,
            robots: params.weight_robots,
        }
    }
}

fn coverage_of(code: u8, params: &Params) -> Result<Coverage, Verdict> {
    match code {
        coverage::DEFAULT => Ok(params.coverage),
        coverage::TASK => Ok(Coverage::Task),
        coverage::SUBTASKS => Ok(Coverage::Subtasks),
        other => Err(Verdict::rejected(
            "coverage",
            format!(
                "must be COVERAGE_DEFAULT (0), COVERAGE_TASK (1) or COVERAGE_SUBTASKS (2), got {other}"
            ),
        )),
    }
}

/// The seed of one task's solve: the `seed` parameter mixed with a hash of the
/// task id (FNV-1a, then SplitMix64), so reruns are reproducible and different
/// tasks get different streams.
pub fn task_seed(seed: i64, task_id: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in task_id.as_bytes() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    let mut z = h ^ (seed as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// `n` as a message count (saturating).
pub fn count(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// An answer without a solve (`REJECTED`, or `INFEASIBLE` before the solver).
pub fn verdict_answer(
    task_id: &str,
    verdict: &Verdict,
    candidates: usize,
    algorithm: &str,
) -> Answer {
    Answer {
        stamp: Stamp::now(),
        task_id: task_id.to_string(),
        status: match verdict {
            Verdict::Rejected { .. } => Status::Rejected,
            Verdict::Infeasible(_) => Status::Infeasible,
        },
        reason: verdict.reason(),
        candidates: count(candidates),
        algorithm: algorithm.to_string(),
        ..Answer::default()
    }
}

/// A team with its members sorted.
pub fn team(name: &str, robots: &[String], covered: bool) -> Team {
    let mut robot_ids = robots.to_vec();
    robot_ids.sort();
    Team {
        name: name.to_string(),
        robot_ids,
        covered,
    }
}

/// The answer to `req` for its solve's outcome: an `INFEASIBLE` answer of a
/// request with a deadline says the earliest arrival found (the front is
/// found before the limits apply).
pub fn solved_answer(req: &Request, out: &Outcome) -> Answer {
    let mut a = outcome_answer(&req.task_id, out);
    if a.status == Status::Infeasible && req.deadline > 0.0 {
        let earliest = out
            .front
            .iter()
            .map(|c| c.time)
            .fold(f64::INFINITY, f64::min);
        if earliest.is_finite() {
            a.reason = format!(
                "{}; deadline {} s: the earliest arrival found is {earliest:.1} s",
                a.reason, req.deadline
            );
        }
    }
    a
}

/// The answer for a solve's outcome.
pub fn outcome_answer(task_id: &str, out: &Outcome) -> Answer {
    let mut a = Answer {
        stamp: Stamp::now(),
        task_id: task_id.to_string(),
        candidates: count(out.candidates),
        front_size: count(out.front.len()),
        solve_seconds: out.seconds,
        algorithm: out.algorithm.clone(),
        ..Answer::default()
    };
    match &out.selected {
        Some(sel) => {
            let mut ids = sel.robots.clone();
            ids.sort();
            a.status = Status::Assigned;
            a.reason = out.selection_note.clone();
            a.robot_count = count(ids.len());
            a.robot_ids = ids;
            a.time = sel.time;
            a.cost = sel.cost;
            a.subtasks = out
                .subtasks
                .iter()
                .map(|s| team(&s.name, &s.robots, s.covered))
                .collect();
        }
        None => {
            a.status = Status::Infeasible;
            a.reason = if out.selection_note.is_empty() {
                "no feasible coalition found".to_string()
            } else {
                out.selection_note.clone()
            };
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    fn req() -> Request {
        Request {
            task_id: "t1".into(),
            target: [1.0, 2.0, 0.0],
            subtasks: vec![Need {
                name: "search".into(),
                sensing: vec![1.0, 0.0, 2.0],
                actuating: vec![0.0, 1.0, 0.0],
            }],
            locational_constraints: vec![Constraint {
                sensor: 0,
                actuator: 1,
                relation: Constraint::SAME,
            }],
            max_robots: 5,
            max_time: 0.0,
            max_cost: 100.0,
            min_battery: -1.0,
            weight_time: 0.0,
            weight_cost: 0.0,
            weight_robots: 0.0,
            ..Request::default()
        }
    }

    fn field(r: &Request, dims: Option<(usize, usize)>) -> String {
        match to_task(r, dims, &Params::default()).unwrap_err() {
            Verdict::Rejected { field, .. } => field,
            other => panic!("expected a rejection, got {other:?}"),
        }
    }

    const D: Option<(usize, usize)> = Some((3, 3));

    #[test]
    fn conversion_and_defaults() {
        let t = to_task(&req(), D, &Params::default()).unwrap();
        assert_eq!(t.id, "t1");
        assert_eq!(t.target, [1.0, 2.0, 0.0]);
        assert_eq!(t.max_robots, 5);
        assert_eq!(t.max_time, f64::MAX);
        assert_eq!(t.max_cost, 100.0);
        assert_eq!(t.min_battery, 0.4, "negative: the parameter");
        assert_eq!(
            t.criteria_weights,
            CriteriaWeights::default(),
            "all 0: the parameters"
        );
        assert_eq!(t.locational_constraints[0].relation, Relation::Same);
        t.validate(3, 3).unwrap();
        let mut r = req();
        r.max_robots = 0;
        r.max_cost = 0.0;
        r.min_battery = 0.5;
        r.weight_cost = 2.0;
        r.locational_constraints[0].relation = Constraint::DIFFERENT;
        let t = to_task(&r, D, &Params::default()).unwrap();
        assert_eq!(t.max_robots, usize::MAX);
        assert_eq!(t.max_cost, f64::MAX);
        assert_eq!(t.min_battery, 0.5);
        assert_eq!(t.criteria_weights.cost, 2.0);
        assert_eq!(t.criteria_weights.time, 0.0);
        assert_eq!(t.locational_constraints[0].relation, Relation::Different);
    }

    #[test]
    fn rejections_name_the_field() {
        let mut r = req();
        r.task_id = " ".into();
        assert_eq!(field(&r, D), "task_id");
        let mut r = req();
        r.target[1] = f64::NAN;
        assert_eq!(field(&r, D), "target.y");
        let mut r = req();
        r.subtasks.clear();
        assert_eq!(field(&r, D), "subtasks");
        let mut r = req();
        r.subtasks[0].sensing = vec![0.0; 3];
        r.subtasks[0].actuating = vec![0.0; 3];
        assert_eq!(field(&r, D), "subtasks");
        let mut r = req();
        r.subtasks.push(r.subtasks[0].clone());
        r.subtasks[1].sensing = vec![1.0, 2.0];
        assert_eq!(field(&r, D), "subtasks[1].sensing");
        let mut r = req();
        r.subtasks[0].actuating.push(1.0);
        assert_eq!(field(&r, D), "subtasks[0].actuating");
        let mut r = req();
        r.subtasks[0].sensing[1] = -1.0;
        assert_eq!(field(&r, D), "subtasks[0].sensing");
        let mut r = req();
        r.subtasks[0].actuating[1] = f64::INFINITY;
        assert_eq!(field(&r, D), "subtasks[0].actuating");
        let mut r = req();
        r.locational_constraints[0].sensor = 3;
        assert_eq!(field(&r, D), "locational_constraints[0].sensor");
        let mut r = req();
        r.locational_constraints[0].actuator = 9;
        assert_eq!(field(&r, D), "locational_constraints[0].actuator");
        let mut r = req();
        r.locational_constraints[0].relation = 2;
        assert_eq!(field(&r, D), "locational_constraints[0].relation");
        let mut r = req();
        r.max_time = -1.0;
        assert_eq!(field(&r, D), "max_time");
        let mut r = req();
        r.max_cost = f64::NAN;
        assert_eq!(field(&r, D), "max_cost");
        let mut r = req();
        r.min_battery = 1.5;
        assert_eq!(field(&r, D), "min_battery");
        let mut r = req();
        r.min_battery = f32::NAN;
        assert_eq!(field(&r, D), "min_battery");
        for (name, set) in [
            (
                "weight_time",
                (|r: &mut Request| r.weight_time = -1.0) as fn(&mut Request),
            ),
            ("weight_cost", |r: &mut Request| r.weight_cost = f64::NAN),
            ("weight_robots", |r: &mut Request| {
                r.weight_robots = f64::INFINITY
            }),
        ] {
            let mut r = req();
            set(&mut r);
            assert_eq!(field(&r, D), name);
        }
        let v = to_task(
            &{
                let mut r = req();
                r.max_time = -2.0;
                r
            },
            D,
            &Params::default(),
        )
        .unwrap_err();
        assert!(v.reason().starts_with("max_time: "), "{}", v.reason());
    }

    #[test]
    fn no_fleet_is_infeasible_but_bad_fields_still_rejected() {
        assert!(matches!(
            to_task(&req(), None, &Params::default()),
            Err(Verdict::Infeasible(_))
        ));
        let mut r = req();
        r.task_id.clear();
        assert_eq!(field(&r, None), "task_id");
    }

    #[test]
    fn seeds_are_stable_and_differ() {
        assert_ne!(task_seed(1, "t1"), task_seed(1, "t2"));
        assert_ne!(task_seed(1, "t1"), task_seed(2, "t1"));
        // Pinned literals (FNV-1a of the id, mixed with the seed by SplitMix64's
        // finalizer, computed independently): the derivation must not change
        // silently between builds, or a re-run of a logged request would solve
        // with another seed.
        assert_eq!(task_seed(1, "t1"), 0x9621_ff33_a860_c441);
        assert_eq!(task_seed(1, "t2"), 0x464c_f224_4ae2_cfa0);
        assert_eq!(task_seed(2, "t1"), 0x61d8_74c0_169d_0ac6);
        assert_eq!(task_seed(0, ""), 0xf52a_15e9_a9b5_e89b);
        assert_eq!(task_seed(-1, "task-42"), 0x985a_170b_1ef3_6e25);
    }

    #[test]
    fn verdict_answers() {
        let a = verdict_answer(
            "t",
            &Verdict::Rejected {
                field: "max_cost".into(),
                message: "bad".into(),
            },
            0,
            "qmopso",
        );
        assert_eq!(a.status, Status::Rejected);
        assert_eq!(a.reason, "max_cost: bad");
        let a = verdict_answer("t", &Verdict::Infeasible("none".into()), 3, "nsga2");
        assert_eq!(a.status, Status::Infeasible);
        assert_eq!(a.candidates, 3);
    }
}
