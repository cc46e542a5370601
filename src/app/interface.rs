//! What goes in and out of the application layer, as plain Rust types: a
//! task request, a task event, an answer with its teams, and what to publish.
//! The ROS adapter converts its messages to and from these at the edge; the
//! field names follow the messages', so a reason that names a field names the
//! message's field.
use serde::{Deserialize, Serialize};

use crate::core::fleet::Transition;
use crate::core::model::{Robot, Task};
use crate::core::multi_task::planner::{plan, PlannerConfig};
use crate::core::multi_task::{MultiScenario, Plan};
use crate::core::solve::{solve, Outcome, SolverConfig};

/// The coverage mode a request asks for.
pub mod coverage {
    /// The node's `coverage` parameter.
    pub const DEFAULT: u8 = 0;
    /// The paper's model: the coalition as a whole covers the task.
    pub const TASK: u8 = 1;
    /// Every sub-task staffed by its own team.
    pub const SUBTASKS: u8 = 2;
}

/// One requirement of a request, as sent (not validated yet).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Need {
    /// Name (echoed in the answer's teams).
    pub name: String,
    /// Sensing requirement.
    #[serde(with = "lossless::vec")]
    pub sensing: Vec<f64>,
    /// Actuating requirement.
    #[serde(with = "lossless::vec")]
    pub actuating: Vec<f64>,
}

/// A locational constraint as sent: `relation` 0 is SAME, 1 DIFFERENT.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Constraint {
    /// Index of the sensing kind.
    pub sensor: u32,
    /// Index of the actuating kind.
    pub actuator: u32,
    /// [`Constraint::SAME`] or [`Constraint::DIFFERENT`].
    pub relation: u8,
}

impl Constraint {
    /// The members carrying both must by themselves supply both requirements.
    pub const SAME: u8 = 0;
    /// Two disjoint groups of members supply the two requirements.
    pub const DIFFERENT: u8 = 1;
}

/// A task request as sent: every number as the operator wrote it (checked by
/// [`super::request::to_task`]), zeros meaning "no limit" or "the default".
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Request {
    /// Unique task id.
    pub task_id: String,
    /// Where the task is (m).
    #[serde(with = "lossless::arr3")]
    pub target: [f64; 3],
    /// Sub-tasks.
    pub subtasks: Vec<Need>,
    /// Locational constraints.
    pub locational_constraints: Vec<Constraint>,
    /// Most robots allowed (0: no limit).
    pub max_robots: u32,
    /// Latest arrival allowed in seconds (0: no limit).
    #[serde(with = "lossless::f64")]
    pub max_time: f64,
    /// Highest total cost allowed (0: no limit).
    #[serde(with = "lossless::f64")]
    pub max_cost: f64,
    /// Lowest battery of a candidate (< 0: the node's default).
    #[serde(with = "lossless::f32")]
    pub min_battery: f32,
    /// PROMETHEE II weight of time.
    #[serde(with = "lossless::f64")]
    pub weight_time: f64,
    /// PROMETHEE II weight of cost.
    #[serde(with = "lossless::f64")]
    pub weight_cost: f64,
    /// PROMETHEE II weight of the robot count.
    #[serde(with = "lossless::f64")]
    pub weight_robots: f64,
    /// Coverage mode ([`coverage`]).
    pub coverage: u8,
    /// Urgency: larger is more urgent (0: routine). Requests pending together
    /// are planned higher priority first; preemption takes members only from
    /// tasks of strictly lower priority.
    #[serde(default)]
    pub priority: u8,
    /// Latest arrival of the last member, seconds from when the request is
    /// planned (0: none); a hard limit like `max_time`.
    #[serde(default, with = "lossless::f64")]
    pub deadline: f64,
}

/// What an operator says of a task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum EventKind {
    /// The task was completed: its members are released.
    Completed,
    /// The task (or the named members) failed.
    Failed,
    /// The task was cancelled: its members are released.
    Cancelled,
}

impl EventKind {
    /// The name used in logs and reasons.
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Completed => "COMPLETED",
            EventKind::Failed => "FAILED",
            EventKind::Cancelled => "CANCELLED",
        }
    }
}

/// A task event.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Event {
    /// Task id.
    pub task_id: String,
    /// What happened.
    pub kind: EventKind,
    /// Members concerned (empty: all).
    pub robot_ids: Vec<String>,
}

/// How a request was answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum Status {
    /// A coalition was formed and its members are BUSY.
    #[default]
    Assigned,
    /// Valid request, but no coalition passes.
    Infeasible,
    /// Invalid request; the reason names the field.
    Rejected,
}

impl Status {
    /// `ASSIGNED`, `INFEASIBLE` or `REJECTED`.
    pub fn name(self) -> &'static str {
        match self {
            Status::Assigned => "ASSIGNED",
            Status::Infeasible => "INFEASIBLE",
            Status::Rejected => "REJECTED",
        }
    }
}

/// The members of one sub-task.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Team {
    /// Sub-task name, as in the request.
    pub name: String,
    /// Its members, sorted.
    pub robot_ids: Vec<String>,
    /// True when the members cover its requirement.
    pub covered: bool,
}

/// Wall-clock time since the Unix epoch, as messages stamp it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Stamp {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, < 1e9.
    pub nanosec: u32,
}

impl Stamp {
    /// Now.
    pub fn now() -> Stamp {
        let d = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Stamp {
            sec: i32::try_from(d.as_secs()).unwrap_or(i32::MAX),
            nanosec: d.subsec_nanos(),
        }
    }
}

/// The answer to a request, or a revision of it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Answer {
    /// When it was made: an answer published again (a repeated request, a
    /// restart) is the same answer, stamp included.
    pub stamp: Stamp,
    /// Task id of the request answered.
    pub task_id: String,
    /// How it was answered.
    pub status: Status,
    /// Why.
    pub reason: String,
    /// Members, sorted.
    pub robot_ids: Vec<String>,
    /// Members per sub-task.
    pub subtasks: Vec<Team>,
    /// Arrival time of the last member (s).
    #[serde(with = "lossless::f64")]
    pub time: f64,
    /// Total deployment cost.
    #[serde(with = "lossless::f64")]
    pub cost: f64,
    /// Number of members.
    pub robot_count: u32,
    /// Candidates after filtering.
    pub candidates: u32,
    /// Size of the feasible front found.
    pub front_size: u32,
    /// Optimizer wall time (s).
    #[serde(with = "lossless::f64")]
    pub solve_seconds: f64,
    /// Algorithm used (`repair` for a revision made by coalition repair).
    pub algorithm: String,
    /// 0 for the answer to the request, then one more for each revision.
    pub revision: u32,
}

/// Something to publish.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// An answer or a revision (on `coalition/assignments`).
    Answer(Answer),
    /// A robot's state transition (on `coalition/robot_states`).
    Transition(Transition),
}

/// A solve to run off the event loop.
#[derive(Debug, Clone)]
pub struct Job {
    /// Which request in the window it is for (give it back to
    /// [`super::App::solved`]).
    pub ticket: u64,
    /// The task id.
    pub task_id: String,
    /// Solve of this request: 0 first, one more for each re-solve after a
    /// conflict.
    pub attempt: u32,
    /// The candidates: a snapshot of the idle fleet (not locked).
    pub robots: Vec<Robot>,
    /// The task.
    pub task: Task,
    /// The solver's configuration.
    pub cfg: SolverConfig,
}

/// A wave of requests planned together off the event loop.
#[derive(Debug, Clone)]
pub struct Wave {
    /// Which wave it is (give it back to [`super::App::planned`]).
    pub ticket: u64,
    /// The snapshot of the idle fleet and the wave's tasks.
    pub scenario: MultiScenario,
    /// The planner's configuration.
    pub cfg: PlannerConfig,
}

/// Work to run off the event loop: a solve or a wave's plan.
#[derive(Debug, Clone)]
pub enum Work {
    /// One request solved alone.
    Solve(Job),
    /// The requests pending together, planned as one.
    Plan(Wave),
}

/// What [`Work::run`] gives back, for [`super::App::done`].
#[derive(Debug, Clone)]
pub enum Done {
    /// A solve's end (`Err`: the solver failed).
    Solved {
        /// The job's ticket.
        ticket: u64,
        /// The outcome.
        result: Result<Outcome, String>,
    },
    /// A plan's end (`Err`: the planner failed).
    Planned {
        /// The wave's ticket.
        ticket: u64,
        /// The plan.
        result: Result<Plan, String>,
    },
}

impl Work {
    /// Runs the work, a panic caught as an error.
    pub fn run(self) -> Done {
        match self {
            Work::Solve(job) => Done::Solved {
                ticket: job.ticket,
                result: caught(|| solve(&job.robots, &job.task, &job.cfg)),
            },
            Work::Plan(w) => Done::Planned {
                ticket: w.ticket,
                result: caught(|| plan(&w.scenario, &w.cfg)),
            },
        }
    }

    /// What it is, for logs.
    pub fn describe(&self) -> String {
        match self {
            Work::Solve(j) => format!(
                "task {:?}: solve {} over {} candidates ({}, {} thread(s))",
                j.task_id,
                j.attempt + 1,
                j.robots.len(),
                j.cfg.algorithm,
                j.cfg.threads
            ),
            Work::Plan(w) => format!(
                "a wave of {} requests planned over {} candidates",
                w.scenario.tasks.len(),
                w.scenario.robots.len()
            ),
        }
    }

    /// The failure reported when the work cannot be run at all.
    pub fn failed(&self, why: &str) -> Done {
        match self {
            Work::Solve(j) => Done::Solved {
                ticket: j.ticket,
                result: Err(why.to_string()),
            },
            Work::Plan(w) => Done::Planned {
                ticket: w.ticket,
                result: Err(why.to_string()),
            },
        }
    }
}

/// `f()`, a panic as its message.
fn caught<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|p| {
        if let Some(s) = p.downcast_ref::<&str>() {
            (*s).to_string()
        } else if let Some(s) = p.downcast_ref::<String>() {
            s.clone()
        } else {
            "the solver panicked".to_string()
        }
    })
}

/// The fleet and the queue, counted (what the fleet status reports).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// Robots with at least one message received.
    pub robots_known: u32,
    /// Idle robots.
    pub idle: u32,
    /// Allocated robots.
    pub allocated: u32,
    /// Busy robots.
    pub busy: u32,
    /// Offline robots.
    pub offline: u32,
    /// Requests received and not answered yet.
    pub tasks_queued: u32,
    /// Tasks with busy members.
    pub tasks_active: u32,
}

/// Numbers written so that the journal gives back exactly what it was given:
/// finite ones as JSON numbers, NaN and the infinities (which JSON lacks) as
/// the strings `"NaN"`, `"inf"` and `"-inf"`.
mod lossless {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    enum Num {
        Finite(f64),
        Text(String),
    }

    fn num(x: f64) -> Num {
        if x.is_finite() {
            Num::Finite(x)
        } else {
            Num::Text(x.to_string())
        }
    }

    fn value<E: serde::de::Error>(n: Num) -> Result<f64, E> {
        match n {
            Num::Finite(x) => Ok(x),
            Num::Text(s) => s.parse().map_err(E::custom),
        }
    }

    pub mod f64 {
        use super::*;

        pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
            num(*x).serialize(s)
        }

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
            value(Num::deserialize(d)?)
        }
    }

    pub mod f32 {
        use super::*;

        pub fn serialize<S: Serializer>(x: &f32, s: S) -> Result<S::Ok, S::Error> {
            num(f64::from(*x)).serialize(s)
        }

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
            // Every f32 is an f64 exactly, so the way back is exact too.
            value(Num::deserialize(d)?).map(|x: f64| x as f32)
        }
    }

    pub mod vec {
        use super::*;

        pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
            s.collect_seq(v.iter().map(|&x| num(x)))
        }

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
            Vec::<Num>::deserialize(d)?.into_iter().map(value).collect()
        }
    }

    pub mod arr3 {
        use super::*;

        pub fn serialize<S: Serializer>(v: &[f64; 3], s: S) -> Result<S::Ok, S::Error> {
            vec::serialize(v, s)
        }

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
            let v = vec::deserialize(d)?;
            <[f64; 3]>::try_from(v)
                .map_err(|v| serde::de::Error::invalid_length(v.len(), &"three numbers"))
        }
    }
}
