//! The node's parameters: defaults, types, rules, the parameter file, and the
//! checks behind every set through the parameter services.
//!
//! # Where values come from
//!
//! Defaults, then every `--params-file` in order, then every `-p` in order (a
//! later value wins). In a parameter file (`NODE: ros__parameters: ...`) the
//! node reads the sections whose key matches it, in file order: `/**` (or
//! `**`), its fully qualified name (`/ns/name`), a pattern on it with `*` (one
//! name token) and `**` (any number of tokens), and its bare name (`name`,
//! matching that node name in any namespace). Other sections are ignored.
//!
//! An unknown parameter, or a value of the wrong type, in a matching section or
//! on the command line stops start-up with an error naming it. An integer is
//! accepted for a double parameter (`stale_after_s: 5`).
//!
//! # Rules
//!
//! See [`Params::check`]. Two pairs must sum to 1: `alpha + beta` and
//! `feasibility_weight_t + feasibility_weight_c`. When only one of a pair is
//! given (in a file, with `-p`, or by a set through the parameter services) the
//! other becomes its complement, so `ros2 param set /coalition_node alpha 0.4`
//! works; when both are given at start-up they must sum to 1.
//! `capabilities_depth` and `state_dir` are read-only once the node runs.
use std::collections::HashSet;
use std::fmt;
use std::path::Path;

use ros2_client::ParameterValue;
use yaml_rust2::{Yaml, YamlLoader};

use super::args::yaml_to_value;

/// Tolerance of the sum-to-1 rules.
pub const SUM_TOL: f64 = 1e-9;

/// A bad parameter: its name and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamError {
    /// Parameter name (or the file, for a file that cannot be read).
    pub name: String,
    /// What is wrong.
    pub message: String,
    /// Where the value came from (`-p`, a file), when known.
    pub source: Option<String>,
    /// True when the error is about a whole parameter file (`name` is its
    /// path), not about one parameter.
    pub file: bool,
}

impl ParamError {
    fn new(name: &str, message: impl Into<String>) -> ParamError {
        ParamError {
            name: name.to_string(),
            message: message.into(),
            source: None,
            file: false,
        }
    }

    fn file_error(path: &str, message: impl Into<String>) -> ParamError {
        ParamError {
            file: true,
            ..ParamError::new(path, message)
        }
    }

    fn with_source(mut self, source: &str) -> ParamError {
        self.source = Some(source.to_string());
        self
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.file {
            return write!(f, "params file {}: {}", self.name, self.message);
        }
        match &self.source {
            Some(s) => write!(f, "parameter '{}' ({s}): {}", self.name, self.message),
            None => write!(f, "parameter '{}': {}", self.name, self.message),
        }
    }
}

impl std::error::Error for ParamError {}

/// The type of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A string.
    Str,
    /// An integer.
    Int,
    /// A double.
    Double,
}

/// Name, type and description of every parameter, in declaration order.
pub const SPECS: &[(&str, Kind, &str)] = &[
    (
        "algorithm",
        Kind::Str,
        "search algorithm: qmopso, nsga2, spea2 or exact",
    ),
    ("profile", Kind::Str, "QMOPSO profile: scaled or paper"),
    ("population", Kind::Int, "population (swarm) size, >= 2"),
    (
        "iterations",
        Kind::Int,
        "iterations after the initial population, >= 0",
    ),
    ("w", Kind::Double, "PSO inertia, >= 0"),
    ("c1", Kind::Double, "PSO cognitive weight, >= 0"),
    ("c2", Kind::Double, "PSO social weight, >= 0"),
    (
        "alpha",
        Kind::Double,
        "QMOPSO alpha, in (0, 1), alpha + beta = 1",
    ),
    (
        "beta",
        Kind::Double,
        "QMOPSO beta, in (0, 1), alpha + beta = 1",
    ),
    (
        "min_battery",
        Kind::Double,
        "default filtering rule, in [0, 1]",
    ),
    (
        "feasibility_weight_t",
        Kind::Double,
        "W_T, in [0, 1], W_T + W_C = 1",
    ),
    (
        "feasibility_weight_c",
        Kind::Double,
        "W_C, in [0, 1], W_T + W_C = 1",
    ),
    (
        "weight_time",
        Kind::Double,
        "default PROMETHEE II weight of time, >= 0",
    ),
    (
        "weight_cost",
        Kind::Double,
        "default PROMETHEE II weight of cost, >= 0",
    ),
    (
        "weight_robots",
        Kind::Double,
        "default PROMETHEE II weight of the robot count, >= 0",
    ),
    (
        "stale_after_s",
        Kind::Double,
        "seconds of silence before OFFLINE, > 0",
    ),
    (
        "capabilities_depth",
        Kind::Int,
        "depth of the capabilities reader, >= 1 (read-only)",
    ),
    (
        "status_period_s",
        Kind::Double,
        "FleetStatus period in seconds, > 0",
    ),
    (
        "seed",
        Kind::Int,
        "base seed; each task's seed derives from it and the task id",
    ),
    (
        "solver_threads",
        Kind::Int,
        "threads of a solve, 0..=1024 (0: every core); the answer does not depend on it",
    ),
    (
        "solve_budget_ms",
        Kind::Int,
        "wall-time budget of a solve's search in ms, 0..=3600000 (0: the configured iterations); the answer is the best front found by then, the single-objective extremes included",
    ),
    (
        "coverage",
        Kind::Str,
        "coverage mode of requests that leave it to the node: subtasks (every sub-task staffed by its own team) or task (the paper's model)",
    ),
    (
        "exact_time_limit_s",
        Kind::Double,
        "time limit of algorithm exact in seconds, >= 0 (0: none); when reached the answer is the best front found so far",
    ),
    (
        "concurrent_solves",
        Kind::Int,
        "requests solved at once, 0..=1024 (0: as many as solver_threads; 1: one at a time)",
    ),
    (
        "max_queued_requests",
        Kind::Int,
        "requests received and not answered yet, 1..=1000000; one more is REJECTED",
    ),
    (
        "state_dir",
        Kind::Str,
        "directory of the crash-safe journal (\"\": no persistence; read-only)",
    ),
    (
        "markers_rate_hz",
        Kind::Double,
        "most RViz marker updates a second on coalition/markers, in [0, 100] (0: none)",
    ),
    (
        "markers_frame_id",
        Kind::Str,
        "frame_id of the markers (the frame of the robots' positions)",
    ),
];

/// Parameters ROS itself declares on every node (accepted, not ours).
pub const BUILTIN: &[&str] = &["use_sim_time"];

/// The node's parameter values.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// `qmopso`, `nsga2`, `spea2` or `exact`.
    pub algorithm: String,
    /// `scaled` or `paper`.
    pub profile: String,
    /// Population size.
    pub population: i64,
    /// Iterations.
    pub iterations: i64,
    /// PSO inertia.
    pub w: f64,
    /// PSO cognitive weight.
    pub c1: f64,
    /// PSO social weight.
    pub c2: f64,
    /// QMOPSO alpha.
    pub alpha: f64,
    /// QMOPSO beta.
    pub beta: f64,
    /// Default filtering rule.
    pub min_battery: f64,
    /// `W_T`.
    pub feasibility_weight_t: f64,
    /// `W_C`.
    pub feasibility_weight_c: f64,
    /// Default ranking weight of time.
    pub weight_time: f64,
    /// Default ranking weight of cost.
    pub weight_cost: f64,
    /// Default ranking weight of the robot count.
    pub weight_robots: f64,
    /// Staleness limit in seconds.
    pub stale_after_s: f64,
    /// Capabilities reader depth.
    pub capabilities_depth: i64,
    /// FleetStatus period in seconds.
    pub status_period_s: f64,
    /// Base seed.
    pub seed: i64,
    /// Threads of a solve (0: every core).
    pub solver_threads: i64,
    /// Wall-time budget of a solve's search in ms (0: run the iterations).
    pub solve_budget_ms: i64,
    /// Time limit of the exact algorithm, seconds (0: none).
    pub exact_time_limit_s: f64,
    /// Requests solved at once (0: as many as `solver_threads`).
    pub concurrent_solves: i64,
    /// Most requests received and not answered; beyond it a request is
    /// answered `REJECTED`.
    pub max_queued_requests: i64,
    /// Directory of the crash-safe journal (empty: no persistence). See
    /// [`super::journal`].
    pub state_dir: String,
    /// Coverage mode of requests with `COVERAGE_DEFAULT`: `subtasks` or `task`.
    pub coverage: String,
    /// Most marker updates a second (0: no markers).
    pub markers_rate_hz: f64,
    /// `header.frame_id` of the markers.
    pub markers_frame_id: String,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            algorithm: "qmopso".into(),
            profile: "scaled".into(),
            population: 100,
            iterations: 100,
            w: 0.25,
            c1: 0.25,
            c2: 0.5,
            alpha: 0.3,
            beta: 0.7,
            min_battery: 0.4,
            feasibility_weight_t: 0.5,
            feasibility_weight_c: 0.5,
            weight_time: 1.0,
            weight_cost: 0.0,
            weight_robots: 0.0,
            stale_after_s: 5.0,
            capabilities_depth: 10_000,
            status_period_s: 1.0,
            seed: 1,
            solver_threads: 0,
            solve_budget_ms: 0,
            exact_time_limit_s: 10.0,
            concurrent_solves: 0,
            max_queued_requests: 10_000,
            state_dir: String::new(),
            coverage: "subtasks".into(),
            markers_rate_hz: 1.0,
            markers_frame_id: "map".into(),
        }
    }
}

fn kind_of(name: &str) -> Option<Kind> {
    SPECS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, k, _)| *k)
}

/// The other member of a sum-to-1 pair.
fn complement_of(name: &str) -> Option<&'static str> {
    match name {
        "alpha" => Some("beta"),
        "beta" => Some("alpha"),
        "feasibility_weight_t" => Some("feasibility_weight_c"),
        "feasibility_weight_c" => Some("feasibility_weight_t"),
        _ => None,
    }
}

fn type_name(v: &ParameterValue) -> &'static str {
    match v {
        ParameterValue::NotSet => "not set",
        ParameterValue::Boolean(_) => "bool",
        ParameterValue::Integer(_) => "integer",
        ParameterValue::Double(_) => "double",
        ParameterValue::String(_) => "string",
        ParameterValue::ByteArray(_) => "byte array",
        ParameterValue::BooleanArray(_) => "bool array",
        ParameterValue::IntegerArray(_) => "integer array",
        ParameterValue::DoubleArray(_) => "double array",
        ParameterValue::StringArray(_) => "string array",
    }
}

impl Params {
    /// The current value of `name` as a ROS parameter value.
    pub fn get(&self, name: &str) -> Option<ParameterValue> {
        use ParameterValue::{Double as D, Integer as I, String as S};
        Some(match name {
            "algorithm" => S(self.algorithm.clone()),
            "profile" => S(self.profile.clone()),
            "population" => I(self.population),
            "iterations" => I(self.iterations),
            "w" => D(self.w),
            "c1" => D(self.c1),
            "c2" => D(self.c2),
            "alpha" => D(self.alpha),
            "beta" => D(self.beta),
            "min_battery" => D(self.min_battery),
            "feasibility_weight_t" => D(self.feasibility_weight_t),
            "feasibility_weight_c" => D(self.feasibility_weight_c),
            "weight_time" => D(self.weight_time),
            "weight_cost" => D(self.weight_cost),
            "weight_robots" => D(self.weight_robots),
            "stale_after_s" => D(self.stale_after_s),
            "capabilities_depth" => I(self.capabilities_depth),
            "status_period_s" => D(self.status_period_s),
            "seed" => I(self.seed),
            "solver_threads" => I(self.solver_threads),
            "solve_budget_ms" => I(self.solve_budget_ms),
            "exact_time_limit_s" => D(self.exact_time_limit_s),
            "concurrent_solves" => I(self.concurrent_solves),
            "max_queued_requests" => I(self.max_queued_requests),
            "state_dir" => S(self.state_dir.clone()),
            "coverage" => S(self.coverage.clone()),
            "markers_rate_hz" => D(self.markers_rate_hz),
            "markers_frame_id" => S(self.markers_frame_id.clone()),
            _ => return None,
        })
    }

    /// Every parameter with its value, in declaration order.
    pub fn declarations(&self) -> Vec<(&'static str, ParameterValue)> {
        SPECS
            .iter()
            .filter_map(|(n, _, _)| self.get(n).map(|v| (*n, v)))
            .collect()
    }

    /// Sets one parameter, checking its name and type (not its range). An
    /// integer is accepted for a double when `coerce_int` is true.
    pub fn set(
        &mut self,
        name: &str,
        value: &ParameterValue,
        coerce_int: bool,
    ) -> Result<(), ParamError> {
        let kind = kind_of(name).ok_or_else(|| {
            ParamError::new(
                name,
                "unknown parameter (see params/coalition_node.yaml for the list)",
            )
        })?;
        let wrong = || {
            ParamError::new(
                name,
                format!(
                    "must be {}, got {} {value:?}",
                    match kind {
                        Kind::Str => "a string",
                        Kind::Int => "an integer",
                        Kind::Double => "a double",
                    },
                    type_name(value)
                ),
            )
        };
        match (kind, value) {
            (Kind::Str, ParameterValue::String(s)) => {
                let s = s.clone();
                match name {
                    "algorithm" => self.algorithm = s,
                    "state_dir" => self.state_dir = s,
                    "coverage" => self.coverage = s,
                    "markers_frame_id" => self.markers_frame_id = s,
                    _ => self.profile = s,
                }
            }
            (Kind::Int, ParameterValue::Integer(i)) => {
                let i = *i;
                match name {
                    "population" => self.population = i,
                    "iterations" => self.iterations = i,
                    "capabilities_depth" => self.capabilities_depth = i,
                    "solver_threads" => self.solver_threads = i,
                    "solve_budget_ms" => self.solve_budget_ms = i,
                    "concurrent_solves" => self.concurrent_solves = i,
                    "max_queued_requests" => self.max_queued_requests = i,
                    _ => self.seed = i,
                }
            }
            (Kind::Double, ParameterValue::Double(_))
            | (Kind::Double, ParameterValue::Integer(_)) => {
                let x = match value {
                    ParameterValue::Double(d) => *d,
                    ParameterValue::Integer(i) if coerce_int => *i as f64,
                    _ => return Err(wrong()),
                };
                match name {
                    "w" => self.w = x,
                    "c1" => self.c1 = x,
                    "c2" => self.c2 = x,
                    "alpha" => self.alpha = x,
                    "beta" => self.beta = x,
                    "min_battery" => self.min_battery = x,
                    "feasibility_weight_t" => self.feasibility_weight_t = x,
                    "feasibility_weight_c" => self.feasibility_weight_c = x,
                    "weight_time" => self.weight_time = x,
                    "weight_cost" => self.weight_cost = x,
                    "weight_robots" => self.weight_robots = x,
                    "stale_after_s" => self.stale_after_s = x,
                    "markers_rate_hz" => self.markers_rate_hz = x,
                    "exact_time_limit_s" => self.exact_time_limit_s = x,
                    _ => self.status_period_s = x,
                }
            }
            _ => return Err(wrong()),
        }
        Ok(())
    }

    /// Checks every rule; the error names the first parameter that breaks one.
    pub fn check(&self) -> Result<(), ParamError> {
        if !matches!(
            self.algorithm.as_str(),
            "qmopso" | "nsga2" | "spea2" | "exact"
        ) {
            return Err(ParamError::new(
                "algorithm",
                format!(
                    "must be qmopso, nsga2, spea2 or exact, got {:?}",
                    self.algorithm
                ),
            ));
        }
        if !matches!(self.profile.as_str(), "scaled" | "paper") {
            return Err(ParamError::new(
                "profile",
                format!("must be scaled or paper, got {:?}", self.profile),
            ));
        }
        if self.population < 2 {
            return Err(ParamError::new(
                "population",
                format!("must be >= 2, got {}", self.population),
            ));
        }
        if self.iterations < 0 {
            return Err(ParamError::new(
                "iterations",
                format!("must be >= 0, got {}", self.iterations),
            ));
        }
        for (n, x) in [("w", self.w), ("c1", self.c1), ("c2", self.c2)] {
            nonneg(n, x)?;
        }
        for (n, x) in [("alpha", self.alpha), ("beta", self.beta)] {
            if !(x.is_finite() && x > 0.0 && x < 1.0) {
                return Err(ParamError::new(n, format!("must be in (0, 1), got {x}")));
            }
        }
        if (self.alpha + self.beta - 1.0).abs() > SUM_TOL {
            return Err(ParamError::new(
                "alpha",
                format!(
                    "alpha + beta must be 1, got {} + {} = {}",
                    self.alpha,
                    self.beta,
                    self.alpha + self.beta
                ),
            ));
        }
        unit("min_battery", self.min_battery)?;
        unit("feasibility_weight_t", self.feasibility_weight_t)?;
        unit("feasibility_weight_c", self.feasibility_weight_c)?;
        if (self.feasibility_weight_t + self.feasibility_weight_c - 1.0).abs() > SUM_TOL {
            return Err(ParamError::new(
                "feasibility_weight_t",
                format!(
                    "feasibility_weight_t + feasibility_weight_c must be 1, got {} + {}",
                    self.feasibility_weight_t, self.feasibility_weight_c
                ),
            ));
        }
        nonneg("weight_time", self.weight_time)?;
        nonneg("weight_cost", self.weight_cost)?;
        nonneg("weight_robots", self.weight_robots)?;
        if self.weight_time + self.weight_cost + self.weight_robots <= 0.0 {
            return Err(ParamError::new(
                "weight_time",
                "weight_time, weight_cost and weight_robots must not all be 0",
            ));
        }
        positive("stale_after_s", self.stale_after_s)?;
        if !(0..=3_600_000).contains(&self.solve_budget_ms) {
            return Err(ParamError::new(
                "solve_budget_ms",
                format!("must be in 0..=3600000, got {}", self.solve_budget_ms),
            ));
        }
        if !(0.0..1e9).contains(&self.exact_time_limit_s) {
            return Err(ParamError::new(
                "exact_time_limit_s",
                format!(
                    "must be in [0, 1e9) seconds (0: no limit), got {}",
                    self.exact_time_limit_s
                ),
            ));
        }
        if !(0..=1024).contains(&self.solver_threads) {
            return Err(ParamError::new(
                "solver_threads",
                format!("must be in 0..=1024, got {}", self.solver_threads),
            ));
        }
        if !(0..=1024).contains(&self.concurrent_solves) {
            return Err(ParamError::new(
                "concurrent_solves",
                format!("must be in 0..=1024, got {}", self.concurrent_solves),
            ));
        }
        if !(1..=1_000_000).contains(&self.max_queued_requests) {
            return Err(ParamError::new(
                "max_queued_requests",
                format!("must be in 1..=1000000, got {}", self.max_queued_requests),
            ));
        }
        if !(1..=i64::from(i32::MAX)).contains(&self.capabilities_depth) {
            return Err(ParamError::new(
                "capabilities_depth",
                format!(
                    "must be in 1..={}, got {}",
                    i32::MAX,
                    self.capabilities_depth
                ),
            ));
        }
        positive("status_period_s", self.status_period_s)?;
        if !matches!(self.coverage.as_str(), "subtasks" | "task") {
            return Err(ParamError::new(
                "coverage",
                format!("must be subtasks or task, got {:?}", self.coverage),
            ));
        }
        if !(self.markers_rate_hz.is_finite() && (0.0..=100.0).contains(&self.markers_rate_hz)) {
            return Err(ParamError::new(
                "markers_rate_hz",
                format!("must be in [0, 100], got {}", self.markers_rate_hz),
            ));
        }
        if self.markers_frame_id.is_empty()
            || self.markers_frame_id.chars().any(char::is_whitespace)
        {
            return Err(ParamError::new(
                "markers_frame_id",
                format!(
                    "must be a non-empty frame name without spaces, got {:?}",
                    self.markers_frame_id
                ),
            ));
        }
        if self.state_dir.contains('\0') {
            return Err(ParamError::new(
                "state_dir",
                "must be a directory path (it contains a NUL character)",
            ));
        }
        Ok(())
    }

    /// The values after a set of `name` at run time (through the parameter
    /// services): type-checked (no integer for a double, as ROS), the pair
    /// complement derived, every rule checked. `self` is unchanged.
    pub fn updated(&self, name: &str, value: &ParameterValue) -> Result<Params, ParamError> {
        if BUILTIN.contains(&name) {
            return Ok(self.clone());
        }
        if matches!(name, "capabilities_depth" | "state_dir")
            && self.get(name).as_ref() != Some(value)
        {
            return Err(ParamError::new(
                name,
                "is read-only once the node runs (set it in the parameter file or with -p)",
            ));
        }
        let mut next = self.clone();
        next.set(name, value, false)?;
        next.complete_pair(name);
        next.check()?;
        Ok(next)
    }

    /// After `name` was set alone: if it has a partner and the pair does not
    /// sum to 1, sets the partner to the complement.
    fn complete_pair(&mut self, name: &str) {
        match name {
            "alpha" if (self.alpha + self.beta - 1.0).abs() > SUM_TOL => {
                self.beta = 1.0 - self.alpha
            }
            "beta" if (self.alpha + self.beta - 1.0).abs() > SUM_TOL => {
                self.alpha = 1.0 - self.beta
            }
            "feasibility_weight_t"
                if (self.feasibility_weight_t + self.feasibility_weight_c - 1.0).abs()
                    > SUM_TOL =>
            {
                self.feasibility_weight_c = 1.0 - self.feasibility_weight_t
            }
            "feasibility_weight_c"
                if (self.feasibility_weight_t + self.feasibility_weight_c - 1.0).abs()
                    > SUM_TOL =>
            {
                self.feasibility_weight_t = 1.0 - self.feasibility_weight_c
            }
            _ => {}
        }
    }

    /// The names whose values differ between `self` and `other`.
    pub fn changed(&self, other: &Params) -> Vec<&'static str> {
        SPECS
            .iter()
            .map(|(n, _, _)| *n)
            .filter(|n| self.get(n) != other.get(n))
            .collect()
    }
}

fn nonneg(name: &str, x: f64) -> Result<(), ParamError> {
    if !(x.is_finite() && x >= 0.0) {
        return Err(ParamError::new(
            name,
            format!("must be a finite number >= 0, got {x}"),
        ));
    }
    Ok(())
}

fn positive(name: &str, x: f64) -> Result<(), ParamError> {
    if !(x.is_finite() && x > 0.0) {
        return Err(ParamError::new(
            name,
            format!("must be a finite number > 0, got {x}"),
        ));
    }
    Ok(())
}

fn unit(name: &str, x: f64) -> Result<(), ParamError> {
    if !(x.is_finite() && (0.0..=1.0).contains(&x)) {
        return Err(ParamError::new(name, format!("must be in [0, 1], got {x}")));
    }
    Ok(())
}

/// Does a parameter-file key select the node `/ns/name`?
pub fn key_matches(key: &str, namespace: &str, name: &str) -> bool {
    let fqn = super::names::fully_qualified(namespace, name);
    if key == "/**" || key == "**" {
        return true;
    }
    if !key.starts_with('/') {
        // a bare node name: that node in any namespace
        return key == name;
    }
    let pat: Vec<&str> = key.trim_start_matches('/').split('/').collect();
    let toks: Vec<&str> = fqn.trim_start_matches('/').split('/').collect();
    glob(&pat, &toks)
}

fn glob(pat: &[&str], toks: &[&str]) -> bool {
    match pat.split_first() {
        None => toks.is_empty(),
        Some((&"**", rest)) => (0..=toks.len()).any(|k| glob(rest, &toks[k..])),
        Some((p, rest)) => match toks.split_first() {
            None => false,
            Some((t, trest)) => (*p == "*" || p == t) && glob(rest, trest),
        },
    }
}

/// The `(name, value)` pairs a parameter file gives the node `/ns/name`, in
/// file order. `source` names the file in errors.
pub fn parse_params_file(
    text: &str,
    source: &str,
    namespace: &str,
    name: &str,
) -> Result<Vec<(String, ParameterValue)>, ParamError> {
    let file_err = |m: String| ParamError::file_error(source, m);
    let docs = YamlLoader::load_from_str(text).map_err(|e| file_err(format!("bad YAML: {e}")))?;
    let mut out = Vec::new();
    for doc in &docs {
        let Yaml::Hash(top) = doc else {
            if matches!(doc, Yaml::Null) {
                continue;
            }
            return Err(file_err(
                "the top level must be a mapping of node names".into(),
            ));
        };
        for (k, v) in top {
            let Some(key) = k.as_str() else {
                return Err(file_err(format!("node key {k:?} is not a string")));
            };
            if !key_matches(key, namespace, name) {
                continue;
            }
            let Yaml::Hash(section) = v else {
                return Err(file_err(format!("section {key:?} must be a mapping")));
            };
            for (sk, sv) in section {
                if sk.as_str() != Some("ros__parameters") {
                    return Err(file_err(format!(
                        "section {key:?}: expected only ros__parameters, got {sk:?}"
                    )));
                }
                let Yaml::Hash(params) = sv else {
                    if matches!(sv, Yaml::Null) {
                        continue;
                    }
                    return Err(file_err(format!(
                        "section {key:?}: ros__parameters must be a mapping"
                    )));
                };
                flatten("", params, source, &mut out)?;
            }
        }
    }
    Ok(out)
}

/// Nested mappings become dotted names, as in ROS.
fn flatten(
    prefix: &str,
    map: &yaml_rust2::yaml::Hash,
    source: &str,
    out: &mut Vec<(String, ParameterValue)>,
) -> Result<(), ParamError> {
    for (k, v) in map {
        let key = match k {
            Yaml::String(s) => s.clone(),
            Yaml::Integer(i) => i.to_string(),
            Yaml::Boolean(b) => b.to_string(),
            other => {
                return Err(ParamError::file_error(
                    source,
                    format!("bad parameter name {other:?}"),
                ))
            }
        };
        let full = if prefix.is_empty() {
            key
        } else {
            format!("{prefix}.{key}")
        };
        match v {
            Yaml::Hash(inner) => flatten(&full, inner, source, out)?,
            other => {
                let value = yaml_to_value(other)
                    .map_err(|m| ParamError::new(&full, m).with_source(source))?;
                out.push((full, value));
            }
        }
    }
    Ok(())
}

/// Start-up values: defaults, then the files, then the `-p` values; every rule
/// checked. `files` are `(path, text)` pairs.
pub fn load(
    files: &[(String, String)],
    cli: &[(String, ParameterValue)],
    namespace: &str,
    name: &str,
) -> Result<Params, ParamError> {
    let mut p = Params::default();
    let mut given: HashSet<String> = HashSet::new();
    let mut apply = |p: &mut Params, n: &str, v: &ParameterValue, src: &str| {
        if BUILTIN.contains(&n) {
            return Ok(());
        }
        p.set(n, v, true).map_err(|e| e.with_source(src))?;
        given.insert(n.to_string());
        Ok::<(), ParamError>(())
    };
    for (path, text) in files {
        let src = format!("params file {path}");
        for (n, v) in parse_params_file(text, path, namespace, name)? {
            apply(&mut p, &n, &v, &src)?;
        }
    }
    for (n, v) in cli {
        apply(&mut p, n, v, "-p")?;
    }
    for n in [
        "alpha",
        "feasibility_weight_t",
        "beta",
        "feasibility_weight_c",
    ] {
        if let Some(partner) = complement_of(n) {
            if given.contains(n) && !given.contains(partner) {
                p.complete_pair(n);
            }
        }
    }
    p.check()?;
    Ok(p)
}

/// Reads the files named on the command line.
pub fn read_files(paths: &[std::path::PathBuf]) -> Result<Vec<(String, String)>, ParamError> {
    paths
        .iter()
        .map(|p| {
            let shown = p.display().to_string();
            std::fs::read_to_string(Path::new(p))
                .map(|t| (shown.clone(), t))
                .map_err(|e| ParamError::file_error(&shown, format!("cannot be read: {e}")))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ParameterValue as V;

    #[test]
    fn defaults_are_valid_and_match_the_yaml_file() {
        Params::default().check().unwrap();
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/params/coalition_node.yaml");
        let text = std::fs::read_to_string(path).unwrap();
        let vals = parse_params_file(&text, path, "/", "coalition_node").unwrap();
        let names: Vec<&str> = vals.iter().map(|(n, _)| n.as_str()).collect();
        let all: Vec<&str> = SPECS.iter().map(|(n, _, _)| *n).collect();
        assert_eq!(names, all, "the file lists every parameter, in order");
        let p = load(&[(path.into(), text)], &[], "/", "coalition_node").unwrap();
        assert_eq!(p, Params::default(), "the file holds the defaults");
    }

    #[test]
    fn get_set_every_parameter() {
        let mut p = Params::default();
        for (name, kind, _) in SPECS {
            let v = p.get(name).unwrap();
            p.set(name, &v, false).unwrap();
            let wrong = match kind {
                Kind::Str => V::Integer(1),
                Kind::Int => V::Double(1.5),
                Kind::Double => V::String("x".into()),
            };
            let e = p.set(name, &wrong, true).unwrap_err();
            assert_eq!(e.name, *name);
        }
        assert_eq!(p, Params::default());
        assert_eq!(p.declarations().len(), SPECS.len());
        assert!(p
            .set("nope", &V::Integer(1), true)
            .unwrap_err()
            .to_string()
            .contains("nope"));
    }

    #[test]
    fn rules_name_the_parameter() {
        let bad = |name: &str, v: V| {
            let mut p = Params::default();
            p.set(name, &v, true).unwrap();
            p.check().unwrap_err().name
        };
        assert_eq!(bad("algorithm", V::String("ga".into())), "algorithm");
        assert_eq!(bad("profile", V::String("fast".into())), "profile");
        assert_eq!(bad("population", V::Integer(1)), "population");
        assert_eq!(bad("solver_threads", V::Integer(-1)), "solver_threads");
        assert_eq!(bad("solver_threads", V::Integer(1025)), "solver_threads");
        assert_eq!(
            bad("exact_time_limit_s", V::Double(-1.0)),
            "exact_time_limit_s"
        );
        assert_eq!(
            bad("exact_time_limit_s", V::Double(f64::NAN)),
            "exact_time_limit_s"
        );
        assert_eq!(
            bad("concurrent_solves", V::Integer(-1)),
            "concurrent_solves"
        );
        assert_eq!(
            bad("max_queued_requests", V::Integer(0)),
            "max_queued_requests"
        );
        assert_eq!(bad("iterations", V::Integer(-1)), "iterations");
        assert_eq!(bad("w", V::Double(-0.1)), "w");
        assert_eq!(bad("c2", V::Double(f64::NAN)), "c2");
        assert_eq!(bad("alpha", V::Double(0.0)), "alpha");
        assert_eq!(bad("beta", V::Double(1.0)), "beta");
        assert_eq!(bad("alpha", V::Double(0.4)), "alpha", "sum rule");
        assert_eq!(bad("min_battery", V::Double(1.1)), "min_battery");
        assert_eq!(
            bad("feasibility_weight_c", V::Double(0.6)),
            "feasibility_weight_t"
        );
        assert_eq!(bad("weight_cost", V::Double(-1.0)), "weight_cost");
        assert_eq!(
            bad("weight_time", V::Double(0.0)),
            "weight_time",
            "all zero"
        );
        assert_eq!(bad("stale_after_s", V::Double(0.0)), "stale_after_s");
        assert_eq!(
            bad("capabilities_depth", V::Integer(0)),
            "capabilities_depth"
        );
        assert_eq!(bad("status_period_s", V::Double(-1.0)), "status_period_s");
        assert_eq!(bad("state_dir", V::String("a\0b".into())), "state_dir");
        let mut p = Params::default();
        p.set("iterations", &V::Integer(0), true).unwrap();
        p.set("seed", &V::Integer(-7), true).unwrap();
        p.check().unwrap();
    }

    #[test]
    fn load_order_and_errors() {
        let f1 = "coalition_node:\n  ros__parameters:\n    population: 20\n    algorithm: nsga2\n"
            .to_string();
        let f2 = "/**:\n  ros__parameters:\n    population: 30\n    stale_after_s: 7\nother_node:\n  ros__parameters:\n    bogus: 1\n".to_string();
        let p = load(
            &[("a".into(), f1.clone()), ("b".into(), f2.clone())],
            &[("iterations".into(), V::Integer(5))],
            "/",
            "coalition_node",
        )
        .unwrap();
        assert_eq!(p.population, 30, "later file wins");
        assert_eq!(p.algorithm, "nsga2");
        assert_eq!(p.stale_after_s, 7.0, "integer accepted for a double");
        assert_eq!(p.iterations, 5);
        let p = load(
            &[("a".into(), f1.clone())],
            &[("population".into(), V::Integer(40))],
            "/",
            "coalition_node",
        )
        .unwrap();
        assert_eq!(p.population, 40, "-p wins over files");
        // unknown and ill-typed parameters stop start-up, naming them
        let bad = "coalition_node:\n  ros__parameters:\n    populaton: 20\n".to_string();
        let e = load(&[("f.yaml".into(), bad)], &[], "/", "coalition_node").unwrap_err();
        assert_eq!(e.name, "populaton");
        assert!(e.to_string().contains("f.yaml"), "{e}");
        let e = load(
            &[],
            &[("population".into(), V::String("many".into()))],
            "/",
            "coalition_node",
        )
        .unwrap_err();
        assert_eq!(e.name, "population");
        let e = load(
            &[],
            &[("population".into(), V::Double(10.0))],
            "/",
            "coalition_node",
        )
        .unwrap_err();
        assert_eq!(e.name, "population");
        let e = load(
            &[],
            &[("min_battery".into(), V::Double(2.0))],
            "/",
            "coalition_node",
        )
        .unwrap_err();
        assert_eq!(e.name, "min_battery");
        // nested keys become dotted names, unknown to this node
        let nested = "/**:\n  ros__parameters:\n    qos:\n      depth: 3\n".to_string();
        let e = load(&[("n".into(), nested)], &[], "/", "coalition_node").unwrap_err();
        assert_eq!(e.name, "qos.depth");
        let e = load(&[("bad".into(), "a: [".into())], &[], "/", "coalition_node").unwrap_err();
        assert_eq!(e.name, "bad");
        // use_sim_time is accepted
        load(
            &[],
            &[("use_sim_time".into(), V::Boolean(false))],
            "/",
            "coalition_node",
        )
        .unwrap();
    }

    #[test]
    fn pairs_complete_when_one_is_given() {
        let p = load(&[], &[("alpha".into(), V::Double(0.4))], "/", "n").unwrap();
        assert!((p.beta - 0.6).abs() < 1e-12);
        let p = load(
            &[],
            &[("feasibility_weight_c".into(), V::Double(0.25))],
            "/",
            "n",
        )
        .unwrap();
        assert!((p.feasibility_weight_t - 0.75).abs() < 1e-12);
        let e = load(
            &[],
            &[
                ("alpha".into(), V::Double(0.4)),
                ("beta".into(), V::Double(0.7)),
            ],
            "/",
            "n",
        )
        .unwrap_err();
        assert_eq!(e.name, "alpha");
        load(
            &[],
            &[
                ("alpha".into(), V::Double(0.4)),
                ("beta".into(), V::Double(0.6)),
            ],
            "/",
            "n",
        )
        .unwrap();
    }

    #[test]
    fn runtime_updates() {
        let p = Params::default();
        let q = p.updated("alpha", &V::Double(0.2)).unwrap();
        assert!((q.beta - 0.8).abs() < 1e-12);
        assert_eq!(q.changed(&p), vec!["alpha", "beta"]);
        // the mirrored set of the partner changes nothing more
        let r = q.updated("beta", &V::Double(q.beta)).unwrap();
        assert_eq!(r, q);
        assert_eq!(
            p.updated("alpha", &V::Double(1.0)).unwrap_err().name,
            "alpha"
        );
        assert_eq!(
            p.updated("w", &V::Integer(1)).unwrap_err().name,
            "w",
            "no coercion at run time"
        );
        assert_eq!(
            p.updated("capabilities_depth", &V::Integer(5))
                .unwrap_err()
                .name,
            "capabilities_depth"
        );
        assert!(p.updated("capabilities_depth", &V::Integer(10_000)).is_ok());
        assert_eq!(
            p.updated("state_dir", &V::String("/tmp/x".into()))
                .unwrap_err()
                .name,
            "state_dir"
        );
        assert_eq!(
            p.updated("weight_time", &V::Double(0.0)).unwrap_err().name,
            "weight_time"
        );
        let q = p.updated("weight_cost", &V::Double(1.0)).unwrap();
        q.updated("weight_time", &V::Double(0.0)).unwrap();
        assert_eq!(p.updated("use_sim_time", &V::Boolean(true)).unwrap(), p);
        assert_eq!(
            p.updated("stale_after_s", &V::Double(2.5))
                .unwrap()
                .stale_after_s,
            2.5
        );
    }

    #[test]
    fn key_matching() {
        assert!(key_matches("/**", "/team1", "coalition_node"));
        assert!(key_matches("**", "/", "coalition_node"));
        assert!(key_matches("coalition_node", "/team1", "coalition_node"));
        assert!(!key_matches("other", "/", "coalition_node"));
        assert!(key_matches("/coalition_node", "/", "coalition_node"));
        assert!(!key_matches("/coalition_node", "/team1", "coalition_node"));
        assert!(key_matches(
            "/team1/coalition_node",
            "/team1",
            "coalition_node"
        ));
        assert!(key_matches("/*/coalition_node", "/team1", "coalition_node"));
        assert!(!key_matches("/*/coalition_node", "/", "coalition_node"));
        assert!(key_matches("/**/coalition_node", "/", "coalition_node"));
        assert!(key_matches("/**/coalition_node", "/a/b", "coalition_node"));
        assert!(key_matches("/team1/*", "/team1", "planner"));
    }
}
