//! The multi-task scenario file: the scenario file with `"tasks": [...]` in place
//! of `"task"` (a file with a single `"task"` is read as one task). Every task may
//! carry `priority` (an integer >= 0, default 0) and `deadline` (seconds, >= 0;
//! absent or null: none). Errors name the field as the single-task scenario does
//! (`tasks[2].priority: ...`).
use crate::core::model::{FieldError, Robot, Scenario, Task};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// A task of a multi-task scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanTask {
    /// The task as the single-task scenario has it.
    pub task: Task,
    /// Larger is more urgent.
    pub priority: u32,
    /// Latest arrival of the last member, seconds (a hard limit like `max_time`).
    pub deadline: Option<f64>,
}

/// A fleet and several tasks.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiScenario {
    /// The fleet.
    pub robots: Vec<Robot>,
    /// The tasks, in arrival (file) order.
    pub tasks: Vec<PlanTask>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    robots: Vec<Robot>,
    #[serde(default)]
    task: Option<Map<String, Value>>,
    #[serde(default)]
    tasks: Option<Vec<Map<String, Value>>>,
}

/// The file form of a multi-task scenario (what `generate --tasks` writes).
#[derive(Serialize)]
struct FileScenario<'a> {
    robots: &'a [Robot],
    tasks: Vec<Value>,
}

fn path_error<E: std::fmt::Display>(e: serde_path_to_error::Error<E>, prefix: &str) -> FieldError {
    let path = e.path().to_string();
    let message = e.into_inner().to_string();
    match (path.as_str(), prefix) {
        (".", "") => FieldError::new("$", message),
        (".", p) => FieldError::new(p, message),
        (_, "") => FieldError::new(path, message),
        (_, p) => FieldError::new(path, message).under(p),
    }
}

/// Takes `priority` out of a task object.
fn take_priority(obj: &mut Map<String, Value>) -> Result<u32, FieldError> {
    match obj.remove("priority") {
        None | Some(Value::Null) => Ok(0),
        Some(v) => v
            .as_u64()
            .and_then(|p| u32::try_from(p).ok())
            .ok_or_else(|| {
                FieldError::new("priority", format!("must be an integer >= 0, got {v}"))
            }),
    }
}

/// Takes `deadline` out of a task object.
fn take_deadline(obj: &mut Map<String, Value>) -> Result<Option<f64>, FieldError> {
    match obj.remove("deadline") {
        None | Some(Value::Null) => Ok(None),
        Some(v) => match v.as_f64() {
            Some(d) if d.is_finite() && d >= 0.0 => Ok(Some(d)),
            _ => Err(FieldError::new(
                "deadline",
                format!("must be a number of seconds >= 0 or null, got {v}"),
            )),
        },
    }
}

/// Parses one task object (paths relative to the task).
fn parse_task(mut obj: Map<String, Value>, r: usize, d: usize) -> Result<PlanTask, FieldError> {
    let priority = take_priority(&mut obj)?;
    let deadline = take_deadline(&mut obj)?;
    let task: Task =
        serde_path_to_error::deserialize(Value::Object(obj)).map_err(|e| path_error(e, ""))?;
    task.validate(r, d)?;
    Ok(PlanTask {
        task,
        priority,
        deadline,
    })
}

impl MultiScenario {
    /// Parses and validates multi-task scenario JSON text.
    pub fn from_json(text: &str) -> Result<MultiScenario, FieldError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let raw: RawScenario =
            serde_path_to_error::deserialize(de).map_err(|e| path_error(e, ""))?;
        let (objects, prefix) = match (raw.tasks, raw.task) {
            (Some(list), None) => (list, "tasks"),
            (None, Some(one)) => (vec![one], "task"),
            (Some(_), Some(_)) => {
                return Err(FieldError::new(
                    "task",
                    "give either `task` or `tasks`, not both",
                ))
            }
            (None, None) => return Err(FieldError::new("tasks", "missing field `tasks`")),
        };
        if objects.is_empty() {
            return Err(FieldError::new("tasks", "must hold at least one task"));
        }
        let robots = validate_robots(raw.robots, &objects[0])?;
        let (r, d) = robots
            .first()
            .map_or((0, 0), |x| (x.sensing.len(), x.actuating.len()));
        let mut tasks: Vec<PlanTask> = Vec::with_capacity(objects.len());
        for (i, obj) in objects.into_iter().enumerate() {
            let at = if prefix == "task" {
                prefix.to_string()
            } else {
                format!("tasks[{i}]")
            };
            let t = parse_task(obj, r, d).map_err(|e| e.under(&at))?;
            if let Some(j) = tasks.iter().position(|o| o.task.id == t.task.id) {
                return Err(FieldError::new(
                    format!("{at}.id"),
                    format!("duplicate task id {:?} (also tasks[{j}])", t.task.id),
                ));
            }
            tasks.push(t);
        }
        Ok(MultiScenario { robots, tasks })
    }

    /// The multi-task scenario file's JSON value (`priority` and `deadline`
    /// written only when not the default).
    pub fn to_value(&self) -> Result<Value, serde_json::Error> {
        let mut tasks = Vec::with_capacity(self.tasks.len());
        for t in &self.tasks {
            let mut v = serde_json::to_value(&t.task)?;
            if let Value::Object(o) = &mut v {
                if t.priority != 0 {
                    o.insert("priority".into(), t.priority.into());
                }
                if let Some(d) = t.deadline {
                    o.insert("deadline".into(), d.into());
                }
            }
            tasks.push(v);
        }
        serde_json::to_value(FileScenario {
            robots: &self.robots,
            tasks,
        })
    }
}

/// Validates the fleet with the single-task scenario's rules (robot fields, unique
/// ids); vector lengths come from the first robot, else the first task.
fn validate_robots(
    robots: Vec<Robot>,
    first: &Map<String, Value>,
) -> Result<Vec<Robot>, FieldError> {
    let mut probe = first.clone();
    probe.remove("priority");
    probe.remove("deadline");
    // The task part is checked per task later; a probe task that does not parse
    // is reported there, so only the robots' errors are taken from here.
    let Ok(task) = serde_json::from_value::<Task>(Value::Object(probe)) else {
        return Ok(robots);
    };
    let scenario = Scenario { robots, task };
    match scenario.validate() {
        Err(e) if e.path.starts_with("robots") => Err(e),
        _ => Ok(scenario.robots),
    }
}
