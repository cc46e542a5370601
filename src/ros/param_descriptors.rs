//! What `ros2 param describe` shows for each parameter: the description (from
//! [`SPECS`]), the numeric range the node enforces, whether it is read-only,
//! and the rules a range cannot say, in words.
//!
//! One entry per parameter in [`DESCRIPTORS`]: adding a parameter means adding
//! its line to [`SPECS`] and one here (a test checks that every parameter has
//! one). The ranges are closed intervals, as in `rcl_interfaces`; a bound the
//! node does not have is the type's largest value, and a strict bound (`> 0`,
//! `(0, 1)`) is a closed range plus the strict rule in `constraints`. Every
//! rule is enforced by [`super::params::Params::check`], not by the
//! descriptor: a set outside the range is refused with the node's message.
use ros2_client::parameters::raw;
use ros2_client::ParameterValue;

use super::params::{Kind, BUILTIN, SPECS};

/// The numeric range of a parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// No range (strings, the seed).
    None,
    /// An integer range `[from, to]`.
    Int(i64, i64),
    /// A floating-point range `[from, to]`.
    Float(f64, f64),
}

/// The descriptor of one parameter beyond its name, type and description.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Descriptor {
    /// Parameter name.
    pub name: &'static str,
    /// Range the node enforces.
    pub range: Range,
    /// Only applies at start-up (refused by `ros2 param set`).
    pub read_only: bool,
    /// Rules beyond the range, in words ("" when the range says it all).
    pub constraints: &'static str,
}

const MAX_F: f64 = f64::MAX;
const MAX_I: i64 = i64::MAX;

const fn d(name: &'static str, range: Range, constraints: &'static str) -> Descriptor {
    Descriptor {
        name,
        range,
        read_only: false,
        constraints,
    }
}

const fn read_only(name: &'static str, range: Range, constraints: &'static str) -> Descriptor {
    Descriptor {
        name,
        range,
        read_only: true,
        constraints,
    }
}

/// Every parameter's descriptor (the order of [`SPECS`]).
pub const DESCRIPTORS: &[Descriptor] = &[
    d("algorithm", Range::None, "one of: qmopso, nsga2, spea2, exact"),
    d("profile", Range::None, "one of: scaled, paper"),
    d("population", Range::Int(2, MAX_I), ""),
    d("iterations", Range::Int(0, MAX_I), ""),
    d("w", Range::Float(0.0, MAX_F), "finite"),
    d("c1", Range::Float(0.0, MAX_F), "finite"),
    d("c2", Range::Float(0.0, MAX_F), "finite"),
    d(
        "alpha",
        Range::Float(0.0, 1.0),
        "strictly between 0 and 1; alpha + beta = 1 (setting alpha alone sets beta to 1 - alpha)",
    ),
    d(
        "beta",
        Range::Float(0.0, 1.0),
        "strictly between 0 and 1; alpha + beta = 1 (setting beta alone sets alpha to 1 - beta)",
    ),
    d(
        "min_battery",
        Range::Float(0.0, 1.0),
        "used when a request's min_battery is negative",
    ),
    d(
        "feasibility_weight_t",
        Range::Float(0.0, 1.0),
        "feasibility_weight_t + feasibility_weight_c = 1 (setting one alone sets the other)",
    ),
    d(
        "feasibility_weight_c",
        Range::Float(0.0, 1.0),
        "feasibility_weight_t + feasibility_weight_c = 1 (setting one alone sets the other)",
    ),
    d(
        "weight_time",
        Range::Float(0.0, MAX_F),
        "finite; weight_time, weight_cost and weight_robots not all 0; used when a request's weights are all 0",
    ),
    d(
        "weight_cost",
        Range::Float(0.0, MAX_F),
        "finite; weight_time, weight_cost and weight_robots not all 0; used when a request's weights are all 0",
    ),
    d(
        "weight_robots",
        Range::Float(0.0, MAX_F),
        "finite; weight_time, weight_cost and weight_robots not all 0; used when a request's weights are all 0",
    ),
    d("stale_after_s", Range::Float(0.0, MAX_F), "finite, > 0"),
    read_only(
        "capabilities_depth",
        Range::Int(1, i32::MAX as i64),
        "applies at start-up (parameter file or -p)",
    ),
    d("status_period_s", Range::Float(0.0, MAX_F), "finite, > 0"),
    d(
        "seed",
        Range::None,
        "each task's seed is derived from it and the task id",
    ),
    d(
        "solver_threads",
        Range::Int(0, 1024),
        "0: every core; the answer does not depend on it",
    ),
    d(
        "solve_budget_ms",
        Range::Int(0, 3_600_000),
        "0: the configured iterations; otherwise the search stops at the budget and answers with its best front (the single-objective extremes seeded first are always in it)",
    ),
    d(
        "exact_time_limit_s",
        Range::Float(0.0, 1e9),
        "0: no limit; algorithm exact answers with the best front found so far when it is reached",
    ),
    d(
        "coverage",
        Range::None,
        "one of: subtasks, task; applies to requests whose coverage field is COVERAGE_DEFAULT (0)",
    ),
    d(
        "concurrent_solves",
        Range::Int(0, 1024),
        "requests solved at once (0: as many as solver_threads; 1: one at a time)",
    ),
    d(
        "max_queued_requests",
        Range::Int(1, 1_000_000),
        "requests received and not answered yet; one more is answered REJECTED",
    ),
    read_only(
        "state_dir",
        Range::None,
        "a directory path, created if missing; applies at start-up (parameter file or -p)",
    ),
    d(
        "markers_rate_hz",
        Range::Float(0.0, 100.0),
        "0: no markers; at most this many marker updates a second",
    ),
    d("markers_frame_id", Range::None, "non-empty, no spaces"),
];

/// The descriptor entry of `name`, if it is one of the node's parameters.
pub fn entry(name: &str) -> Option<&'static Descriptor> {
    DESCRIPTORS.iter().find(|e| e.name == name)
}

fn type_code(v: &ParameterValue) -> u8 {
    ParameterValue::to_parameter_type_raw(v)
}

/// The `rcl_interfaces/ParameterDescriptor` of `name` with its current
/// `value` (`None`: not a parameter of the node, described as such).
pub fn describe(name: &str, value: Option<&ParameterValue>) -> raw::ParameterDescriptor {
    let mut out = raw::ParameterDescriptor {
        name: name.to_string(),
        r#type: value.map_or(raw::ParameterType::NOT_SET, type_code),
        description: String::new(),
        additional_constraints: String::new(),
        read_only: false,
        dynamic_typing: false,
        floating_point_range: vec![],
        integer_range: vec![],
    };
    if BUILTIN.contains(&name) {
        out.description = "ROS time source (accepted; the node times staleness, status and markers on its steady clock)".into();
        return out;
    }
    let Some(spec) = SPECS.iter().find(|(n, _, _)| *n == name) else {
        out.description = "not a parameter of this node".into();
        return out;
    };
    out.description = spec.2.to_string();
    if value.is_none() {
        out.r#type = match spec.1 {
            Kind::Str => raw::ParameterType::STRING,
            Kind::Int => raw::ParameterType::INTEGER,
            Kind::Double => raw::ParameterType::DOUBLE,
        };
    }
    if let Some(e) = entry(name) {
        out.read_only = e.read_only;
        out.additional_constraints = e.constraints.to_string();
        match e.range {
            Range::None => {}
            Range::Int(from_value, to_value) => out.integer_range.push(raw::IntegerRange {
                from_value,
                to_value,
                step: 0,
            }),
            Range::Float(from_value, to_value) => {
                out.floating_point_range.push(raw::FloatingPointRange {
                    from_value,
                    to_value,
                    step: 0.0,
                })
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::params::Params;

    #[test]
    fn every_parameter_has_one_descriptor_and_no_other() {
        for (n, _, _) in SPECS {
            assert_eq!(
                DESCRIPTORS.iter().filter(|e| e.name == *n).count(),
                1,
                "parameter {n} needs exactly one entry in DESCRIPTORS"
            );
        }
        for e in DESCRIPTORS {
            assert!(
                SPECS.iter().any(|(n, _, _)| *n == e.name),
                "DESCRIPTORS has {} which is no parameter",
                e.name
            );
        }
    }

    #[test]
    fn ranges_match_the_rules_the_node_enforces() {
        let p = Params::default();
        for e in DESCRIPTORS {
            match e.range {
                Range::Int(lo, hi) => {
                    assert!(
                        p.updated(e.name, &ParameterValue::Integer(lo - 1)).is_err(),
                        "{}: below the range must be refused",
                        e.name
                    );
                    if hi < MAX_I {
                        assert!(p.updated(e.name, &ParameterValue::Integer(hi + 1)).is_err());
                    }
                }
                Range::Float(lo, hi) => {
                    let below = p.updated(e.name, &ParameterValue::Double(lo - 0.5));
                    assert!(below.is_err(), "{}: below the range accepted", e.name);
                    if hi < MAX_F {
                        let above = p.updated(e.name, &ParameterValue::Double(hi + 0.5));
                        assert!(above.is_err(), "{}: above the range accepted", e.name);
                    }
                }
                Range::None => {}
            }
            if e.read_only {
                let v = match e.range {
                    Range::Int(lo, _) => ParameterValue::Integer(lo + 1),
                    _ => ParameterValue::String("/tmp/elsewhere".into()),
                };
                assert!(p.updated(e.name, &v).is_err(), "{} is read-only", e.name);
            }
        }
    }

    #[test]
    fn describe_fills_the_message() {
        let d = describe("min_battery", Some(&ParameterValue::Double(0.4)));
        assert_eq!(d.r#type, raw::ParameterType::DOUBLE);
        assert!(d.description.contains("filtering"));
        assert_eq!(d.floating_point_range.len(), 1);
        assert_eq!(d.floating_point_range[0].to_value, 1.0);
        assert!(!d.read_only);
        let d = describe("capabilities_depth", None);
        assert!(d.read_only);
        assert_eq!(d.r#type, raw::ParameterType::INTEGER);
        assert_eq!(d.integer_range[0].from_value, 1);
        let d = describe("no_such", None);
        assert_eq!(d.r#type, raw::ParameterType::NOT_SET);
        assert!(describe("use_sim_time", None).description.contains("time"));
    }
}
