//! Robots, tasks and the scenario file (spec `problem.md`), with validation that
//! names the JSON path of every bad field.
use serde::{Deserialize, Serialize};
use std::fmt;

/// A robot as the optimizer sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Robot {
    /// Unique id.
    pub id: String,
    /// Sensing quantities `s_i` (length r, non-negative).
    pub sensing: Vec<f64>,
    /// Actuating quantities `a_i` (length d, non-negative).
    pub actuating: Vec<f64>,
    /// Charge in [0, 1].
    pub battery: f64,
    /// Speed in m/s, > 0.
    pub speed: f64,
    /// Deployment cost, >= 0.
    pub cost: f64,
    /// Position in metres.
    pub position: [f64; 3],
}

/// Relation of a locational constraint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Relation {
    /// The members carrying both kinds must by themselves supply both requirements.
    Same,
    /// Two disjoint groups of members supply the two requirements.
    Different,
}

/// A locational constraint `(sensor j, actuator l, relation)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocationalConstraint {
    /// Sensing kind index `j` (< r).
    pub sensor: usize,
    /// Actuating kind index `l` (< d).
    pub actuator: usize,
    /// `same` or `different`.
    pub relation: Relation,
}

/// One sub-task with its requirement vectors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubTask {
    /// Free-text name.
    pub name: String,
    /// Sensing requirement (length r).
    pub sensing: Vec<f64>,
    /// Actuating requirement (length d).
    pub actuating: Vec<f64>,
}

/// PROMETHEE II criteria weights (normalized to sum 1 when used).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CriteriaWeights {
    /// Weight of the arrival time.
    pub time: f64,
    /// Weight of the deployment cost.
    pub cost: f64,
    /// Weight of the robot count.
    pub robots: f64,
}

impl Default for CriteriaWeights {
    /// The paper's Table I: time only.
    fn default() -> Self {
        CriteriaWeights {
            time: 1.0,
            cost: 0.0,
            robots: 0.0,
        }
    }
}

impl CriteriaWeights {
    /// As an array in objective order `[time, cost, robots]`.
    pub fn as_array(&self) -> [f64; 3] {
        [self.time, self.cost, self.robots]
    }
}

/// What feasibility means for a task with several sub-tasks (spec "Sub-task split
/// and the two coverage modes").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Coverage {
    /// The paper's model: the whole coalition covers the sum of the sub-tasks'
    /// requirements; the split into sub-tasks comes after selection and may leave a
    /// sub-task uncovered.
    Task,
    /// The default: the members can be assigned to the sub-tasks (each to one) so
    /// that every sub-task's own team covers its requirement and the locational
    /// constraints within it.
    #[default]
    Subtasks,
}

impl Coverage {
    /// The name used in files and messages (`task`, `subtasks`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Coverage::Task => "task",
            Coverage::Subtasks => "subtasks",
        }
    }
}

impl fmt::Display for Coverage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Coverage {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "task" => Ok(Coverage::Task),
            "subtasks" => Ok(Coverage::Subtasks),
            _ => Err(format!(
                "unknown coverage {s:?} (expected one of: task, subtasks)"
            )),
        }
    }
}

fn default_max_robots() -> usize {
    usize::MAX
}
fn default_huge() -> f64 {
    f64::MAX
}

/// A task request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// Task id (non-empty).
    pub id: String,
    /// Target position in metres.
    pub target: [f64; 3],
    /// Sub-tasks (at least one).
    pub subtasks: Vec<SubTask>,
    /// Locational constraints.
    #[serde(default)]
    pub locational_constraints: Vec<LocationalConstraint>,
    /// Most robots allowed (selection threshold).
    #[serde(default = "default_max_robots")]
    pub max_robots: usize,
    /// Latest arrival allowed, seconds.
    #[serde(default = "default_huge")]
    pub max_time: f64,
    /// Highest total cost allowed.
    #[serde(default = "default_huge")]
    pub max_cost: f64,
    /// Filtering rule: lowest battery of a candidate.
    #[serde(default)]
    pub min_battery: f64,
    /// Ranking weights.
    #[serde(default)]
    pub criteria_weights: CriteriaWeights,
    /// What feasibility means with several sub-tasks (default `subtasks`).
    #[serde(default)]
    pub coverage: Coverage,
}

impl Task {
    /// The task's requirement: the sum of its sub-tasks' vectors (eqs. 8-9),
    /// sensing then actuating. `r`, `d` are the fleet's vector lengths.
    pub fn requirement(&self) -> (Vec<f64>, Vec<f64>) {
        let r = self.subtasks.first().map_or(0, |s| s.sensing.len());
        let d = self.subtasks.first().map_or(0, |s| s.actuating.len());
        let mut s = vec![0.0; r];
        let mut a = vec![0.0; d];
        for st in &self.subtasks {
            for (x, y) in s.iter_mut().zip(&st.sensing) {
                *x += y;
            }
            for (x, y) in a.iter_mut().zip(&st.actuating) {
                *x += y;
            }
        }
        (s, a)
    }

    /// Validates the task against a fleet whose vectors have lengths `r` and `d`.
    /// Paths are relative to the task object (`id`, `subtasks[0].sensing[2]`, ...).
    pub fn validate(&self, r: usize, d: usize) -> Result<(), FieldError> {
        if self.id.trim().is_empty() {
            return Err(FieldError::new("id", "must be a non-empty string"));
        }
        check_finite_vec("target", &self.target, false)?;
        self.validate_subtasks(r, d)?;
        self.validate_constraints(r, d)?;
        check_nonneg("max_time", self.max_time)?;
        check_nonneg("max_cost", self.max_cost)?;
        if !(self.min_battery.is_finite() && (0.0..=1.0).contains(&self.min_battery)) {
            return Err(FieldError::new(
                "min_battery",
                format!("must be in [0, 1], got {}", self.min_battery),
            ));
        }
        let w = &self.criteria_weights;
        check_nonneg("criteria_weights.time", w.time)?;
        check_nonneg("criteria_weights.cost", w.cost)?;
        check_nonneg("criteria_weights.robots", w.robots)?;
        if w.time + w.cost + w.robots <= 0.0 {
            return Err(FieldError::new(
                "criteria_weights",
                "at least one weight must be > 0",
            ));
        }
        Ok(())
    }

    /// The sub-tasks' vectors: lengths `r` and `d`, finite and non-negative, and
    /// some entry positive.
    fn validate_subtasks(&self, r: usize, d: usize) -> Result<(), FieldError> {
        if self.subtasks.is_empty() {
            return Err(FieldError::new(
                "subtasks",
                "must hold at least one sub-task",
            ));
        }
        let mut any_positive = false;
        for (k, st) in self.subtasks.iter().enumerate() {
            check_len(&format!("subtasks[{k}].sensing"), st.sensing.len(), r)?;
            check_len(&format!("subtasks[{k}].actuating"), st.actuating.len(), d)?;
            check_finite_vec(&format!("subtasks[{k}].sensing"), &st.sensing, true)?;
            check_finite_vec(&format!("subtasks[{k}].actuating"), &st.actuating, true)?;
            any_positive |= st.sensing.iter().chain(&st.actuating).any(|&x| x > 0.0);
        }
        if !any_positive {
            return Err(FieldError::new(
                "subtasks",
                "no positive requirement: at least one sensing or actuating entry must be > 0",
            ));
        }
        Ok(())
    }

    /// The locational constraints' kinds are in range.
    fn validate_constraints(&self, r: usize, d: usize) -> Result<(), FieldError> {
        for (k, c) in self.locational_constraints.iter().enumerate() {
            if c.sensor >= r {
                return Err(FieldError::new(
                    format!("locational_constraints[{k}].sensor"),
                    format!(
                        "index {} out of range (the fleet has {r} sensing kinds)",
                        c.sensor
                    ),
                ));
            }
            if c.actuator >= d {
                return Err(FieldError::new(
                    format!("locational_constraints[{k}].actuator"),
                    format!(
                        "index {} out of range (the fleet has {d} actuating kinds)",
                        c.actuator
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// A position in metres. Distances and extents are nalgebra's norms of
/// point differences, written once here instead of coordinate sums at every
/// use.
pub type Position = nalgebra::Point3<f64>;

/// Straight-line distance between two positions.
pub fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    nalgebra::distance(&Position::from(a), &Position::from(b))
}

/// Diagonal of the axis-aligned box holding `points` (0 for none or one).
pub fn extent(points: impl IntoIterator<Item = [f64; 3]>) -> f64 {
    let mut it = points.into_iter().map(Position::from);
    let Some(first) = it.next() else {
        return 0.0;
    };
    let (lo, hi) = it.fold((first, first), |(lo, hi), p| (lo.inf(&p), hi.sup(&p)));
    distance(lo.into(), hi.into())
}

impl Robot {
    /// Time to reach `target` in a straight line at the robot's speed (the
    /// paper's arrival time of a member).
    pub fn travel_time(&self, target: [f64; 3]) -> f64 {
        distance(self.position, target) / self.speed
    }

    /// Validates one robot against the fleet's vector lengths; paths relative to it.
    pub fn validate(&self, r: usize, d: usize) -> Result<(), FieldError> {
        if self.id.trim().is_empty() {
            return Err(FieldError::new("id", "must be a non-empty string"));
        }
        check_len("sensing", self.sensing.len(), r)?;
        check_len("actuating", self.actuating.len(), d)?;
        check_finite_vec("sensing", &self.sensing, true)?;
        check_finite_vec("actuating", &self.actuating, true)?;
        if !(self.battery.is_finite() && (0.0..=1.0).contains(&self.battery)) {
            return Err(FieldError::new(
                "battery",
                format!("must be in [0, 1], got {}", self.battery),
            ));
        }
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(FieldError::new(
                "speed",
                format!("must be a finite number > 0, got {}", self.speed),
            ));
        }
        check_nonneg("cost", self.cost)?;
        check_finite_vec("position", &self.position, false)?;
        Ok(())
    }
}

/// A scenario: the fleet and one task (the input of `solve`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The fleet.
    pub robots: Vec<Robot>,
    /// The task.
    pub task: Task,
}

impl Scenario {
    /// Vector lengths `(r, d)` of the fleet (from the first robot, else the task).
    pub fn dims(&self) -> (usize, usize) {
        if let Some(r) = self.robots.first() {
            (r.sensing.len(), r.actuating.len())
        } else if let Some(s) = self.task.subtasks.first() {
            (s.sensing.len(), s.actuating.len())
        } else {
            (0, 0)
        }
    }

    /// Validates every field; the error carries the JSON path (`robots[3].battery`).
    pub fn validate(&self) -> Result<(), FieldError> {
        let (r, d) = self.dims();
        let mut seen = std::collections::HashMap::with_capacity(self.robots.len());
        for (i, robot) in self.robots.iter().enumerate() {
            robot
                .validate(r, d)
                .map_err(|e| e.under(&format!("robots[{i}]")))?;
            if let Some(j) = seen.insert(robot.id.as_str(), i) {
                return Err(FieldError::new(
                    format!("robots[{i}].id"),
                    format!("duplicate robot id {:?} (also robots[{j}])", robot.id),
                ));
            }
        }
        self.task.validate(r, d).map_err(|e| e.under("task"))
    }

    /// Parses and validates scenario JSON text.
    pub fn from_json(text: &str) -> Result<Scenario, FieldError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let scenario: Scenario = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            let path = if path == "." { String::from("$") } else { path };
            FieldError::new(path, inner.to_string())
        })?;
        scenario.validate()?;
        Ok(scenario)
    }
}

/// A bad field: its path and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldError {
    /// JSON path of the field (`task.subtasks[0].sensing`), `$` for the document.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

impl FieldError {
    /// A new error for `path`.
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        FieldError {
            path: path.into(),
            message: message.into(),
        }
    }

    /// The same error with `prefix` put in front of the path.
    pub fn under(self, prefix: &str) -> Self {
        let path = if self.path.starts_with('[') {
            format!("{prefix}{}", self.path)
        } else {
            format!("{prefix}.{}", self.path)
        };
        FieldError { path, ..self }
    }
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

impl std::error::Error for FieldError {}

fn check_len(path: &str, got: usize, want: usize) -> Result<(), FieldError> {
    if got != want {
        return Err(FieldError::new(
            path,
            format!("has length {got}, the fleet's vectors have length {want}"),
        ));
    }
    Ok(())
}

fn check_finite_vec(path: &str, v: &[f64], nonneg: bool) -> Result<(), FieldError> {
    for (i, &x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(FieldError::new(
                format!("{path}[{i}]"),
                format!("must be finite, got {x}"),
            ));
        }
        if nonneg && x < 0.0 {
            return Err(FieldError::new(
                format!("{path}[{i}]"),
                format!("must be >= 0, got {x}"),
            ));
        }
    }
    Ok(())
}

fn check_nonneg(path: &str, x: f64) -> Result<(), FieldError> {
    match not_finite_nonneg(x) {
        Some(message) => Err(FieldError::new(path, message)),
        None => Ok(()),
    }
}

/// What is wrong with `x` as a finite number >= 0, if anything.
pub fn not_finite_nonneg(x: f64) -> Option<String> {
    (!x.is_finite() || x < 0.0).then(|| format!("must be a finite number >= 0, got {x}"))
}

/// Hand-made robots and tasks for the tests of the core.
#[cfg(test)]
impl Robot {
    /// Robot `id` with capabilities `sensing`, `actuating`: full battery, speed
    /// 1, cost 1, at the origin.
    pub(crate) fn for_tests(id: &str, sensing: &[f64], actuating: &[f64]) -> Robot {
        Robot {
            id: id.into(),
            sensing: sensing.to_vec(),
            actuating: actuating.to_vec(),
            battery: 1.0,
            speed: 1.0,
            cost: 1.0,
            position: [0.0; 3],
        }
    }
}

#[cfg(test)]
impl Task {
    /// Task `t` at the origin over `subtasks` (`(name, sensing, actuating)`), no
    /// locational constraint, at most 10 robots, no time, cost or battery limit,
    /// default weights, coverage `task`.
    pub(crate) fn for_tests(subtasks: &[(&str, &[f64], &[f64])]) -> Task {
        Task {
            id: "t".into(),
            target: [0.0; 3],
            subtasks: (subtasks.iter())
                .map(|&(name, s, a)| SubTask {
                    name: name.into(),
                    sensing: s.to_vec(),
                    actuating: a.to_vec(),
                })
                .collect(),
            locational_constraints: vec![],
            max_robots: 10,
            max_time: 1e9,
            max_cost: 1e9,
            min_battery: 0.0,
            criteria_weights: CriteriaWeights::default(),
            coverage: Coverage::Task,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> String {
        r#"{"robots":[{"id":"r0","sensing":[1,0,2],"actuating":[0,1,1],"battery":0.83,
        "speed":1.2,"cost":4.5,"position":[120.0,40.5,0.0]}],
        "task":{"id":"t0","target":[500.0,500.0,0.0],
        "subtasks":[{"name":"search","sensing":[2,1,0],"actuating":[1,0,0]}],
        "locational_constraints":[{"sensor":0,"actuator":0,"relation":"same"}],
        "max_robots":50,"max_time":1e9,"max_cost":1e9,"min_battery":0.4,
        "criteria_weights":{"time":1.0,"cost":0.0,"robots":0.0}}}"#
            .to_string()
    }

    #[test]
    fn parses_the_spec_example() {
        let s = Scenario::from_json(&sample()).expect("valid");
        assert_eq!(s.robots.len(), 1);
        assert_eq!(s.task.locational_constraints[0].relation, Relation::Same);
        assert_eq!(s.dims(), (3, 3));
    }

    #[test]
    fn requirement_is_sum_of_subtasks() {
        let mut s = Scenario::from_json(&sample()).expect("valid");
        s.task.subtasks.push(SubTask {
            name: "b".into(),
            sensing: vec![1.0, 1.0, 1.0],
            actuating: vec![0.0, 2.0, 0.0],
        });
        let (sr, ar) = s.task.requirement();
        assert_eq!(sr, vec![3.0, 2.0, 1.0]);
        assert_eq!(ar, vec![1.0, 2.0, 0.0]);
    }

    #[test]
    fn errors_name_the_path() {
        let bad = sample().replace("\"battery\":0.83", "\"battery\":1.5");
        let e = Scenario::from_json(&bad).unwrap_err();
        assert_eq!(e.path, "robots[0].battery");
        let bad = sample().replace("\"sensing\":[2,1,0]", "\"sensing\":[2,1]");
        assert_eq!(
            Scenario::from_json(&bad).unwrap_err().path,
            "task.subtasks[0].sensing"
        );
        let bad = sample().replace("\"speed\":1.2,", "");
        let e = Scenario::from_json(&bad).unwrap_err();
        assert!(e.message.contains("speed"), "{e}");
        assert_eq!(e.path, "robots[0]");
        let bad = sample().replace("\"sensor\":0", "\"sensor\":3");
        assert_eq!(
            Scenario::from_json(&bad).unwrap_err().path,
            "task.locational_constraints[0].sensor"
        );
    }
}
