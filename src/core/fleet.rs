//! Fleet state: what the node knows about every robot, and each robot's state
//! machine (docs/interface.md, "Behaviour").
//!
//! Nothing here knows about ROS: the adapter converts messages into the plain
//! update types below and publishes the [`Transition`]s every change returns.
//! Time is a monotonic clock in seconds passed in by the caller (`now`), so every
//! rule is testable without sleeping.
//!
//! # Rules
//!
//! - Per `robot_id` the fleet keeps the latest *valid* capabilities, battery and
//!   pose. Every update is O(1) (a `HashMap` lookup by id).
//! - The fleet's vector lengths `(r, d)` are fixed by the first valid
//!   capabilities message; later capabilities with other lengths are invalid.
//! - An invalid message (empty id, wrong vector length, NaN/inf, negative
//!   capability or cost, speed <= 0, battery outside [0, 1]) is dropped: it
//!   changes no stored value and refreshes no receive time, it is counted by
//!   [`DropReason`], and the robot is marked invalid for that kind of message
//!   until a valid message of the same kind arrives. An invalid robot is never a
//!   candidate. [`Dropped::first_for_robot`] is true only for the first dropped
//!   message of each robot, so the caller can warn once per robot.
//! - A robot's reported state is derived from two things: its membership
//!   (none, locked by a task while an optimization runs, busy in a task) and
//!   whether it is online. Offline wins: an offline robot is `OFFLINE` whatever
//!   its membership; when it is heard again it returns to `IDLE`, `ALLOCATED` or
//!   `BUSY` according to the membership it kept.
//! - Freshness is about battery and pose only: a robot is heard when a valid
//!   battery or pose message arrives. A robot silent on both for longer than
//!   `stale_after_s` goes `OFFLINE` at the next [`Fleet::check_stale`]; a robot
//!   known only from its capabilities counts as heard when it was first seen.
//!   Only a battery or pose message brings an offline robot back (a capabilities
//!   message alone says nothing about where the robot is now).
//! - A robot is in at most one task at a time (paper eq. 16): [`Fleet::lock`]
//!   takes only idle robots, [`Fleet::assign`] makes busy only robots locked by
//!   the same task, and [`Fleet::release`] frees only the task's own members.
use std::collections::{HashMap, HashSet};
use std::fmt;

use crate::core::model::Robot;

/// The state of a robot as published (`RobotStateTransition`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RobotState {
    /// Not in any task, available.
    Idle,
    /// Locked while an optimization that may use it runs.
    Allocated,
    /// Performing a task.
    Busy,
    /// Silent for longer than `stale_after_s`.
    Offline,
}

impl fmt::Display for RobotState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            RobotState::Idle => "IDLE",
            RobotState::Allocated => "ALLOCATED",
            RobotState::Busy => "BUSY",
            RobotState::Offline => "OFFLINE",
        })
    }
}

/// One change of a robot's state, to be published.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// The robot.
    pub robot_id: String,
    /// State before the change.
    pub from: RobotState,
    /// State after the change.
    pub to: RobotState,
    /// Task concerned (empty when none).
    pub task_id: String,
    /// Why the change happened.
    pub reason: String,
}

/// Why a robot message was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DropReason {
    /// `robot_id` is empty (or only white space).
    EmptyId,
    /// A capability vector's length differs from the fleet's (or both are empty
    /// in the first capabilities message).
    WrongLength,
    /// A number is NaN or infinite.
    NonFinite,
    /// A capability quantity or the deployment cost is negative.
    Negative,
    /// The speed is not > 0.
    NonPositiveSpeed,
    /// The battery percentage is outside [0, 1].
    BatteryOutOfRange,
}

impl DropReason {
    /// Every reason, in a fixed order (for counters and reports).
    pub const ALL: [DropReason; 6] = [
        DropReason::EmptyId,
        DropReason::WrongLength,
        DropReason::NonFinite,
        DropReason::Negative,
        DropReason::NonPositiveSpeed,
        DropReason::BatteryOutOfRange,
    ];

    /// A short snake_case label.
    pub fn label(self) -> &'static str {
        match self {
            DropReason::EmptyId => "empty_id",
            DropReason::WrongLength => "wrong_length",
            DropReason::NonFinite => "non_finite",
            DropReason::Negative => "negative",
            DropReason::NonPositiveSpeed => "non_positive_speed",
            DropReason::BatteryOutOfRange => "battery_out_of_range",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for DropReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

/// A dropped message: why, in words, and whether it is the robot's first.
#[derive(Debug, Clone, PartialEq)]
pub struct Dropped {
    /// The robot (empty for [`DropReason::EmptyId`]).
    pub robot_id: String,
    /// The rule that was broken.
    pub reason: DropReason,
    /// What exactly is wrong (field and value).
    pub detail: String,
    /// True for the first dropped message of this robot (the caller warns once
    /// per robot; for empty ids, once in all).
    pub first_for_robot: bool,
}

impl fmt::Display for Dropped {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "robot {:?}: message dropped ({}): {}",
            self.robot_id, self.reason, self.detail
        )
    }
}

/// A capabilities message, as the domain sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Capabilities {
    /// Robot id.
    pub robot_id: String,
    /// Sensing quantities (length r).
    pub sensing: Vec<f64>,
    /// Actuating quantities (length d).
    pub actuating: Vec<f64>,
    /// Speed in m/s (> 0).
    pub speed: f64,
    /// Deployment cost (>= 0).
    pub cost: f64,
}

/// The counts published in `FleetStatus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FleetCounts {
    /// Robots with at least one message received.
    pub robots_known: usize,
    /// Robots per reported state.
    pub idle: usize,
    /// Locked by a running optimization.
    pub allocated: usize,
    /// Performing a task.
    pub busy: usize,
    /// Silent for too long.
    pub offline: usize,
    /// Tasks with at least one member (busy or offline).
    pub tasks_active: usize,
}

/// What a robot belongs to.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Membership {
    None,
    Locked(String),
    Busy(String),
}

#[derive(Debug, Clone)]
struct Entry {
    caps: Option<(Vec<f64>, Vec<f64>, f64, f64)>,
    battery: Option<f64>,
    position: Option<[f64; 3]>,
    /// Last time a valid battery or pose message arrived (or first seen).
    last_heard: f64,
    online: bool,
    membership: Membership,
    invalid_caps: bool,
    invalid_battery: bool,
    invalid_pose: bool,
    warned: bool,
}

impl Entry {
    fn new(now: f64) -> Entry {
        Entry {
            caps: None,
            battery: None,
            position: None,
            last_heard: now,
            online: true,
            membership: Membership::None,
            invalid_caps: false,
            invalid_battery: false,
            invalid_pose: false,
            warned: false,
        }
    }

    fn state(&self) -> RobotState {
        if !self.online {
            return RobotState::Offline;
        }
        match self.membership {
            Membership::None => RobotState::Idle,
            Membership::Locked(_) => RobotState::Allocated,
            Membership::Busy(_) => RobotState::Busy,
        }
    }

    fn task(&self) -> &str {
        match &self.membership {
            Membership::None => "",
            Membership::Locked(t) | Membership::Busy(t) => t,
        }
    }

    fn valid(&self) -> bool {
        !(self.invalid_caps || self.invalid_battery || self.invalid_pose)
    }
}

/// Which kind of message an update carries.
#[derive(Clone, Copy)]
enum Kind {
    Caps,
    Battery,
    Pose,
}

/// The fleet: every robot heard of, its latest data and its state.
///
/// Robots live in a slab (`Vec`, never shrinking: a robot once heard of stays
/// known) indexed by a `HashMap` from id to slot, so an update is one hash
/// lookup; the slots in id order are cached and re-sorted only after new
/// robots arrived, so building the candidates needs no sort.
#[derive(Debug, Clone)]
pub struct Fleet {
    slots: Vec<(String, Entry)>,
    index: HashMap<String, usize>,
    /// Slot numbers sorted by id (valid when `sorted_len == slots.len()`).
    sorted: Vec<usize>,
    sorted_len: usize,
    /// Busy members (online or not) per task.
    tasks: HashMap<String, HashSet<String>>,
    dims: Option<(usize, usize)>,
    stale_after: f64,
    dropped: [u64; DropReason::ALL.len()],
    empty_id_warned: bool,
}

impl Fleet {
    /// An empty fleet whose robots go offline after `stale_after_s` seconds of
    /// silence on battery and pose.
    pub fn new(stale_after_s: f64) -> Fleet {
        Fleet {
            slots: Vec::new(),
            index: HashMap::new(),
            sorted: Vec::new(),
            sorted_len: 0,
            tasks: HashMap::new(),
            dims: None,
            stale_after: stale_after_s,
            dropped: [0; DropReason::ALL.len()],
            empty_id_warned: false,
        }
    }

    /// Changes the staleness limit (takes effect at the next check).
    pub fn set_stale_after(&mut self, stale_after_s: f64) {
        self.stale_after = stale_after_s;
    }

    /// The staleness limit in seconds.
    pub fn stale_after(&self) -> f64 {
        self.stale_after
    }

    /// The fleet's vector lengths `(r, d)`, once a valid capabilities message
    /// fixed them.
    pub fn dims(&self) -> Option<(usize, usize)> {
        self.dims
    }

    /// Number of robots heard of.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// True when no robot was heard of.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    fn get(&self, robot_id: &str) -> Option<&Entry> {
        self.index.get(robot_id).map(|&i| &self.slots[i].1)
    }

    fn get_mut(&mut self, robot_id: &str) -> Option<&mut Entry> {
        match self.index.get(robot_id) {
            Some(&i) => self.slots.get_mut(i).map(|(_, e)| e),
            None => None,
        }
    }

    /// Slot numbers in id order (re-sorted only after new robots arrived).
    fn sorted_slots(&mut self) -> &[usize] {
        if self.sorted_len != self.slots.len() {
            self.sorted = (0..self.slots.len()).collect();
            let slots = &self.slots;
            self.sorted
                .sort_unstable_by(|&a, &b| slots[a].0.cmp(&slots[b].0));
            self.sorted_len = self.slots.len();
        }
        &self.sorted
    }

    /// The reported state of a robot.
    pub fn state(&self, robot_id: &str) -> Option<RobotState> {
        self.get(robot_id).map(Entry::state)
    }

    /// The task a robot is locked by or busy in (empty: none).
    pub fn task_of(&self, robot_id: &str) -> Option<&str> {
        self.get(robot_id).map(Entry::task)
    }

    /// Dropped messages per reason, in [`DropReason::ALL`] order.
    pub fn dropped(&self) -> Vec<(DropReason, u64)> {
        DropReason::ALL
            .iter()
            .map(|&r| (r, self.dropped[r.index()]))
            .collect()
    }

    /// Total dropped messages.
    pub fn dropped_total(&self) -> u64 {
        self.dropped.iter().sum()
    }

    /// Stores a capabilities message received at `now`.
    pub fn update_capabilities(
        &mut self,
        caps: Capabilities,
        now: f64,
    ) -> Result<Option<Transition>, Dropped> {
        let check = self.check_capabilities(&caps);
        let Capabilities {
            robot_id,
            sensing,
            actuating,
            speed,
            cost,
        } = caps;
        match check {
            Err((reason, detail)) => {
                Err(self.drop_message(robot_id, Kind::Caps, reason, detail, now))
            }
            Ok(()) => {
                if self.dims.is_none() {
                    self.dims = Some((sensing.len(), actuating.len()));
                }
                let (entry, _) = self.entry(robot_id, now);
                entry.caps = Some((sensing, actuating, speed, cost));
                entry.invalid_caps = false;
                Ok(None)
            }
        }
    }

    /// Stores a battery message (charge in [0, 1]) received at `now`.
    pub fn update_battery(
        &mut self,
        robot_id: String,
        percentage: f64,
        now: f64,
    ) -> Result<Option<Transition>, Dropped> {
        let check = if robot_id.trim().is_empty() {
            Err((DropReason::EmptyId, "robot_id is empty".to_string()))
        } else if !percentage.is_finite() {
            Err((DropReason::NonFinite, format!("percentage is {percentage}")))
        } else if !(0.0..=1.0).contains(&percentage) {
            Err((
                DropReason::BatteryOutOfRange,
                format!("percentage {percentage} is outside [0, 1]"),
            ))
        } else {
            Ok(())
        };
        if let Err((reason, detail)) = check {
            return Err(self.drop_message(robot_id, Kind::Battery, reason, detail, now));
        }
        let (entry, id) = self.entry(robot_id, now);
        entry.battery = Some(percentage);
        entry.invalid_battery = false;
        Ok(Self::heard(entry, id, now))
    }

    /// Stores a pose message (position in metres) received at `now`.
    pub fn update_pose(
        &mut self,
        robot_id: String,
        position: [f64; 3],
        now: f64,
    ) -> Result<Option<Transition>, Dropped> {
        let check = if robot_id.trim().is_empty() {
            Err((DropReason::EmptyId, "robot_id is empty".to_string()))
        } else if let Some(x) = position.iter().find(|x| !x.is_finite()) {
            Err((DropReason::NonFinite, format!("position has {x}")))
        } else {
            Ok(())
        };
        if let Err((reason, detail)) = check {
            return Err(self.drop_message(robot_id, Kind::Pose, reason, detail, now));
        }
        let (entry, id) = self.entry(robot_id, now);
        entry.position = Some(position);
        entry.invalid_pose = false;
        Ok(Self::heard(entry, id, now))
    }

    /// Marks robots silent on battery and pose for longer than the staleness
    /// limit as offline.
    pub fn check_stale(&mut self, now: f64) -> Vec<Transition> {
        let limit = self.stale_after;
        let mut out = Vec::new();
        for (id, e) in self.slots.iter_mut() {
            if e.online && now - e.last_heard > limit {
                let from = e.state();
                e.online = false;
                out.push(Transition {
                    robot_id: id.clone(),
                    from,
                    to: RobotState::Offline,
                    task_id: e.task().to_string(),
                    reason: format!(
                        "no battery or pose message for {:.1} s (stale_after_s {limit})",
                        now - e.last_heard
                    ),
                });
            }
        }
        out.sort_by(|a, b| a.robot_id.cmp(&b.robot_id));
        out
    }

    /// The candidates at `now`: idle, online, valid robots whose capabilities,
    /// battery and pose are known, heard within the staleness limit, with
    /// `battery >= min_battery`. Sorted by id, so a run does not depend on
    /// arrival order.
    pub fn candidates(&mut self, min_battery: f64, now: f64) -> Vec<Robot> {
        let stale_after = self.stale_after;
        self.sorted_slots();
        let slots = &self.slots;
        self.sorted
            .iter()
            .filter_map(|&i| {
                let (id, e) = &slots[i];
                if !(e.online && e.membership == Membership::None && e.valid()) {
                    return None;
                }
                if now - e.last_heard > stale_after {
                    return None;
                }
                let (s, a, speed, cost) = e.caps.as_ref()?;
                let battery = e.battery?;
                let position = e.position?;
                if battery < min_battery {
                    return None;
                }
                Some(Robot {
                    id: id.clone(),
                    sensing: s.clone(),
                    actuating: a.clone(),
                    battery,
                    speed: *speed,
                    cost: *cost,
                    position,
                })
            })
            .collect()
    }

    /// Locks the idle, online robots among `ids` for `task` (state `ALLOCATED`).
    /// Others are skipped; the transitions say which were locked.
    pub fn lock(&mut self, ids: &[String], task: &str) -> Vec<Transition> {
        let mut out = Vec::with_capacity(ids.len());
        for id in ids {
            if let Some(e) = self.get_mut(id.as_str()) {
                if e.online && e.membership == Membership::None {
                    e.membership = Membership::Locked(task.to_string());
                    out.push(Transition {
                        robot_id: id.clone(),
                        from: RobotState::Idle,
                        to: RobotState::Allocated,
                        task_id: task.to_string(),
                        reason: format!("candidate for task {task}: locked while optimizing"),
                    });
                }
            }
        }
        out
    }

    /// Ends the optimization of `task`: the robots locked by it that are in
    /// `members` become busy in it, every other robot it locked is released.
    /// Member transitions come first, then releases, each sorted by id.
    pub fn assign(&mut self, task: &str, members: &[String]) -> Vec<Transition> {
        let wanted: HashSet<&str> = members.iter().map(String::as_str).collect();
        let mut busy = Vec::new();
        let mut released = Vec::new();
        let mut task_members = Vec::new();
        for (id, e) in self.slots.iter_mut() {
            let locked_here = matches!(&e.membership, Membership::Locked(t) if t == task);
            if !locked_here {
                continue;
            }
            let from = e.state();
            if wanted.contains(id.as_str()) {
                e.membership = Membership::Busy(task.to_string());
                task_members.push(id.clone());
                if e.state() != from {
                    busy.push(Transition {
                        robot_id: id.clone(),
                        from,
                        to: e.state(),
                        task_id: task.to_string(),
                        reason: format!("member of the coalition for task {task}"),
                    });
                }
            } else {
                e.membership = Membership::None;
                if e.state() != from {
                    released.push(Transition {
                        robot_id: id.clone(),
                        from,
                        to: e.state(),
                        task_id: task.to_string(),
                        reason: format!("not selected for task {task}"),
                    });
                }
            }
        }
        if !task_members.is_empty() {
            self.tasks
                .entry(task.to_string())
                .or_default()
                .extend(task_members);
        }
        busy.sort_by(|a, b| a.robot_id.cmp(&b.robot_id));
        released.sort_by(|a, b| a.robot_id.cmp(&b.robot_id));
        busy.extend(released);
        busy
    }

    /// Releases every robot locked by `task` (the optimization was abandoned).
    pub fn unlock(&mut self, task: &str) -> Vec<Transition> {
        self.assign(task, &[])
    }

    /// Releases members of `task` back to idle: those in `ids`, or all of them
    /// when `ids` is `None`. Ids that are not members of the task are ignored.
    /// `why` goes into the transitions' reason.
    pub fn release(&mut self, task: &str, ids: Option<&[String]>, why: &str) -> Vec<Transition> {
        let Some(members) = self.tasks.get_mut(task) else {
            return Vec::new();
        };
        let chosen: Vec<String> = match ids {
            None => members.drain().collect(),
            Some(ids) => ids
                .iter()
                .filter(|id| members.remove(id.as_str()))
                .cloned()
                .collect(),
        };
        if members.is_empty() {
            self.tasks.remove(task);
        }
        let mut out = Vec::new();
        for id in chosen {
            if let Some(e) = self.get_mut(id.as_str()) {
                let from = e.state();
                e.membership = Membership::None;
                let to = e.state();
                if to != from {
                    out.push(Transition {
                        robot_id: id,
                        from,
                        to,
                        task_id: task.to_string(),
                        reason: why.to_string(),
                    });
                }
            }
        }
        out.sort_by(|a, b| a.robot_id.cmp(&b.robot_id));
        out
    }

    /// Every robot whose position is known, in the order first heard of:
    /// id, position, reported state and task (`""`: none). For pictures of
    /// the fleet (the node's RViz markers).
    pub fn positions(&self) -> impl Iterator<Item = (&str, [f64; 3], RobotState, &str)> + '_ {
        self.slots
            .iter()
            .filter_map(|(id, e)| e.position.map(|p| (id.as_str(), p, e.state(), e.task())))
    }

    /// The robot `robot_id` as the optimizer sees it, whatever its state, when
    /// its capabilities, battery and pose are all known (used to evaluate the
    /// members that remain in a coalition under repair).
    pub fn robot(&self, robot_id: &str) -> Option<Robot> {
        let e = self.get(robot_id)?;
        let (s, a, speed, cost) = e.caps.as_ref()?;
        Some(Robot {
            id: robot_id.to_string(),
            sensing: s.clone(),
            actuating: a.clone(),
            battery: e.battery?,
            speed: *speed,
            cost: *cost,
            position: e.position?,
        })
    }

    /// True when `robot_id` is known and online (heard within the staleness
    /// limit at the last check).
    pub fn is_online(&self, robot_id: &str) -> bool {
        self.get(robot_id).is_some_and(|e| e.online)
    }

    /// Makes `robot_id` a busy member of `task` again after a restart (from
    /// the node's journal), without a transition. A robot not heard of yet is
    /// created as first seen at `now`: it shows as `BUSY` and, like any robot,
    /// goes `OFFLINE` if no battery or pose message arrives within the
    /// staleness limit. Refused (false) when the robot already belongs to
    /// another task, so that a damaged journal can never put a robot in two
    /// coalitions.
    pub fn restore_member(&mut self, task: &str, robot_id: &str, now: f64) -> bool {
        if robot_id.trim().is_empty() {
            return false;
        }
        let (entry, _) = self.entry(robot_id.to_string(), now);
        match &entry.membership {
            Membership::None => {}
            Membership::Busy(t) | Membership::Locked(t) if t == task => {}
            _ => return false,
        }
        entry.membership = Membership::Busy(task.to_string());
        self.tasks
            .entry(task.to_string())
            .or_default()
            .insert(robot_id.to_string());
        true
    }

    /// Members (busy or offline) of `task`, sorted.
    pub fn members(&self, task: &str) -> Vec<String> {
        let mut v: Vec<String> = self
            .tasks
            .get(task)
            .map(|m| m.iter().cloned().collect())
            .unwrap_or_default();
        v.sort();
        v
    }

    /// Every task with members, sorted, each with its members sorted.
    pub fn memberships(&self) -> Vec<(String, Vec<String>)> {
        let mut v: Vec<(String, Vec<String>)> = self
            .tasks
            .keys()
            .map(|t| (t.clone(), self.members(t)))
            .collect();
        v.sort();
        v
    }

    /// True when `task` has members.
    pub fn is_active(&self, task: &str) -> bool {
        self.tasks.contains_key(task)
    }

    /// The counts for `FleetStatus` (O(robots)).
    pub fn counts(&self) -> FleetCounts {
        let mut c = FleetCounts {
            robots_known: self.slots.len(),
            tasks_active: self.tasks.len(),
            ..FleetCounts::default()
        };
        for (_, e) in &self.slots {
            match e.state() {
                RobotState::Idle => c.idle += 1,
                RobotState::Allocated => c.allocated += 1,
                RobotState::Busy => c.busy += 1,
                RobotState::Offline => c.offline += 1,
            }
        }
        c
    }

    // ---------------------------------------------------------------- helpers

    fn check_capabilities(&self, c: &Capabilities) -> Result<(), (DropReason, String)> {
        if c.robot_id.trim().is_empty() {
            return Err((DropReason::EmptyId, "robot_id is empty".into()));
        }
        self.check_lengths(c)?;
        for (name, v) in [("sensing", &c.sensing), ("actuating", &c.actuating)] {
            for (i, &x) in v.iter().enumerate() {
                if !x.is_finite() {
                    return Err((DropReason::NonFinite, format!("{name}[{i}] is {x}")));
                }
                if x < 0.0 {
                    return Err((DropReason::Negative, format!("{name}[{i}] is {x} (< 0)")));
                }
            }
        }
        if !c.speed.is_finite() {
            return Err((DropReason::NonFinite, format!("speed is {}", c.speed)));
        }
        if c.speed <= 0.0 {
            return Err((
                DropReason::NonPositiveSpeed,
                format!("speed is {} (must be > 0)", c.speed),
            ));
        }
        if !c.cost.is_finite() {
            return Err((
                DropReason::NonFinite,
                format!("deployment_cost is {}", c.cost),
            ));
        }
        if c.cost < 0.0 {
            return Err((
                DropReason::Negative,
                format!("deployment_cost is {} (< 0)", c.cost),
            ));
        }
        Ok(())
    }

    /// The capability vectors have the fleet's lengths (the first robot's set
    /// them), or are not both empty for the first.
    fn check_lengths(&self, c: &Capabilities) -> Result<(), (DropReason, String)> {
        match self.dims {
            Some((r, d)) => {
                if c.sensing.len() != r {
                    return Err((
                        DropReason::WrongLength,
                        format!("sensing has length {}, the fleet's is {r}", c.sensing.len()),
                    ));
                }
                if c.actuating.len() != d {
                    return Err((
                        DropReason::WrongLength,
                        format!(
                            "actuating has length {}, the fleet's is {d}",
                            c.actuating.len()
                        ),
                    ));
                }
            }
            None => {
                if c.sensing.is_empty() && c.actuating.is_empty() {
                    return Err((
                        DropReason::WrongLength,
                        "sensing and actuating are both empty".into(),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Counts a dropped message and marks the robot invalid for its kind.
    fn drop_message(
        &mut self,
        robot_id: String,
        kind: Kind,
        reason: DropReason,
        detail: String,
        now: f64,
    ) -> Dropped {
        self.dropped[reason.index()] += 1;
        if reason == DropReason::EmptyId {
            let first = !self.empty_id_warned;
            self.empty_id_warned = true;
            return Dropped {
                robot_id,
                reason,
                detail,
                first_for_robot: first,
            };
        }
        let id = robot_id.clone();
        let (entry, _) = self.entry(robot_id, now);
        match kind {
            Kind::Caps => entry.invalid_caps = true,
            Kind::Battery => entry.invalid_battery = true,
            Kind::Pose => entry.invalid_pose = true,
        }
        let first = !entry.warned;
        entry.warned = true;
        Dropped {
            robot_id: id,
            reason,
            detail,
            first_for_robot: first,
        }
    }

    /// The entry of `robot_id`, created (first seen at `now`) if new, and a copy
    /// of the id when the robot is offline (the only case where a transition
    /// needs it), so the common path allocates nothing.
    fn entry(&mut self, robot_id: String, now: f64) -> (&mut Entry, Option<String>) {
        let i = match self.index.get(robot_id.as_str()) {
            Some(&i) => i,
            None => {
                let i = self.slots.len();
                self.slots.push((robot_id.clone(), Entry::new(now)));
                self.index.insert(robot_id, i);
                i
            }
        };
        let (id, e) = &mut self.slots[i];
        let offline_id = if e.online { None } else { Some(id.clone()) };
        (e, offline_id)
    }

    /// Records a valid battery/pose message: refreshes freshness, and brings an
    /// offline robot back (`offline_id` is its id when it was offline).
    fn heard(entry: &mut Entry, offline_id: Option<String>, now: f64) -> Option<Transition> {
        entry.last_heard = now;
        let robot_id = offline_id?;
        entry.online = true;
        Some(Transition {
            robot_id,
            from: RobotState::Offline,
            to: entry.state(),
            task_id: entry.task().to_string(),
            reason: "heard again".to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn caps(id: &str) -> Capabilities {
        Capabilities {
            robot_id: id.into(),
            sensing: vec![1.0, 0.0, 2.0],
            actuating: vec![0.0, 1.0, 1.0],
            speed: 1.5,
            cost: 3.0,
        }
    }

    /// A fleet with `n` fully known robots `r0..`, battery 0.9, heard at t = 0.
    fn fleet(n: usize) -> Fleet {
        let mut f = Fleet::new(5.0);
        for i in 0..n {
            let id = format!("r{i}");
            f.update_capabilities(caps(&id), 0.0).unwrap();
            f.update_battery(id.clone(), 0.9, 0.0).unwrap();
            f.update_pose(id, [i as f64, 0.0, 0.0], 0.0).unwrap();
        }
        f
    }

    fn ids(v: &[Robot]) -> Vec<String> {
        v.iter().map(|r| r.id.clone()).collect()
    }

    #[test]
    fn candidate_needs_all_three_kinds() {
        let mut f = Fleet::new(5.0);
        f.update_capabilities(caps("a"), 0.0).unwrap();
        assert!(f.candidates(0.0, 0.0).is_empty());
        f.update_battery("a".into(), 0.5, 0.0).unwrap();
        assert!(f.candidates(0.0, 0.0).is_empty());
        f.update_pose("a".into(), [1.0, 2.0, 3.0], 0.0).unwrap();
        let c = f.candidates(0.0, 0.0);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].position, [1.0, 2.0, 3.0]);
        assert_eq!(c[0].battery, 0.5);
        assert_eq!(c[0].speed, 1.5);
        assert_eq!(c[0].cost, 3.0);
        // a pose-only robot is known but never a candidate
        f.update_pose("b".into(), [0.0; 3], 0.0).unwrap();
        assert_eq!(f.counts().robots_known, 2);
        assert_eq!(f.candidates(0.0, 0.0).len(), 1);
    }

    #[test]
    fn candidates_filter_battery_and_are_sorted() {
        let mut f = fleet(12);
        f.update_battery("r3".into(), 0.39, 0.0).unwrap();
        f.update_battery("r4".into(), 0.4, 0.0).unwrap();
        let c = ids(&f.candidates(0.4, 0.0));
        assert_eq!(c.len(), 11);
        assert!(!c.contains(&"r3".to_string()));
        assert!(c.contains(&"r4".to_string()));
        let mut sorted = c.clone();
        sorted.sort();
        assert_eq!(c, sorted);
    }

    #[test]
    fn dims_fixed_by_first_valid_capabilities() {
        let mut f = Fleet::new(5.0);
        assert_eq!(f.dims(), None);
        let mut empty = caps("e");
        empty.sensing.clear();
        empty.actuating.clear();
        assert_eq!(
            f.update_capabilities(empty, 0.0).unwrap_err().reason,
            DropReason::WrongLength
        );
        assert_eq!(f.dims(), None);
        f.update_capabilities(caps("a"), 0.0).unwrap();
        assert_eq!(f.dims(), Some((3, 3)));
        let mut bad = caps("b");
        bad.sensing.push(1.0);
        let d = f.update_capabilities(bad, 0.0).unwrap_err();
        assert_eq!(d.reason, DropReason::WrongLength);
        assert!(d.detail.contains("sensing"), "{d}");
        let mut bad = caps("c");
        bad.actuating.pop();
        assert_eq!(
            f.update_capabilities(bad, 0.0).unwrap_err().reason,
            DropReason::WrongLength
        );
        assert_eq!(f.dims(), Some((3, 3)));
    }

    #[test]
    fn invalid_messages_are_dropped_counted_and_warned_once() {
        let mut f = fleet(1);
        let mut c = caps("r0");
        c.speed = 0.0;
        let d = f.update_capabilities(c, 1.0).unwrap_err();
        assert_eq!(d.reason, DropReason::NonPositiveSpeed);
        assert!(d.first_for_robot);
        let mut c = caps("r0");
        c.speed = -1.0;
        assert_eq!(
            f.update_capabilities(c, 1.0).unwrap_err().reason,
            DropReason::NonPositiveSpeed
        );
        let mut c = caps("r0");
        c.cost = -0.5;
        let d = f.update_capabilities(c, 1.0).unwrap_err();
        assert_eq!(d.reason, DropReason::Negative);
        assert!(!d.first_for_robot, "warn once per robot");
        let mut c = caps("r0");
        c.sensing[1] = f64::NAN;
        assert_eq!(
            f.update_capabilities(c, 1.0).unwrap_err().reason,
            DropReason::NonFinite
        );
        let mut c = caps("r0");
        c.actuating[0] = -1.0;
        assert_eq!(
            f.update_capabilities(c, 1.0).unwrap_err().reason,
            DropReason::Negative
        );
        let mut c = caps("r0");
        c.cost = f64::INFINITY;
        assert_eq!(
            f.update_capabilities(c, 1.0).unwrap_err().reason,
            DropReason::NonFinite
        );
        assert_eq!(
            f.update_battery("r0".into(), 1.5, 1.0).unwrap_err().reason,
            DropReason::BatteryOutOfRange
        );
        assert_eq!(
            f.update_battery("r0".into(), -0.1, 1.0).unwrap_err().reason,
            DropReason::BatteryOutOfRange
        );
        assert_eq!(
            f.update_battery("r0".into(), f64::NAN, 1.0)
                .unwrap_err()
                .reason,
            DropReason::NonFinite
        );
        assert_eq!(
            f.update_pose("r0".into(), [0.0, f64::INFINITY, 0.0], 1.0)
                .unwrap_err()
                .reason,
            DropReason::NonFinite
        );
        let e = f.update_pose(" ".into(), [0.0; 3], 1.0).unwrap_err();
        assert_eq!(e.reason, DropReason::EmptyId);
        assert!(e.first_for_robot);
        assert!(
            !f.update_battery(String::new(), 0.5, 1.0)
                .unwrap_err()
                .first_for_robot
        );
        let counts: HashMap<DropReason, u64> = f.dropped().into_iter().collect();
        assert_eq!(counts[&DropReason::NonPositiveSpeed], 2);
        assert_eq!(counts[&DropReason::Negative], 2);
        assert_eq!(counts[&DropReason::NonFinite], 4);
        assert_eq!(counts[&DropReason::BatteryOutOfRange], 2);
        assert_eq!(counts[&DropReason::EmptyId], 2);
        assert_eq!(counts[&DropReason::WrongLength], 0);
        assert_eq!(f.dropped_total(), 12);
        // empty ids create no robot
        assert_eq!(f.len(), 1);
        // another robot gets its own first warning
        let mut c = caps("z");
        c.speed = 0.0;
        assert!(f.update_capabilities(c, 1.0).unwrap_err().first_for_robot);
    }

    #[test]
    fn invalid_robot_is_never_a_candidate_until_fixed() {
        let mut f = fleet(2);
        let mut c = caps("r0");
        c.speed = -3.0;
        f.update_capabilities(c, 0.0).unwrap_err();
        assert_eq!(ids(&f.candidates(0.0, 0.0)), vec!["r1"]);
        f.update_capabilities(caps("r0"), 0.0).unwrap();
        assert_eq!(ids(&f.candidates(0.0, 0.0)), vec!["r0", "r1"]);
        f.update_battery("r1".into(), 2.0, 0.0).unwrap_err();
        assert_eq!(ids(&f.candidates(0.0, 0.0)), vec!["r0"]);
        f.update_battery("r1".into(), 0.8, 0.0).unwrap();
        f.update_pose("r1".into(), [f64::NAN, 0.0, 0.0], 0.0)
            .unwrap_err();
        assert_eq!(ids(&f.candidates(0.0, 0.0)), vec!["r0"]);
        f.update_pose("r1".into(), [0.0; 3], 0.0).unwrap();
        assert_eq!(ids(&f.candidates(0.0, 0.0)), vec!["r0", "r1"]);
        // a robot whose only message was invalid is known, but no candidate
        let mut c = caps("x");
        c.cost = -1.0;
        f.update_capabilities(c, 0.0).unwrap_err();
        f.update_battery("x".into(), 0.9, 0.0).unwrap();
        f.update_pose("x".into(), [0.0; 3], 0.0).unwrap();
        assert_eq!(f.counts().robots_known, 3);
        assert_eq!(ids(&f.candidates(0.0, 0.0)), vec!["r0", "r1"]);
    }

    #[test]
    fn invalid_message_keeps_old_values_and_does_not_refresh() {
        let mut f = fleet(1);
        f.update_battery("r0".into(), 7.0, 4.0).unwrap_err();
        f.update_pose("r0".into(), [f64::NAN; 3], 4.0).unwrap_err();
        // silent since t = 0: invalid messages do not count as heard
        let t = f.check_stale(5.5);
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].to, RobotState::Offline);
    }

    #[test]
    fn staleness_goes_offline_and_back_to_idle() {
        let mut f = fleet(2);
        assert!(f.check_stale(5.0).is_empty(), "exactly the limit is fresh");
        f.update_battery("r1".into(), 0.9, 3.0).unwrap();
        let t = f.check_stale(5.5);
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].robot_id, "r0");
        assert_eq!(
            (t[0].from, t[0].to),
            (RobotState::Idle, RobotState::Offline)
        );
        assert!(f.check_stale(5.6).is_empty(), "only one transition");
        assert_eq!(f.state("r0"), Some(RobotState::Offline));
        assert_eq!(ids(&f.candidates(0.0, 5.6)), vec!["r1"]);
        assert_eq!(f.counts().offline, 1);
        // capabilities alone do not bring it back
        assert_eq!(f.update_capabilities(caps("r0"), 6.0).unwrap(), None);
        assert_eq!(f.state("r0"), Some(RobotState::Offline));
        let back = f.update_pose("r0".into(), [0.0; 3], 6.0).unwrap().unwrap();
        assert_eq!(
            (back.from, back.to),
            (RobotState::Offline, RobotState::Idle)
        );
        assert_eq!(f.state("r0"), Some(RobotState::Idle));
        assert_eq!(f.update_pose("r0".into(), [0.0; 3], 6.1).unwrap(), None);
        // the limit can change at run time
        f.set_stale_after(100.0);
        assert!(f.check_stale(50.0).is_empty());
        assert_eq!(f.stale_after(), 100.0);
    }

    #[test]
    fn stale_robot_is_no_candidate_even_before_the_check() {
        let mut f = fleet(1);
        assert_eq!(f.candidates(0.0, 4.9).len(), 1);
        assert!(f.candidates(0.0, 5.1).is_empty());
    }

    #[test]
    fn capabilities_only_robot_goes_offline() {
        let mut f = Fleet::new(5.0);
        f.update_capabilities(caps("a"), 1.0).unwrap();
        assert!(f.check_stale(6.0).is_empty());
        assert_eq!(f.check_stale(6.5).len(), 1);
        let back = f.update_battery("a".into(), 0.5, 7.0).unwrap().unwrap();
        assert_eq!(back.to, RobotState::Idle);
    }

    #[test]
    fn lock_assign_release_cycle() {
        let mut f = fleet(5);
        let cands = ids(&f.candidates(0.4, 0.0));
        let locked = f.lock(&cands, "t1");
        assert_eq!(locked.len(), 5);
        assert!(locked.iter().all(|t| t.from == RobotState::Idle
            && t.to == RobotState::Allocated
            && t.task_id == "t1"));
        assert_eq!(f.counts().allocated, 5);
        assert!(
            f.candidates(0.0, 0.0).is_empty(),
            "locked robots are no candidates"
        );
        let tr = f.assign("t1", &["r3".to_string(), "r1".to_string()]);
        assert_eq!(tr.len(), 5);
        assert_eq!(tr[0].robot_id, "r1");
        assert_eq!(tr[1].robot_id, "r3");
        assert!(tr[..2].iter().all(|t| t.to == RobotState::Busy));
        assert!(tr[2..]
            .iter()
            .all(|t| t.to == RobotState::Idle && t.from == RobotState::Allocated));
        let c = f.counts();
        assert_eq!((c.idle, c.allocated, c.busy, c.tasks_active), (3, 0, 2, 1));
        assert_eq!(f.members("t1"), vec!["r1", "r3"]);
        assert_eq!(f.task_of("r1"), Some("t1"));
        assert_eq!(ids(&f.candidates(0.0, 0.0)), vec!["r0", "r2", "r4"]);
        // release one named member, then the rest
        let r = f.release("t1", Some(&["r3".to_string(), "r0".to_string()]), "done");
        assert_eq!(r.len(), 1, "r0 is not a member: ignored");
        assert_eq!((r[0].from, r[0].to), (RobotState::Busy, RobotState::Idle));
        assert_eq!(r[0].reason, "done");
        assert!(f.is_active("t1"));
        let r = f.release("t1", None, "done");
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].robot_id, "r1");
        assert!(!f.is_active("t1"));
        assert_eq!(f.counts().idle, 5);
        assert!(f.release("t1", None, "again").is_empty());
        assert!(f.release("nope", None, "x").is_empty());
    }

    #[test]
    fn never_in_two_coalitions() {
        let mut f = fleet(4);
        let all = ids(&f.candidates(0.0, 0.0));
        assert_eq!(f.lock(&all[..2], "a").len(), 2);
        // a second task cannot lock robots locked by the first
        let second = f.lock(&all, "b");
        assert_eq!(ids_of(&second), vec!["r2", "r3"]);
        // task b cannot make a's robots busy
        let tr = f.assign("b", &all);
        assert_eq!(tr.iter().filter(|t| t.to == RobotState::Busy).count(), 2);
        assert_eq!(f.task_of("r0"), Some("a"));
        assert_eq!(f.state("r0"), Some(RobotState::Allocated));
        f.assign("a", &all);
        assert_eq!(f.members("a"), vec!["r0", "r1"]);
        assert_eq!(f.members("b"), vec!["r2", "r3"]);
        // busy robots cannot be locked again, nor released by another task
        assert!(f.lock(&all, "c").is_empty());
        assert!(f.release("b", Some(&["r0".to_string()]), "x").is_empty());
        assert_eq!(f.state("r0"), Some(RobotState::Busy));
        assert_eq!(f.counts().tasks_active, 2);
    }

    fn ids_of(t: &[Transition]) -> Vec<String> {
        let mut v: Vec<String> = t.iter().map(|t| t.robot_id.clone()).collect();
        v.sort();
        v
    }

    #[test]
    fn unlock_releases_everything_locked() {
        let mut f = fleet(3);
        let all = ids(&f.candidates(0.0, 0.0));
        f.lock(&all, "t");
        let tr = f.unlock("t");
        assert_eq!(tr.len(), 3);
        assert!(tr.iter().all(|t| t.to == RobotState::Idle));
        assert!(!f.is_active("t"));
    }

    #[test]
    fn offline_member_comes_back_busy() {
        let mut f = fleet(2);
        let all = ids(&f.candidates(0.0, 0.0));
        f.lock(&all, "t");
        f.assign("t", &["r0".to_string()]);
        f.update_battery("r1".into(), 0.9, 4.0).unwrap();
        let t = f.check_stale(6.0);
        assert_eq!(t.len(), 1);
        assert_eq!(
            (t[0].from, t[0].to),
            (RobotState::Busy, RobotState::Offline)
        );
        assert_eq!(t[0].task_id, "t");
        assert_eq!(f.counts().tasks_active, 1);
        let back = f.update_battery("r0".into(), 0.9, 7.0).unwrap().unwrap();
        assert_eq!(
            (back.from, back.to),
            (RobotState::Offline, RobotState::Busy)
        );
        assert_eq!(back.task_id, "t");
        // released while offline: no transition, comes back idle
        f.check_stale(20.0);
        assert!(f.release("t", None, "completed").is_empty());
        assert!(!f.is_active("t"));
        let back = f.update_battery("r0".into(), 0.9, 21.0).unwrap().unwrap();
        assert_eq!(back.to, RobotState::Idle);
    }

    #[test]
    fn offline_while_locked_returns_allocated() {
        let mut f = fleet(1);
        f.lock(&["r0".to_string()], "t");
        f.check_stale(6.0);
        assert_eq!(f.state("r0"), Some(RobotState::Offline));
        let back = f.update_pose("r0".into(), [0.0; 3], 7.0).unwrap().unwrap();
        assert_eq!(back.to, RobotState::Allocated);
        // offline robots cannot be locked
        f.unlock("t");
        f.check_stale(20.0);
        assert!(f.lock(&["r0".to_string()], "u").is_empty());
    }

    #[test]
    fn restored_members_are_busy_until_they_go_silent() {
        let mut f = Fleet::new(5.0);
        assert!(f.restore_member("t", "a", 0.0));
        assert!(f.restore_member("t", "a", 0.0), "again: no change");
        assert!(f.restore_member("t", "b", 0.0));
        assert!(!f.restore_member("u", "a", 0.0), "never in two tasks");
        assert!(!f.restore_member("u", " ", 0.0));
        assert_eq!(
            f.memberships(),
            vec![("t".to_string(), vec!["a".to_string(), "b".to_string()])]
        );
        let c = f.counts();
        assert_eq!((c.robots_known, c.busy, c.tasks_active), (2, 2, 1));
        assert!(f.robot("a").is_none(), "no data yet");
        assert!(f.is_online("a"));
        // a is heard again: no transition (already BUSY); b stays silent
        assert_eq!(f.update_battery("a".into(), 0.9, 4.0).unwrap(), None);
        let t = f.check_stale(5.5);
        assert_eq!(t.len(), 1);
        assert_eq!(
            (t[0].robot_id.as_str(), t[0].from, t[0].to),
            ("b", RobotState::Busy, RobotState::Offline)
        );
        assert!(!f.is_online("b"));
        f.update_capabilities(caps("a"), 4.0).unwrap();
        f.update_pose("a".into(), [1.0, 0.0, 0.0], 4.0).unwrap();
        let r = f.robot("a").unwrap();
        assert_eq!((r.battery, r.position), (0.9, [1.0, 0.0, 0.0]));
    }

    #[test]
    fn counts_add_up() {
        let mut f = fleet(6);
        f.lock(&["r0".to_string(), "r1".to_string()], "a");
        f.assign("a", &["r0".to_string()]);
        f.lock(&["r2".to_string()], "b");
        f.update_battery("r5".into(), 0.9, 0.0).unwrap();
        for i in 0..5 {
            f.update_pose(format!("r{i}"), [0.0; 3], 4.0).unwrap();
        }
        f.check_stale(5.5);
        let c = f.counts();
        assert_eq!(
            c,
            FleetCounts {
                robots_known: 6,
                idle: 3,
                allocated: 1,
                busy: 1,
                offline: 1,
                tasks_active: 1
            }
        );
    }

    /// At 10,000 robots, the candidates after two rounds of battery and pose
    /// updates are exactly those of the latest values (the id-sorted order kept,
    /// nothing cached from the first round). The speed of the same work is
    /// measured by `cargo bench --bench fleet`.
    #[test]
    fn candidates_follow_the_latest_updates_at_ten_thousand_robots() {
        let mut f = fleet(10_000);
        assert_eq!(f.candidates(0.4, 0.5).len(), 10_000);
        for i in 0..10_000 {
            f.update_battery(format!("r{i}"), 0.8, 1.0).unwrap();
            f.update_pose(format!("r{i}"), [1.0, 2.0, 0.0], 1.0)
                .unwrap();
        }
        for i in 0..10_000 {
            let battery = if i % 4 == 0 { 0.3 } else { 0.8 };
            f.update_battery(format!("r{i}"), battery, 2.0).unwrap();
            f.update_pose(format!("r{i}"), [i as f64, 2.0, 0.0], 2.0)
                .unwrap();
        }
        let c = f.candidates(0.4, 2.0);
        assert_eq!(c.len(), 7_500);
        let mut want: Vec<String> = (0..10_000)
            .filter(|i| i % 4 != 0)
            .map(|i| format!("r{i}"))
            .collect();
        want.sort();
        assert_eq!(ids(&c), want);
        for r in &c {
            let i: f64 = r.id[1..].parse().unwrap();
            assert_eq!((r.battery, r.position), (0.8, [i, 2.0, 0.0]), "{}", r.id);
        }
        assert_eq!(f.candidates(0.2, 2.0).len(), 10_000);
    }
}
