//! Messages to the application layer's types and back, at the edge: the only
//! place that knows both. A message's header is dropped on the way in (two
//! requests that differ only in their header are the same request) and
//! stamped on the way out: an answer with the time it was made (published
//! again, it is the same message), everything else when the message is made.
use log::warn;

use crate::app::interface::{Constraint, Need};
use crate::app::roles::{Announce, Role};
use crate::app::{Answer, Counts, Event, EventKind, Request, RobotUpdate, Status, Team};
use crate::core::fleet::{Capabilities, RobotState, Transition};

use super::msgs::{
    CoalitionAssignment, FleetStatus, Header, Leader, RobotBattery, RobotCapabilities, RobotPose,
    RobotStateSnapshot, RobotStateTransition, SubTaskAssignment, TaskEvent, TaskRequest, Time,
};

/// A `TaskRequest` as a request.
pub fn request(m: TaskRequest) -> Request {
    Request {
        task_id: m.task_id,
        target: m.target.to_array(),
        subtasks: m
            .subtasks
            .into_iter()
            .map(|s| Need {
                name: s.name,
                sensing: s.sensing,
                actuating: s.actuating,
            })
            .collect(),
        locational_constraints: m
            .locational_constraints
            .iter()
            .map(|c| Constraint {
                sensor: c.sensor,
                actuator: c.actuator,
                relation: c.relation,
            })
            .collect(),
        max_robots: m.max_robots,
        max_time: m.max_time,
        max_cost: m.max_cost,
        min_battery: m.min_battery,
        weight_time: m.weight_time,
        weight_cost: m.weight_cost,
        weight_robots: m.weight_robots,
        coverage: m.coverage,
        priority: m.priority,
        deadline: m.deadline,
    }
}

/// A `TaskEvent` as an event; `None` (with a warning) for an unknown code.
pub fn event(m: TaskEvent) -> Option<Event> {
    let kind = match m.event {
        TaskEvent::COMPLETED => EventKind::Completed,
        TaskEvent::FAILED => EventKind::Failed,
        TaskEvent::CANCELLED => EventKind::Cancelled,
        other => {
            warn!(
                "task event for {:?} ignored: event {other} is not COMPLETED (0), FAILED (1) or CANCELLED (2)",
                m.task_id
            );
            return None;
        }
    };
    Some(Event {
        task_id: m.task_id,
        kind,
        robot_ids: m.robot_ids,
    })
}

/// A `RobotCapabilities` message as a robot update.
pub fn capabilities(m: RobotCapabilities) -> RobotUpdate {
    RobotUpdate::Capabilities(Capabilities {
        robot_id: m.robot_id,
        sensing: m.sensing,
        actuating: m.actuating,
        speed: m.speed,
        cost: m.deployment_cost,
    })
}

/// A `RobotBattery` message as a robot update.
pub fn battery(m: RobotBattery) -> RobotUpdate {
    RobotUpdate::Battery {
        robot_id: m.robot_id,
        percentage: f64::from(m.percentage),
    }
}

/// A `RobotPose` message as a robot update.
pub fn pose(m: RobotPose) -> RobotUpdate {
    RobotUpdate::Pose {
        robot_id: m.robot_id,
        position: m.position.to_array(),
    }
}

/// The status code of an answer.
pub fn status_code(s: Status) -> u8 {
    match s {
        Status::Assigned => CoalitionAssignment::ASSIGNED,
        Status::Infeasible => CoalitionAssignment::INFEASIBLE,
        Status::Rejected => CoalitionAssignment::REJECTED,
    }
}

/// An answer as a `CoalitionAssignment` of `term`, stamped when the answer
/// was made.
pub fn assignment(a: &Answer, term: u32) -> CoalitionAssignment {
    CoalitionAssignment {
        header: Header {
            stamp: Time::from(a.stamp),
            frame_id: String::new(),
        },
        task_id: a.task_id.clone(),
        status: status_code(a.status),
        reason: a.reason.clone(),
        robot_ids: a.robot_ids.clone(),
        subtasks: a.subtasks.iter().map(team).collect(),
        time: a.time,
        cost: a.cost,
        robot_count: a.robot_count,
        candidates: a.candidates,
        front_size: a.front_size,
        solve_seconds: a.solve_seconds,
        algorithm: a.algorithm.clone(),
        revision: a.revision,
        term,
    }
}

fn team(t: &Team) -> SubTaskAssignment {
    SubTaskAssignment {
        name: t.name.clone(),
        robot_ids: t.robot_ids.clone(),
        covered: t.covered,
    }
}

/// The state code of a robot state in `RobotStateTransition`.
pub fn state_code(s: RobotState) -> u8 {
    match s {
        RobotState::Idle => RobotStateTransition::IDLE,
        RobotState::Allocated => RobotStateTransition::ALLOCATED,
        RobotState::Busy => RobotStateTransition::BUSY,
        RobotState::Offline => RobotStateTransition::OFFLINE,
    }
}

/// A transition as a `RobotStateTransition` of `term`, stamped now.
pub fn transition(t: Transition, term: u32) -> RobotStateTransition {
    RobotStateTransition {
        header: Header::now(),
        robot_id: t.robot_id,
        from_state: state_code(t.from),
        to_state: state_code(t.to),
        task_id: t.task_id,
        reason: t.reason,
        term,
    }
}

/// An instance's announcement as a `Leader`, stamped now.
pub fn leader(a: &Announce) -> Leader {
    Leader {
        header: Header::now(),
        term: a.term,
        instance_rank: a.rank,
        role: match a.role {
            Role::Active => Leader::ROLE_ACTIVE,
            Role::Standby => Leader::ROLE_STANDBY,
            Role::Syncing => Leader::ROLE_SYNCING,
        },
        journal_seq: a.seq,
        node_name: a.name.clone(),
    }
}

/// A `Leader` as an announcement (`None`: an unknown role or no name).
pub fn announce(m: Leader) -> Option<Announce> {
    let role = match m.role {
        Leader::ROLE_ACTIVE => Role::Active,
        Leader::ROLE_STANDBY => Role::Standby,
        Leader::ROLE_SYNCING => Role::Syncing,
        _ => return None,
    };
    if m.node_name.is_empty() {
        return None;
    }
    Some(Announce {
        name: m.node_name,
        term: m.term,
        rank: m.instance_rank,
        role,
        seq: m.journal_seq,
    })
}

/// The counts as a `FleetStatus`, stamped now.
pub fn fleet_status(c: Counts) -> FleetStatus {
    FleetStatus {
        header: Header::now(),
        robots_known: c.robots_known,
        idle: c.idle,
        allocated: c.allocated,
        busy: c.busy,
        offline: c.offline,
        tasks_queued: c.tasks_queued,
        tasks_active: c.tasks_active,
    }
}

/// Every robot's state (`rows`, sorted by id) as snapshot `number`, in
/// chunks of at most `chunk` robots (at least one chunk), all stamped alike.
pub fn snapshot(
    rows: &[(String, RobotState, String)],
    number: u32,
    chunk: usize,
) -> Vec<RobotStateSnapshot> {
    let u = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    let parts: Vec<&[(String, RobotState, String)]> = if rows.is_empty() {
        vec![&[]]
    } else {
        rows.chunks(chunk.max(1)).collect()
    };
    let header = Header::now();
    parts
        .iter()
        .enumerate()
        .map(|(k, part)| RobotStateSnapshot {
            header: header.clone(),
            snapshot: number,
            chunk: u(k),
            chunks: u(parts.len()),
            robots: u(rows.len()),
            robot_ids: part.iter().map(|r| r.0.clone()).collect(),
            states: part.iter().map(|r| state_code(r.1)).collect(),
            task_ids: part.iter().map(|r| r.2.clone()).collect(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::{LocationalConstraint, Point, SubTask};

    #[test]
    fn requests_that_differ_only_in_their_header_are_the_same() {
        let m = TaskRequest {
            task_id: "t".into(),
            target: Point {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
            subtasks: vec![SubTask {
                name: "s".into(),
                sensing: vec![1.0],
                actuating: vec![0.5],
            }],
            locational_constraints: vec![LocationalConstraint {
                sensor: 0,
                actuator: 0,
                relation: LocationalConstraint::DIFFERENT,
            }],
            max_robots: 3,
            coverage: TaskRequest::COVERAGE_SUBTASKS,
            ..TaskRequest::default()
        };
        let mut later = m.clone();
        later.header.stamp.sec = 42;
        assert_eq!(request(m.clone()), request(later));
        let r = request(m);
        assert_eq!(r.target, [1.0, 2.0, 3.0]);
        assert_eq!(r.subtasks[0].actuating, vec![0.5]);
        assert_eq!(r.locational_constraints[0].relation, Constraint::DIFFERENT);
        assert_eq!((r.max_robots, r.coverage), (3, 2));
    }

    #[test]
    fn unknown_event_codes_are_dropped_and_known_ones_kept() {
        let e = |code| TaskEvent {
            task_id: "t".into(),
            event: code,
            robot_ids: vec!["r1".into()],
            ..TaskEvent::default()
        };
        assert_eq!(event(e(7)), None);
        let kinds: Vec<EventKind> = [0, 1, 2].map(|c| event(e(c)).unwrap().kind).to_vec();
        assert_eq!(
            kinds,
            [
                EventKind::Completed,
                EventKind::Failed,
                EventKind::Cancelled
            ]
        );
        assert_eq!(event(e(1)).unwrap().robot_ids, vec!["r1".to_string()]);
    }

    #[test]
    fn answers_and_states_keep_their_codes() {
        for (s, code) in [
            (Status::Assigned, CoalitionAssignment::ASSIGNED),
            (Status::Infeasible, CoalitionAssignment::INFEASIBLE),
            (Status::Rejected, CoalitionAssignment::REJECTED),
        ] {
            let a = Answer {
                status: s,
                stamp: crate::app::interface::Stamp { sec: 7, nanosec: 9 },
                ..Answer::default()
            };
            let m = assignment(&a, 3);
            assert_eq!(m.status, code);
            assert_eq!(m.term, 3);
            // published again (a repeat, a restart), it is the same message
            assert_eq!(m.header.stamp, Time { sec: 7, nanosec: 9 });
            assert_eq!(m, assignment(&a, 3));
        }
        let codes = [
            RobotState::Idle,
            RobotState::Allocated,
            RobotState::Busy,
            RobotState::Offline,
        ]
        .map(state_code);
        assert_eq!(codes, [0, 1, 2, 3]);
    }

    #[test]
    fn snapshots_chunk_every_robot_once() {
        let rows: Vec<(String, RobotState, String)> = (0..5)
            .map(|i| (format!("r{i}"), RobotState::Busy, "t".to_string()))
            .collect();
        let s = snapshot(&rows, 9, 2);
        assert_eq!(s.len(), 3);
        assert!(s
            .iter()
            .all(|c| c.snapshot == 9 && c.chunks == 3 && c.robots == 5));
        let ids: Vec<&String> = s.iter().flat_map(|c| &c.robot_ids).collect();
        assert_eq!(ids.len(), 5);
        assert_eq!(
            snapshot(&[], 1, 2).len(),
            1,
            "an empty fleet: one empty chunk"
        );
    }
}
