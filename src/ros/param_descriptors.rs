//! What `ros2 param describe` shows for each parameter, from its declaration
//! in [`SPECS`]: the description, the numeric range the node enforces (closed,
//! as in `rcl_interfaces`; a strict bound such as `> 0` is the closed range
//! plus the strict rule in `additional_constraints`), whether it is
//! read-only, and the rules a range cannot say, in words. Every rule is
//! enforced by [`crate::app::params::Params::check`], not by the descriptor: a
//! set outside the range is refused with the node's message.
use ros2_client::parameters::raw;
use ros2_client::ParameterValue;

use super::param_values::{spec, Kind, Range, BUILTIN};

/// The `rcl_interfaces/ParameterDescriptor` of `name` with its current
/// `value` (`None`: not a parameter of the node, described as such).
pub fn describe(name: &str, value: Option<&ParameterValue>) -> raw::ParameterDescriptor {
    let mut out = raw::ParameterDescriptor {
        name: name.to_string(),
        r#type: value.map_or(
            raw::ParameterType::NOT_SET,
            ParameterValue::to_parameter_type_raw,
        ),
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
    let Some(s) = spec(name) else {
        out.description = "not a parameter of this node".into();
        return out;
    };
    out.description = s.description.to_string();
    if value.is_none() {
        out.r#type = match s.kind {
            Kind::Str | Kind::Choice(_) => raw::ParameterType::STRING,
            Kind::Int => raw::ParameterType::INTEGER,
            Kind::Double => raw::ParameterType::DOUBLE,
            Kind::Bool => raw::ParameterType::BOOL,
        };
    }
    out.read_only = s.read_only;
    out.additional_constraints = s.rules();
    match s.range {
        Range::Int(from_value, to_value) => out.integer_range.push(raw::IntegerRange {
            from_value,
            to_value,
            step: 0,
        }),
        Range::Float(f) => out.floating_point_range.push(raw::FloatingPointRange {
            from_value: f.min,
            to_value: f.max,
            step: 0.0,
        }),
        Range::Any | Range::Name | Range::Path => {}
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::param_values::{parse_params_file, Params, SPECS};

    #[test]
    fn every_parameter_of_the_file_has_a_descriptor_and_no_other() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/params/coalition_node.yaml");
        let text = std::fs::read_to_string(path).unwrap();
        let in_file = parse_params_file(&text, path, "/", "coalition_node").unwrap();
        for (n, _) in &in_file {
            let d = describe(n, None);
            assert_eq!(d.description, spec(n).unwrap().description);
            assert_ne!(d.r#type, raw::ParameterType::NOT_SET, "{n}");
        }
        assert!(!in_file.is_empty());
        for s in SPECS {
            assert!(
                in_file.iter().any(|(n, _)| n == s.name),
                "{} not in the file",
                s.name
            );
            // The other way: every parameter has a descriptor of its own.
            let d = describe(s.name, None);
            assert_ne!(
                d.r#type,
                raw::ParameterType::NOT_SET,
                "{}: no descriptor",
                s.name
            );
            assert_eq!(d.description, s.description, "{}", s.name);
        }
        // The parameter table and the documentation's name the same
        // parameters both ways: src/app/params.rs'
        // every_parameter_has_one_entry_and_the_docs_table_lists_the_same.
        assert!(describe("nope", None)
            .description
            .contains("not a parameter"));
        let d = describe("algorithm", None);
        assert_eq!(
            d.additional_constraints,
            "one of: qmopso, nsga2, spea2, exact"
        );
        let d = describe("coverage", None);
        assert!(d
            .additional_constraints
            .starts_with("one of: subtasks, task; applies"));
    }

    #[test]
    fn ranges_match_the_rules_the_node_enforces() {
        let p = Params::default();
        for s in SPECS {
            match s.range {
                Range::Int(lo, hi) => {
                    assert!(
                        p.updated(s.name, &ParameterValue::Integer(lo - 1)).is_err(),
                        "{}: below the range must be refused",
                        s.name
                    );
                    if hi < i64::MAX {
                        assert!(p.updated(s.name, &ParameterValue::Integer(hi + 1)).is_err());
                    }
                }
                Range::Float(f) => {
                    let (lo, hi) = (f.min, f.max);
                    let below = p.updated(s.name, &ParameterValue::Double(lo - 0.5));
                    assert!(below.is_err(), "{}: below the range accepted", s.name);
                    if hi < f64::MAX {
                        let above = p.updated(s.name, &ParameterValue::Double(hi + 0.5));
                        assert!(above.is_err(), "{}: above the range accepted", s.name);
                    }
                }
                Range::Any | Range::Name | Range::Path => {}
            }
            if s.read_only {
                let v = match s.range {
                    Range::Int(lo, _) => ParameterValue::Integer(lo + 1),
                    _ => ParameterValue::String("/tmp/elsewhere".into()),
                };
                assert!(p.updated(s.name, &v).is_err(), "{} is read-only", s.name);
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
