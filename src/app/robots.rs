//! What robots say of themselves: admission (at most [`MAX_ROBOTS`]), the
//! fleet's updates, and every robot's state for snapshots.
use crate::core::fleet::{Capabilities, Dropped, RobotState, Transition};

use super::{warn_sparingly, App, Output, MAX_ROBOTS};

/// One robot message.
#[derive(Debug, Clone, PartialEq)]
pub enum RobotUpdate {
    /// Its capabilities, speed and cost.
    Capabilities(Capabilities),
    /// Its charge in [0, 1].
    Battery {
        /// Robot id.
        robot_id: String,
        /// Charge.
        percentage: f64,
    },
    /// Its position (m).
    Pose {
        /// Robot id.
        robot_id: String,
        /// Position.
        position: [f64; 3],
    },
}

impl RobotUpdate {
    fn robot_id(&self) -> &str {
        match self {
            RobotUpdate::Capabilities(c) => &c.robot_id,
            RobotUpdate::Battery { robot_id, .. } | RobotUpdate::Pose { robot_id, .. } => robot_id,
        }
    }
}

impl App {
    /// A robot's message at time `now` (s, monotonic): the transition it
    /// caused, if any (a robot heard again after going offline comes back).
    pub fn robot(&mut self, u: RobotUpdate, now: f64) -> Option<Output> {
        let new = self.admits(u.robot_id())?;
        let r = match u {
            RobotUpdate::Capabilities(c) => self.fleet.update_capabilities(c, now),
            RobotUpdate::Battery {
                robot_id,
                percentage,
            } => self.fleet.update_battery(robot_id, percentage, now),
            RobotUpdate::Pose { robot_id, position } => {
                self.fleet.update_pose(robot_id, position, now)
            }
        };
        if let Some(id) = new {
            if self.fleet.len() > self.ids.len() {
                self.ids.push(id);
            }
        }
        transition(r)
    }

    /// `None` for a robot not known yet when the fleet is full
    /// ([`MAX_ROBOTS`]): its message is dropped. Otherwise `Some`, with the
    /// id when the robot is not known yet.
    fn admits(&mut self, robot_id: &str) -> Option<Option<String>> {
        if self.fleet.state(robot_id).is_some() {
            return Some(None);
        }
        if self.fleet.len() < MAX_ROBOTS {
            return Some(Some(robot_id.to_string()));
        }
        warn_sparingly(&mut self.robots_refused, 10_000, |n| {
            format!("robot {robot_id:?}: message dropped, the fleet already holds {MAX_ROBOTS} robots (new robots refused so far: {n} message(s))")
        });
        None
    }

    /// Every known robot's id, state and task (empty when none), sorted by id.
    pub fn snapshot(&self) -> Vec<(String, RobotState, String)> {
        let mut ids: Vec<&String> = self.ids.iter().collect();
        ids.sort();
        ids.into_iter()
            .map(|id| {
                let state = self.fleet.state(id).unwrap_or(RobotState::Idle);
                let task = self.fleet.task_of(id).unwrap_or("").to_string();
                (id.clone(), state, task)
            })
            .collect()
    }
}

fn transition(r: Result<Option<Transition>, Dropped>) -> Option<Output> {
    match r {
        Ok(t) => t.map(Output::Transition),
        Err(d) => {
            if d.first_for_robot {
                log::warn!("{d} (further drops from this robot are only counted)");
            }
            None
        }
    }
}
