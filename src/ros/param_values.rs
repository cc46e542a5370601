//! The node's parameters as ROS sees them: [`crate::app::params`] (the
//! declarations, the rules, the parameter file) with its values as
//! ros2-client's [`ParameterValue`].
use ros2_client::ParameterValue;

pub use crate::app::params::{
    load, parse_params_file, read_files, spec, Kind, ParamError, Params, Range, Spec, Value,
    BUILTIN, SPECS, SUM_TOL,
};

/// `Value` and `ParameterValue` have the same variants: each converts to the other.
macro_rules! same_variants {
    ($($variant:ident),+) => {
        impl From<&ParameterValue> for Value {
            fn from(v: &ParameterValue) -> Value {
                match v.clone() {
                    ParameterValue::NotSet => Value::NotSet,
                    $(ParameterValue::$variant(x) => Value::$variant(x),)+
                }
            }
        }

        impl From<Value> for ParameterValue {
            fn from(v: Value) -> ParameterValue {
                match v {
                    Value::NotSet => ParameterValue::NotSet,
                    $(Value::$variant(x) => ParameterValue::$variant(x),)+
                }
            }
        }
    };
}

same_variants! { Boolean, Integer, Double, String, ByteArray, BooleanArray, IntegerArray, DoubleArray, StringArray }

impl Params {
    /// The current value of `name` as a ROS parameter value.
    pub fn get(&self, name: &str) -> Option<ParameterValue> {
        self.value(name).map(ParameterValue::from)
    }

    /// Every parameter with its value, in declaration order.
    pub fn declarations(&self) -> Vec<(&'static str, ParameterValue)> {
        SPECS
            .iter()
            .filter_map(|s| self.get(s.name).map(|v| (s.name, v)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ParameterValue as V;

    #[test]
    fn values_convert_both_ways() {
        let p = Params::default();
        for (n, v) in p.declarations() {
            assert_eq!(Value::from(&v), p.value(n).unwrap());
            assert_eq!(ParameterValue::from(Value::from(&v)), v);
        }
        for v in [
            V::NotSet,
            V::Boolean(true),
            V::ByteArray(vec![1]),
            V::StringArray(vec![]),
        ] {
            assert_eq!(ParameterValue::from(Value::from(&v)), v);
            assert_eq!(
                format!("{:?}", Value::from(&v)),
                format!("{v:?}"),
                "same text in messages"
            );
        }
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

    /// What the set service's validator gets for `ros2 param set /node algorithm foo`.
    #[test]
    fn an_unknown_enum_value_set_at_run_time_names_the_allowed_values() {
        let p = Params::default();
        for (name, allowed) in [
            ("algorithm", "qmopso, nsga2, spea2 or exact"),
            ("profile", "scaled or paper"),
            ("coverage", "subtasks or task"),
        ] {
            let e = p.updated(name, &V::String("foo".into())).unwrap_err();
            assert_eq!(e.name, name);
            let text = e.to_string();
            assert!(text.contains(allowed) && text.contains("\"foo\""), "{text}");
        }
        let q = p.updated("algorithm", &V::String("spea2".into())).unwrap();
        assert_eq!(q.get("algorithm"), Some(V::String("spea2".into())));
    }
}
