//! The node's parameters, declared once: name, type, default, range,
//! description and read-only flag of each in one table (the `parameters!` macro),
//! from which the typed [`Params`], the defaults, the rules, the parameter
//! file reading and (in [`crate::ros`]) the `-p` values, the descriptors and
//! the parameter services all derive. Nothing here knows ROS: values are
//! [`Value`]s, converted to and from `ParameterValue` in `crate::ros::param_values`.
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
//! An unknown parameter, a value of the wrong type, or a name that is not one
//! of an enumerated parameter's values (`algorithm: foo`), in a matching
//! section or on the command line, stops start-up with an error naming the
//! parameter (and the allowed values). An integer is accepted for a double
//! parameter (`stale_after_s: 5`).
//!
//! # Rules
//!
//! Each parameter's [`Range`], then the rules across parameters (see
//! [`Params::check`]). Two pairs must sum to 1: `alpha + beta` and
//! `feasibility_weight_t + feasibility_weight_c`. When only one of a pair is
//! given (in a file, with `-p`, or by a set through the parameter services) the
//! other becomes its complement, so `ros2 param set /coalition_node alpha 0.4`
//! works; when both are given at start-up they must sum to 1. The read-only
//! parameters (`capabilities_depth`, `state_dir`) apply at start-up only.
use std::collections::HashSet;
use std::fmt;
use std::str::FromStr;

use yaml_rust2::{Yaml, YamlLoader};

use crate::core::model::Coverage;
use crate::core::solve::{Algorithm, Profile};

/// Tolerance of the sum-to-1 rules.
pub const SUM_TOL: f64 = 1e-9;

/// Parameters ROS itself declares on every node (accepted, not ours).
pub const BUILTIN: &[&str] = &["use_sim_time"];

const MAX_F: f64 = f64::MAX;
const MAX_I: i64 = i64::MAX;

/// A parameter value, as in `rcl_interfaces` (the variants, and so the
/// `Debug` text in messages, are those of ros2-client's `ParameterValue`).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    NotSet,
    Boolean(bool),
    Integer(i64),
    Double(f64),
    String(String),
    ByteArray(Vec<u8>),
    BooleanArray(Vec<bool>),
    IntegerArray(Vec<i64>),
    DoubleArray(Vec<f64>),
    StringArray(Vec<String>),
}

impl Value {
    fn type_name(&self) -> &'static str {
        match self {
            Value::NotSet => "not set",
            Value::Boolean(_) => "bool",
            Value::Integer(_) => "integer",
            Value::Double(_) => "double",
            Value::String(_) => "string",
            Value::ByteArray(_) => "byte array",
            Value::BooleanArray(_) => "bool array",
            Value::IntegerArray(_) => "integer array",
            Value::DoubleArray(_) => "double array",
            Value::StringArray(_) => "string array",
        }
    }
}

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
    /// One of these strings (an enumerated parameter).
    Choice(&'static [&'static str]),
    /// An integer.
    Int,
    /// A double.
    Double,
    /// A boolean.
    Bool,
}

impl Kind {
    fn article(self) -> &'static str {
        match self {
            Kind::Str | Kind::Choice(_) => "a string",
            Kind::Int => "an integer",
            Kind::Double => "a double",
            Kind::Bool => "a boolean",
        }
    }
}

/// The values a parameter may take beyond its type. Numeric ranges are what
/// `ros2 param describe` shows (closed, as in `rcl_interfaces`; a bound the
/// node does not have is the type's largest value).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// Any value of the type.
    Any,
    /// An integer in `[min, max]`.
    Int(i64, i64),
    /// A finite double between two bounds.
    Float(Floats),
    /// A non-empty name without whitespace (a frame id).
    Name,
    /// A path (no NUL character).
    Path,
}

/// The bounds of a finite double (`max` [`f64::MAX`]: none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floats {
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// `min` itself is excluded.
    pub open_min: bool,
    /// `max` itself is excluded.
    pub open_max: bool,
}

const fn floats(min: f64, max: f64, open_min: bool, open_max: bool) -> Range {
    Range::Float(Floats {
        min,
        max,
        open_min,
        open_max,
    })
}

/// `x >= min`, finite.
const fn at_least(min: f64) -> Range {
    floats(min, MAX_F, false, false)
}

/// `x > min`, finite.
const fn above(min: f64) -> Range {
    floats(min, MAX_F, true, false)
}

/// A bound as the messages write it (`1e9`, `0.5`).
fn bound(x: f64) -> String {
    if x.abs() >= 1e6 {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

impl Range {
    /// Checks `value` (of the parameter's type) against the range.
    fn check(&self, name: &str, value: &Value) -> Result<(), ParamError> {
        let bad = |rule: String, got: String| {
            Err(ParamError::new(name, format!("must be {rule}, got {got}")))
        };
        match (*self, value) {
            (Range::Int(min, max), Value::Integer(i)) if !(min..=max).contains(i) => match max {
                MAX_I => bad(format!(">= {min}"), i.to_string()),
                _ => bad(format!("in {min}..={max}"), i.to_string()),
            },
            (Range::Float(f), Value::Double(x)) if !f.holds(*x) => bad(f.rule(), x.to_string()),
            (Range::Name, Value::String(s))
                if s.is_empty() || s.chars().any(char::is_whitespace) =>
            {
                bad(
                    "a non-empty frame name without spaces".into(),
                    format!("{s:?}"),
                )
            }
            (Range::Path, Value::String(s)) if s.contains('\0') => Err(ParamError::new(
                name,
                "must be a directory path (it contains a NUL character)",
            )),
            _ => Ok(()),
        }
    }
}

impl Floats {
    fn holds(&self, x: f64) -> bool {
        let low = if self.open_min {
            x > self.min
        } else {
            x >= self.min
        };
        let high = if self.open_max {
            x < self.max
        } else {
            x <= self.max
        };
        x.is_finite() && low && high
    }

    fn rule(&self) -> String {
        if self.max == MAX_F {
            let op = if self.open_min { ">" } else { ">=" };
            return format!("a finite number {op} {}", bound(self.min));
        }
        let l = if self.open_min { '(' } else { '[' };
        let r = if self.open_max { ')' } else { ']' };
        format!("in {l}{}, {}{r}", bound(self.min), bound(self.max))
    }
}

/// One parameter as declared in [`SPECS`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spec {
    /// Parameter name.
    pub name: &'static str,
    /// Its type.
    pub kind: Kind,
    /// The values it may take.
    pub range: Range,
    /// Only applies at start-up (refused by `ros2 param set`).
    pub read_only: bool,
    /// What it does (the first line of `ros2 param describe`).
    pub description: &'static str,
    /// Rules beyond the type and range, in words ("" when they say it all).
    pub constraints: &'static str,
}

/// The declaration of `name`, if it is one of the node's parameters.
pub fn spec(name: &str) -> Option<&'static Spec> {
    SPECS.iter().find(|s| s.name == name)
}

/// A type a parameter can have.
pub trait Typed: Sized {
    /// The parameter type.
    const KIND: Kind;
    /// As a value.
    fn to_value(&self) -> Value;
    /// From a value of parameter `name` (an integer accepted for a double
    /// when `coerce_int`).
    fn from_value(name: &str, v: &Value, coerce_int: bool) -> Result<Self, ParamError>;
}

fn wrong_type(name: &str, kind: Kind, v: &Value) -> ParamError {
    let (article, ty) = (kind.article(), v.type_name());
    ParamError::new(name, format!("must be {article}, got {ty} {v:?}"))
}

impl Typed for i64 {
    const KIND: Kind = Kind::Int;
    fn to_value(&self) -> Value {
        Value::Integer(*self)
    }
    fn from_value(name: &str, v: &Value, _: bool) -> Result<i64, ParamError> {
        match v {
            Value::Integer(i) => Ok(*i),
            _ => Err(wrong_type(name, Self::KIND, v)),
        }
    }
}

impl Typed for f64 {
    const KIND: Kind = Kind::Double;
    fn to_value(&self) -> Value {
        Value::Double(*self)
    }
    fn from_value(name: &str, v: &Value, coerce_int: bool) -> Result<f64, ParamError> {
        match v {
            Value::Double(x) => Ok(*x),
            Value::Integer(i) if coerce_int => Ok(*i as f64),
            _ => Err(wrong_type(name, Self::KIND, v)),
        }
    }
}

impl Typed for bool {
    const KIND: Kind = Kind::Bool;
    fn to_value(&self) -> Value {
        Value::Boolean(*self)
    }
    fn from_value(name: &str, v: &Value, _: bool) -> Result<bool, ParamError> {
        match v {
            Value::Boolean(b) => Ok(*b),
            _ => Err(wrong_type(name, Self::KIND, v)),
        }
    }
}

impl Typed for String {
    const KIND: Kind = Kind::Str;
    fn to_value(&self) -> Value {
        Value::String(self.clone())
    }
    fn from_value(name: &str, v: &Value, _: bool) -> Result<String, ParamError> {
        match v {
            Value::String(s) => Ok(s.clone()),
            _ => Err(wrong_type(name, Self::KIND, v)),
        }
    }
}

/// An enumerated parameter type: its values by name (written and parsed
/// with its `Display` and `FromStr`).
pub trait Choice: FromStr + fmt::Display {
    /// Every value's name, in the order messages list them.
    const NAMES: &'static [&'static str];
}

impl Choice for Algorithm {
    const NAMES: &'static [&'static str] = &["qmopso", "nsga2", "spea2", "exact"];
}

impl Choice for Profile {
    const NAMES: &'static [&'static str] = &["scaled", "paper"];
}

impl Choice for Coverage {
    const NAMES: &'static [&'static str] = &["subtasks", "task"];
}

/// `a, b or c`.
fn one_of(names: &[&str]) -> String {
    match names.split_last() {
        Some((last, [])) => last.to_string(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

impl<T: Choice> Typed for T {
    const KIND: Kind = Kind::Choice(T::NAMES);
    fn to_value(&self) -> Value {
        Value::String(self.to_string())
    }
    fn from_value(name: &str, v: &Value, _: bool) -> Result<T, ParamError> {
        let Value::String(s) = v else {
            return Err(wrong_type(name, Self::KIND, v));
        };
        s.parse()
            .map_err(|_| ParamError::new(name, format!("must be {}, got {s:?}", one_of(T::NAMES))))
    }
}

/// Declares the parameters: each line gives the name, type, default, range,
/// `rw` or `ro` (read-only), description and further rules in words. It
/// makes [`Params`] (the description is the field's doc), its `Default`,
/// [`SPECS`], and [`Params::value`] / [`Params::set`] by name.
macro_rules! parameters {
    ($($name:ident: $ty:ty = $default:expr, $range:expr, $access:ident, $doc:literal, $rules:expr;)+) => {
        /// The node's parameter values (one field per entry of [`SPECS`]).
        #[derive(Debug, Clone, PartialEq)]
        pub struct Params {
            $(#[doc = $doc] pub $name: $ty,)+
        }

        impl Default for Params {
            fn default() -> Self {
                Params { $($name: $default.into(),)+ }
            }
        }

        /// Every parameter, in declaration order (the order of the parameter file).
        pub const SPECS: &[Spec] = &[$(Spec {
            name: stringify!($name),
            kind: <$ty as Typed>::KIND,
            range: $range,
            read_only: parameters!(@ro $access),
            description: $doc,
            constraints: $rules,
        },)+];

        impl Params {
            /// The current value of `name`, if it is a parameter.
            pub fn value(&self, name: &str) -> Option<Value> {
                match name {
                    $(stringify!($name) => Some(self.$name.to_value()),)+
                    _ => None,
                }
            }

            /// Sets one parameter, checking its name and type (not its range).
            /// An integer is accepted for a double when `coerce_int` is true.
            pub fn set(&mut self, name: &str, value: &Value, coerce_int: bool) -> Result<(), ParamError> {
                match name {
                    $(stringify!($name) => self.$name = Typed::from_value(name, value, coerce_int)?,)+
                    _ => return Err(ParamError::new(name, "unknown parameter (see params/coalition_node.yaml for the list)")),
                }
                Ok(())
            }
        }
    };
    (@ro ro) => { true };
    (@ro rw) => { false };
}

const WEIGHTS: &str = "finite; weight_time, weight_cost and weight_robots not all 0; used when a request's weights are all 0";
const FEASIBILITY: &str =
    "feasibility_weight_t + feasibility_weight_c = 1 (setting one alone sets the other)";

parameters! {
    algorithm: Algorithm = Algorithm::Qmopso, Range::Any, rw,
        "search algorithm: qmopso, nsga2, spea2 or exact", "";
    profile: Profile = Profile::Scaled, Range::Any, rw, "QMOPSO profile: scaled or paper", "";
    population: i64 = 100, Range::Int(2, MAX_I), rw, "population (swarm) size, >= 2", "";
    iterations: i64 = 100, Range::Int(0, MAX_I), rw, "iterations after the initial population, >= 0", "";
    w: f64 = 0.25, at_least(0.0), rw, "PSO inertia, >= 0", "finite";
    c1: f64 = 0.25, at_least(0.0), rw, "PSO cognitive weight, >= 0", "finite";
    c2: f64 = 0.5, at_least(0.0), rw, "PSO social weight, >= 0", "finite";
    alpha: f64 = 0.3, floats(0.0, 1.0, true, true), rw,
        "QMOPSO alpha, in (0, 1), alpha + beta = 1",
        "strictly between 0 and 1; alpha + beta = 1 (setting alpha alone sets beta to 1 - alpha)";
    beta: f64 = 0.7, floats(0.0, 1.0, true, true), rw,
        "QMOPSO beta, in (0, 1), alpha + beta = 1",
        "strictly between 0 and 1; alpha + beta = 1 (setting beta alone sets alpha to 1 - beta)";
    min_battery: f64 = 0.4, floats(0.0, 1.0, false, false), rw,
        "default filtering rule, in [0, 1]", "used when a request's min_battery is negative";
    feasibility_weight_t: f64 = 0.5, floats(0.0, 1.0, false, false), rw,
        "W_T, in [0, 1], W_T + W_C = 1", FEASIBILITY;
    feasibility_weight_c: f64 = 0.5, floats(0.0, 1.0, false, false), rw,
        "W_C, in [0, 1], W_T + W_C = 1", FEASIBILITY;
    weight_time: f64 = 1.0, at_least(0.0), rw, "default PROMETHEE II weight of time, >= 0", WEIGHTS;
    weight_cost: f64 = 0.0, at_least(0.0), rw, "default PROMETHEE II weight of cost, >= 0", WEIGHTS;
    weight_robots: f64 = 0.0, at_least(0.0), rw,
        "default PROMETHEE II weight of the robot count, >= 0", WEIGHTS;
    stale_after_s: f64 = 5.0, above(0.0), rw, "seconds of silence before OFFLINE, > 0", "finite, > 0";
    capabilities_depth: i64 = 10_000, Range::Int(1, i32::MAX as i64), ro,
        "depth of the capabilities reader, >= 1 (read-only)",
        "applies at start-up (parameter file or -p)";
    status_period_s: f64 = 1.0, above(0.0), rw, "FleetStatus period in seconds, > 0", "finite, > 0";
    seed: i64 = 1, Range::Any, rw,
        "base seed; each task's seed derives from it and the task id",
        "each task's seed is derived from it and the task id";
    solver_threads: i64 = 0, Range::Int(0, 1024), rw,
        "threads of a solve, 0..=1024 (0: every core); the answer does not depend on it",
        "0: every core; the answer does not depend on it";
    solve_budget_ms: i64 = 0, Range::Int(0, 3_600_000), rw,
        "wall-time budget of a solve's search in ms, 0..=3600000 (0: the configured iterations); the answer is the best front found by then, the single-objective extremes included",
        "0: the configured iterations; otherwise the search stops at the budget and answers with its best front (the single-objective extremes seeded first are always in it)";
    coverage: Coverage = Coverage::Subtasks, Range::Any, rw,
        "coverage mode of requests that leave it to the node: subtasks (every sub-task staffed by its own team) or task (the paper's model)",
        "applies to requests whose coverage field is COVERAGE_DEFAULT (0)";
    exact_time_limit_s: f64 = 10.0, floats(0.0, 1e9, false, true), rw,
        "time limit of algorithm exact in seconds, >= 0 (0: none); when reached the answer is the best front found so far",
        "0: no limit; algorithm exact answers with the best front found so far when it is reached";
    concurrent_solves: i64 = 0, Range::Int(0, 1024), rw,
        "requests solved at once, 0..=1024 (0: as many as solver_threads; 1: one at a time)",
        "requests solved at once (0: as many as solver_threads; 1: one at a time)";
    plan_together: bool = true, Range::Any, rw,
        "plan the requests pending together as one wave (false: each alone, in arrival order)", "";
    planning_window_s: f64 = 0.005, floats(0.0, 10.0, false, false), rw,
        "seconds a request waits for others to be planned with it, in [0, 10]: until none has arrived for this long (at most ten times this after the first)",
        "0: no wait (requests pending together are still planned together)";
    preemption: bool = true, Range::Any, rw,
        "a request no idle robots can staff may take members of committed tasks of strictly lower priority (they are repaired or answered again)", "";
    max_queued_requests: i64 = 10_000, Range::Int(1, 1_000_000), rw,
        "requests received and not answered yet, 1..=1000000; one more is REJECTED",
        "requests received and not answered yet; one more is answered REJECTED";
    state_dir: String = "", Range::Path, ro,
        "directory of the crash-safe journal (\"\": no persistence; read-only)",
        "a directory path, created if missing; applies at start-up (parameter file or -p)";
    markers_rate_hz: f64 = 1.0, floats(0.0, 100.0, false, false), rw,
        "most RViz marker updates a second on coalition/markers, in [0, 100] (0: none)",
        "0: no markers; at most this many marker updates a second";
    markers_frame_id: String = "map", Range::Name, rw,
        "frame_id of the markers (the frame of the robots' positions)", "non-empty, no spaces";
    instance_rank: i64 = 0, Range::Int(-1_000_000, 1_000_000), ro,
        "takeover order of this instance among the node's instances in one namespace (lower goes first; read-only)",
        "applies at start-up; instances of one rank are ordered by node name";
    failover_lease_s: f64 = 0.5, floats(0.01, 60.0, false, false), rw,
        "seconds the active instance may be silent on coalition/leader before a standby takes over, in [0.01, 60]; every instance announces itself every lease / 5",
        "a standby takes over after this long without hearing the active";
}

impl Spec {
    /// The rules in words: the allowed values of an enumerated parameter,
    /// then [`Spec::constraints`].
    pub fn rules(&self) -> String {
        match (self.kind, self.constraints) {
            (Kind::Choice(names), "") => format!("one of: {}", names.join(", ")),
            (Kind::Choice(names), c) => format!("one of: {}; {c}", names.join(", ")),
            (_, c) => c.to_string(),
        }
    }
}

impl Params {
    /// The two pairs that sum to 1: names and values.
    fn pairs(&self) -> [(&'static str, &'static str, f64, f64); 2] {
        [
            ("alpha", "beta", self.alpha, self.beta),
            (
                "feasibility_weight_t",
                "feasibility_weight_c",
                self.feasibility_weight_t,
                self.feasibility_weight_c,
            ),
        ]
    }

    /// Checks every rule; the error names the first parameter that breaks one.
    pub fn check(&self) -> Result<(), ParamError> {
        for s in SPECS {
            if let Some(v) = self.value(s.name) {
                s.range.check(s.name, &v)?;
            }
        }
        for (a, b, x, y) in self.pairs() {
            if (x + y - 1.0).abs() > SUM_TOL {
                let sum = x + y;
                return Err(ParamError::new(
                    a,
                    format!("{a} + {b} must be 1, got {x} + {y} = {sum}"),
                ));
            }
        }
        if self.weight_time + self.weight_cost + self.weight_robots <= 0.0 {
            return Err(ParamError::new(
                "weight_time",
                "weight_time, weight_cost and weight_robots must not all be 0",
            ));
        }
        Ok(())
    }

    /// The values after a set of `name` at run time (through the parameter
    /// services): a read-only parameter refused unless unchanged,
    /// type-checked (no integer for a double, as ROS), the pair complement
    /// derived, every rule checked. `self` is unchanged.
    pub fn updated(&self, name: &str, value: impl Into<Value>) -> Result<Params, ParamError> {
        let value = value.into();
        if BUILTIN.contains(&name) {
            return Ok(self.clone());
        }
        if spec(name).is_some_and(|s| s.read_only) && self.value(name) != Some(value.clone()) {
            return Err(ParamError::new(
                name,
                "is read-only: it applies at start-up (set it in the parameter file or with -p)",
            ));
        }
        let mut next = self.clone();
        next.set(name, &value, false)?;
        next.complete_pair(name);
        next.check()?;
        Ok(next)
    }

    /// After `name` was set alone: if it has a partner and the pair does not
    /// sum to 1, sets the partner to the complement.
    fn complete_pair(&mut self, name: &str) {
        let (x, partner) = match name {
            "alpha" => (self.alpha, &mut self.beta),
            "beta" => (self.beta, &mut self.alpha),
            "feasibility_weight_t" => (self.feasibility_weight_t, &mut self.feasibility_weight_c),
            "feasibility_weight_c" => (self.feasibility_weight_c, &mut self.feasibility_weight_t),
            _ => return,
        };
        if (x + *partner - 1.0).abs() > SUM_TOL {
            *partner = 1.0 - x;
        }
    }

    /// The names whose values differ between `self` and `other`.
    pub fn changed(&self, other: &Params) -> Vec<&'static str> {
        SPECS
            .iter()
            .map(|s| s.name)
            .filter(|n| self.value(n) != other.value(n))
            .collect()
    }
}

/// A level of `--log-level`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    Debug,
    Info,
    Warn,
    Error,
    Fatal,
    /// rcl's "no level of its own" (the default, info, here).
    Unset,
}

impl LogLevel {
    /// The level called `s` (any case).
    pub fn parse(s: &str) -> Option<LogLevel> {
        Some(match s.to_ascii_lowercase().as_str() {
            "debug" => LogLevel::Debug,
            "info" => LogLevel::Info,
            "warn" => LogLevel::Warn,
            "error" => LogLevel::Error,
            "fatal" => LogLevel::Fatal,
            "unset" => LogLevel::Unset,
            _ => return None,
        })
    }

    /// The `log` filter of the level (fatal: error, unset: info).
    pub fn filter(self) -> log::LevelFilter {
        match self {
            LogLevel::Debug => log::LevelFilter::Debug,
            LogLevel::Info | LogLevel::Unset => log::LevelFilter::Info,
            LogLevel::Warn => log::LevelFilter::Warn,
            LogLevel::Error | LogLevel::Fatal => log::LevelFilter::Error,
        }
    }
}

/// A YAML node that is no parameter value.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum YamlValueError {
    /// Not YAML at all.
    #[error("bad YAML value: {0}")]
    Syntax(String),
    /// Nothing, or `null`.
    #[error("empty value{0}")]
    Empty(&'static str),
    /// A real number that does not parse.
    #[error("bad floating-point value {0}")]
    Float(String),
    /// A mapping.
    #[error("a mapping is not a parameter value")]
    Mapping,
    /// An alias or a bad value.
    #[error("unsupported YAML value")]
    Unsupported,
    /// A sequence of mixed types.
    #[error("a sequence must hold values of one type")]
    Mixed,
}

/// Types a value the way rcl does (`-p NAME:=VALUE`): as a YAML scalar (or a
/// flat sequence).
pub fn parse_yaml_value(text: &str) -> Result<Value, YamlValueError> {
    let docs =
        YamlLoader::load_from_str(text).map_err(|e| YamlValueError::Syntax(e.to_string()))?;
    match docs.into_iter().next() {
        None => Err(YamlValueError::Empty("")),
        Some(y) => yaml_to_value(&y),
    }
}

/// Converts a YAML node to a parameter value.
pub fn yaml_to_value(y: &Yaml) -> Result<Value, YamlValueError> {
    Ok(match y {
        Yaml::Integer(i) => Value::Integer(*i),
        Yaml::Real(_) => Value::Double(
            y.as_f64()
                .ok_or_else(|| YamlValueError::Float(format!("{y:?}")))?,
        ),
        Yaml::Boolean(b) => Value::Boolean(*b),
        Yaml::String(s) => Value::String(s.clone()),
        Yaml::Array(items) => array_value(items)?,
        Yaml::Null => return Err(YamlValueError::Empty(" (null)")),
        Yaml::Hash(_) => return Err(YamlValueError::Mapping),
        Yaml::Alias(_) | Yaml::BadValue => return Err(YamlValueError::Unsupported),
    })
}

/// A flat sequence: all of one type (empty: a string array).
fn array_value(items: &[Yaml]) -> Result<Value, YamlValueError> {
    let vals: Vec<Value> = items.iter().map(yaml_to_value).collect::<Result<_, _>>()?;
    if vals.is_empty() {
        return Ok(Value::StringArray(Vec::new()));
    }
    fn all<T>(vals: &[Value], f: fn(&Value) -> Option<T>) -> Option<Vec<T>> {
        vals.iter().map(f).collect()
    }
    all(&vals, |v| match v {
        Value::Boolean(b) => Some(*b),
        _ => None,
    })
    .map(Value::BooleanArray)
    .or_else(|| {
        all(&vals, |v| match v {
            Value::Integer(i) => Some(*i),
            _ => None,
        })
        .map(Value::IntegerArray)
    })
    .or_else(|| {
        all(&vals, |v| match v {
            Value::Double(d) => Some(*d),
            _ => None,
        })
        .map(Value::DoubleArray)
    })
    .or_else(|| {
        all(&vals, |v| match v {
            Value::String(s) => Some(s.clone()),
            _ => None,
        })
        .map(Value::StringArray)
    })
    .ok_or(YamlValueError::Mixed)
}

/// Does a parameter-file key select the node `/ns/name`?
pub fn key_matches(key: &str, namespace: &str, name: &str) -> bool {
    if key == "/**" || key == "**" {
        return true;
    }
    if !key.starts_with('/') {
        // a bare node name: that node in any namespace
        return key == name;
    }
    let pat: Vec<&str> = key.trim_start_matches('/').split('/').collect();
    let toks: Vec<&str> = namespace
        .split('/')
        .filter(|t| !t.is_empty())
        .chain([name])
        .collect();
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
) -> Result<Vec<(String, Value)>, ParamError> {
    let file_err = |m: String| ParamError::file_error(source, m);
    let docs = YamlLoader::load_from_str(text).map_err(|e| file_err(format!("bad YAML: {e}")))?;
    let mut out = Vec::new();
    for doc in docs.iter().filter(|d| !matches!(d, Yaml::Null)) {
        let Yaml::Hash(top) = doc else {
            return Err(file_err(
                "the top level must be a mapping of node names".into(),
            ));
        };
        for (k, v) in top {
            let key = k
                .as_str()
                .ok_or_else(|| file_err(format!("node key {k:?} is not a string")))?;
            if key_matches(key, namespace, name) {
                section(key, v, source, &mut out)?;
            }
        }
    }
    Ok(out)
}

/// The parameters of one node section `key: ros__parameters: ...`.
fn section(
    key: &str,
    v: &Yaml,
    source: &str,
    out: &mut Vec<(String, Value)>,
) -> Result<(), ParamError> {
    let file_err = |m: String| ParamError::file_error(source, m);
    let Yaml::Hash(section) = v else {
        return Err(file_err(format!("section {key:?} must be a mapping")));
    };
    for (sk, sv) in section {
        if sk.as_str() != Some("ros__parameters") {
            return Err(file_err(format!(
                "section {key:?}: expected only ros__parameters, got {sk:?}"
            )));
        }
        match sv {
            Yaml::Hash(params) => flatten("", params, source, out)?,
            Yaml::Null => {}
            _ => {
                return Err(file_err(format!(
                    "section {key:?}: ros__parameters must be a mapping"
                )))
            }
        }
    }
    Ok(())
}

/// Nested mappings become dotted names, as in ROS.
fn flatten(
    prefix: &str,
    map: &yaml_rust2::yaml::Hash,
    source: &str,
    out: &mut Vec<(String, Value)>,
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
                    .map_err(|e| ParamError::new(&full, e.to_string()).with_source(source))?;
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
    cli: &[(String, Value)],
    namespace: &str,
    name: &str,
) -> Result<Params, ParamError> {
    let mut p = Params::default();
    let mut given: HashSet<String> = HashSet::new();
    let mut apply = |p: &mut Params, n: &str, v: &Value, src: &str| {
        if !BUILTIN.contains(&n) {
            p.set(n, v, true).map_err(|e| e.with_source(src))?;
            given.insert(n.to_string());
        }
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
    for (a, b, _, _) in p.pairs() {
        match (given.contains(a), given.contains(b)) {
            (true, false) => p.complete_pair(a),
            (false, true) => p.complete_pair(b),
            _ => {}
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
            std::fs::read_to_string(p)
                .map(|t| (shown.clone(), t))
                .map_err(|e| ParamError::file_error(&shown, format!("cannot be read: {e}")))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use Value as V;

    const FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/params/coalition_node.yaml");

    #[test]
    fn defaults_are_valid_and_match_the_yaml_file() {
        Params::default().check().unwrap();
        let text = std::fs::read_to_string(FILE).unwrap();
        let vals = parse_params_file(&text, FILE, "/", "coalition_node").unwrap();
        let names: Vec<&str> = vals.iter().map(|(n, _)| n.as_str()).collect();
        let all: Vec<&str> = SPECS.iter().map(|s| s.name).collect();
        assert_eq!(names, all, "the file lists every parameter, in order");
        let p = load(&[(FILE.into(), text)], &[], "/", "coalition_node").unwrap();
        assert_eq!(p, Params::default(), "the file holds the defaults");
    }

    #[test]
    fn every_parameter_has_one_entry_and_the_docs_table_lists_the_same() {
        let mut names: Vec<&str> = SPECS.iter().map(|s| s.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), SPECS.len(), "a parameter declared twice");
        let doc =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/interface.md"))
                .unwrap();
        let section = doc.split("\n## Parameters\n").nth(1).unwrap();
        let section = section.split("\n## ").next().unwrap();
        let mut in_table: Vec<&str> = section
            .lines()
            .filter_map(|l| l.strip_prefix("| `"))
            .flat_map(|l| l.split(" |").next().unwrap_or("").split('`').step_by(2))
            .map(|n| n.trim_matches(|c| c == ',' || c == ' '))
            .filter(|n| !n.is_empty() && !BUILTIN.contains(n))
            .collect();
        in_table.sort();
        assert_eq!(in_table, names, "docs/interface.md's parameter table");
    }

    #[test]
    fn get_set_every_parameter() {
        let mut p = Params::default();
        for s in SPECS {
            let v = p.value(s.name).unwrap();
            p.set(s.name, &v, false).unwrap();
            let wrong = match s.kind {
                Kind::Str | Kind::Choice(_) => V::Integer(1),
                Kind::Int => V::Double(1.5),
                Kind::Double | Kind::Bool => V::String("x".into()),
            };
            let e = p.set(s.name, &wrong, true).unwrap_err();
            assert_eq!(e.name, s.name);
        }
        assert_eq!(p, Params::default());
        assert!(p
            .set("nope", &V::Integer(1), true)
            .unwrap_err()
            .to_string()
            .contains("nope"));
    }

    #[test]
    fn enumerated_values_are_named_by_their_own_text() {
        fn round_trip<T: Choice + Typed + PartialEq + fmt::Debug>() {
            for n in T::NAMES {
                let v = T::from_value("x", &V::String(n.to_string()), false).unwrap();
                assert_eq!(v.to_value(), V::String(n.to_string()));
            }
        }
        round_trip::<Algorithm>();
        round_trip::<Profile>();
        round_trip::<Coverage>();
        assert_eq!(one_of(&["a"]), "a");
        assert_eq!(LogLevel::parse("DEBUG"), Some(LogLevel::Debug));
        assert_eq!(LogLevel::Fatal.filter(), log::LevelFilter::Error);
        assert_eq!(LogLevel::parse("loud"), None);
    }

    #[test]
    fn rules_name_the_parameter() {
        let bad = |name: &str, v: V| {
            let mut p = Params::default();
            p.set(name, &v, true)
                .and_then(|_| p.check())
                .unwrap_err()
                .name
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
        assert_eq!(
            bad("markers_frame_id", V::String("a b".into())),
            "markers_frame_id"
        );
        let mut p = Params::default();
        p.set("iterations", &V::Integer(0), true).unwrap();
        p.set("seed", &V::Integer(-7), true).unwrap();
        p.check().unwrap();
    }

    #[test]
    fn messages_say_the_rule() {
        let msg = |name: &str, v: V| {
            let mut p = Params::default();
            p.set(name, &v, true)
                .and_then(|_| p.check())
                .unwrap_err()
                .message
        };
        assert_eq!(msg("population", V::Integer(1)), "must be >= 2, got 1");
        assert_eq!(
            msg("solver_threads", V::Integer(-1)),
            "must be in 0..=1024, got -1"
        );
        assert_eq!(
            msg("w", V::Double(-0.5)),
            "must be a finite number >= 0, got -0.5"
        );
        assert_eq!(
            msg("stale_after_s", V::Double(0.0)),
            "must be a finite number > 0, got 0"
        );
        assert_eq!(msg("alpha", V::Double(1.0)), "must be in (0, 1), got 1");
        assert_eq!(
            msg("min_battery", V::Double(7.0)),
            "must be in [0, 1], got 7"
        );
        assert_eq!(
            msg("exact_time_limit_s", V::Double(2e9)),
            "must be in [0, 1e9), got 2000000000"
        );
        assert_eq!(
            msg("population", V::String("many".into())),
            "must be an integer, got string String(\"many\")"
        );
        assert_eq!(
            msg("algorithm", V::String("ga".into())),
            "must be qmopso, nsga2, spea2 or exact, got \"ga\""
        );
        assert_eq!(
            msg("alpha", V::Double(0.4)),
            "alpha + beta must be 1, got 0.4 + 0.7 = 1.1"
        );
    }

    #[test]
    fn an_unknown_enum_value_stops_start_up_naming_the_allowed_values() {
        let file = "coalition_node:\n  ros__parameters:\n    coverage: both\n".to_string();
        let e = load(&[("f.yaml".into(), file)], &[], "/", "coalition_node").unwrap_err();
        assert_eq!(e.name, "coverage");
        assert_eq!(
            e.to_string(),
            "parameter 'coverage' (params file f.yaml): must be subtasks or task, got \"both\""
        );
        let cli = [("profile".to_string(), V::String("fast".into()))];
        let e = load(&[], &cli, "/", "coalition_node").unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter 'profile' (-p): must be scaled or paper, got \"fast\""
        );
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
        assert_eq!(p.algorithm, Algorithm::Nsga2);
        assert_eq!(p.stale_after_s, 7.0, "integer accepted for a double");
        assert_eq!(p.iterations, 5);
        let cli = [("population".into(), V::Integer(40))];
        let p = load(&[("a".into(), f1.clone())], &cli, "/", "coalition_node").unwrap();
        assert_eq!(p.population, 40, "-p wins over files");
        // unknown and ill-typed parameters stop start-up, naming them
        let bad = "coalition_node:\n  ros__parameters:\n    populaton: 20\n".to_string();
        let e = load(&[("f.yaml".into(), bad)], &[], "/", "coalition_node").unwrap_err();
        assert_eq!(e.name, "populaton");
        assert!(e.to_string().contains("f.yaml"), "{e}");
        let cli_error = |n: &str, v: V| {
            load(&[], &[(n.into(), v)], "/", "coalition_node")
                .unwrap_err()
                .name
        };
        assert_eq!(
            cli_error("population", V::String("many".into())),
            "population"
        );
        assert_eq!(cli_error("population", V::Double(10.0)), "population");
        assert_eq!(cli_error("min_battery", V::Double(2.0)), "min_battery");
        // nested keys become dotted names, unknown to this node
        let nested = "/**:\n  ros__parameters:\n    qos:\n      depth: 3\n".to_string();
        let e = load(&[("n".into(), nested)], &[], "/", "coalition_node").unwrap_err();
        assert_eq!(e.name, "qos.depth");
        let e = load(&[("bad".into(), "a: [".into())], &[], "/", "coalition_node").unwrap_err();
        assert_eq!(e.name, "bad");
        // use_sim_time is accepted
        let cli = [("use_sim_time".into(), V::Boolean(false))];
        load(&[], &cli, "/", "coalition_node").unwrap();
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
        let both = |b: f64| {
            [
                ("alpha".into(), V::Double(0.4)),
                ("beta".into(), V::Double(b)),
            ]
        };
        assert_eq!(load(&[], &both(0.7), "/", "n").unwrap_err().name, "alpha");
        load(&[], &both(0.6), "/", "n").unwrap();
    }

    #[test]
    fn values_are_typed_like_yaml() {
        let v = |s: &str| parse_yaml_value(s).unwrap();
        assert_eq!(v("5"), V::Integer(5));
        assert_eq!(v("-5"), V::Integer(-5));
        assert_eq!(v("5.0"), V::Double(5.0));
        assert_eq!(v("1e3"), V::Double(1000.0));
        assert_eq!(v("true"), V::Boolean(true));
        assert_eq!(v("False"), V::Boolean(false));
        assert_eq!(v("qmopso"), V::String("qmopso".into()));
        assert_eq!(v("'5'"), V::String("5".into()));
        assert_eq!(v("[1, 2]"), V::IntegerArray(vec![1, 2]));
        assert_eq!(v("[a, b]"), V::StringArray(vec!["a".into(), "b".into()]));
        assert_eq!(v("[]"), V::StringArray(vec![]));
        assert!(parse_yaml_value("").is_err());
        assert!(parse_yaml_value("[1, a]").is_err());
        assert!(parse_yaml_value("{a: 1}").is_err());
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
