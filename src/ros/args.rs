//! The ROS command line and environment, read the way rcl reads them
//! (ros2-client reads neither).
//!
//! # Command line
//!
//! ROS arguments sit between `--ros-args` and `--` (or the end); there may be
//! several such sections. Inside one:
//! - `--params-file FILE` (repeatable, applied in order),
//! - `-p NAME:=VALUE` / `--param NAME:=VALUE` (VALUE typed as a YAML scalar,
//!   like rcl: `5` is an integer, `5.0` a double, `true` a bool, `qmopso` a
//!   string, `[1, 2]` an integer array),
//! - `-r FROM:=TO` / `--remap FROM:=TO`, where FROM is `__node`, `__name`,
//!   `__ns` or a topic name; a rule may be limited to one node with a
//!   `NODE:` prefix (`coalition_node:__ns:=/team1`),
//! - `--log-level LEVEL` or `--log-level NAME:=LEVEL` (debug, info, warn, error,
//!   fatal): the node's own lines; NAME `rustdds` or `ros2_client` sets that
//!   middleware library's level instead (by default only its errors show),
//! - the logging flags `--enable-rosout-logs`, `--disable-rosout-logs`,
//!   `--enable-stdout-logs`, `--disable-stdout-logs`,
//!   `--enable-external-lib-logs`, `--disable-external-lib-logs`,
//!   `--log-config-file FILE` and `-e`/`--enclave NAME` are accepted and
//!   ignored.
//!
//! Anything else inside a ROS section is an error naming it. Outside the ROS
//! sections the node accepts only `-h`/`--help`.
//!
//! # Environment
//!
//! `ROS_DOMAIN_ID` (0..=232; unset or empty: 0), `ROS_AUTOMATIC_DISCOVERY_RANGE`
//! (`LOCALHOST`, `SUBNET`, `OFF`, `SYSTEM_DEFAULT`; unset or empty:
//! `SYSTEM_DEFAULT`) and the deprecated `ROS_LOCALHOST_ONLY` (`1`: localhost).
//! The participant is localhost-only when the range is `LOCALHOST`, or it is
//! `OFF` (RustDDS cannot switch discovery off; localhost is the closest), or
//! `ROS_LOCALHOST_ONLY=1` whatever the range says (the stricter setting wins).
use std::fmt;
use std::path::PathBuf;

use ros2_client::ParameterValue;
use yaml_rust2::{Yaml, YamlLoader};

/// A bad command line or environment.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ArgsError {
    /// A bad command-line argument.
    #[error("command line: {0}")]
    Arg(String),
    /// A bad environment variable (named in the message).
    #[error("environment: {0}")]
    Env(String),
}

/// A remapping rule `FROM:=TO`, possibly limited to one node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// The node it applies to (`None`: every node).
    pub node: Option<String>,
    /// What is remapped (`__node`, `__ns` or a topic name).
    pub from: String,
    /// The replacement.
    pub to: String,
}

/// The parsed ROS command line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `--params-file` arguments, in order.
    pub params_files: Vec<PathBuf>,
    /// `-p` arguments, in order, with their typed values.
    pub params: Vec<(String, ParameterValue)>,
    /// `-r` arguments, in order.
    pub remaps: Vec<Remap>,
    /// `--log-level` (the last one for the node), lowercased.
    pub log_level: Option<String>,
    /// `--log-level rustdds:=LEVEL` / `ros2_client:=LEVEL`: the middleware
    /// libraries' levels, lowercased, in order.
    pub library_levels: Vec<(String, String)>,
    /// `-h` / `--help` was given.
    pub help: bool,
}

/// The usage text.
pub const USAGE: &str = "\
usage: coalition_node [--ros-args [--params-file FILE] [-p NAME:=VALUE]...
                      [-r __node:=NAME] [-r __ns:=/NS] [-r TOPIC:=NEW]... [--log-level LEVEL] [--]]

Environment: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE, ROS_LOCALHOST_ONLY, RUST_LOG.";

impl RosArgs {
    /// Parses the arguments after the program name.
    pub fn parse<I, S>(args: I) -> Result<RosArgs, ArgsError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let args: Vec<String> = args.into_iter().map(Into::into).collect();
        let mut out = RosArgs::default();
        let mut i = 0;
        let mut in_ros = false;
        while i < args.len() {
            let a = args[i].as_str();
            i += 1;
            if a == "--ros-args" {
                in_ros = true;
                continue;
            }
            if !in_ros {
                match a {
                    "-h" | "--help" => out.help = true,
                    other => {
                        return Err(ArgsError::Arg(format!(
                            "unexpected argument {other:?} (ROS arguments go after --ros-args)"
                        )))
                    }
                }
                continue;
            }
            let mut value = |flag: &str| -> Result<String, ArgsError> {
                let v = args
                    .get(i)
                    .cloned()
                    .ok_or_else(|| ArgsError::Arg(format!("{flag} needs a value")))?;
                i += 1;
                Ok(v)
            };
            match a {
                "--" => in_ros = false,
                "--params-file" => out.params_files.push(PathBuf::from(value(a)?)),
                "-p" | "--param" => {
                    let v = value(a)?;
                    let (name, val) = split_assignment(a, &v)?;
                    if name.contains(':') {
                        return Err(ArgsError::Arg(format!(
                            "{a} {v}: a parameter name cannot contain ':'"
                        )));
                    }
                    let typed = parse_yaml_value(&val)
                        .map_err(|e| ArgsError::Arg(format!("{a} {v}: parameter '{name}': {e}")))?;
                    out.params.push((name, typed));
                }
                "-r" | "--remap" => {
                    let v = value(a)?;
                    let (from, to) = split_assignment(a, &v)?;
                    let (node, from) = match from.split_once(':') {
                        Some((node, f)) => (Some(node.to_string()), f.to_string()),
                        None => (None, from),
                    };
                    out.remaps.push(Remap { node, from, to });
                }
                "--log-level" => {
                    let v = value(a)?;
                    let (logger, level) = match v.split_once(":=") {
                        Some((n, l)) => (Some(n.to_string()), l.to_string()),
                        None => (None, v.clone()),
                    };
                    let level = level.to_ascii_lowercase();
                    match level.as_str() {
                        "debug" | "info" | "warn" | "error" | "fatal" | "unset" => {}
                        _ => {
                            return Err(ArgsError::Arg(format!(
                                "--log-level {v}: expected debug, info, warn, error or fatal"
                            )))
                        }
                    }
                    match logger.as_deref() {
                        Some(lib @ ("rustdds" | "ros2_client")) => {
                            out.library_levels.push((lib.to_string(), level))
                        }
                        _ => out.log_level = Some(level),
                    }
                }
                "--enable-rosout-logs"
                | "--disable-rosout-logs"
                | "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs" => {}
                "--log-config-file" | "-e" | "--enclave" => {
                    value(a)?;
                }
                other => {
                    return Err(ArgsError::Arg(format!("unknown ROS argument {other:?}")));
                }
            }
        }
        Ok(out)
    }

    /// The node name after `-r __node:=NAME` (or `__name`) rules that apply to
    /// a node originally called `default`.
    pub fn node_name(&self, default: &str) -> String {
        let mut name = default.to_string();
        for r in &self.remaps {
            if (r.from == "__node" || r.from == "__name")
                && r.node.as_deref().is_none_or(|n| n == default)
            {
                name = r.to.clone();
            }
        }
        name
    }

    /// The namespace after `-r __ns:=NS` rules for a node called `node`
    /// (its original or its remapped name); `/` when none.
    pub fn namespace(&self, original: &str, remapped: &str) -> String {
        let mut ns = "/".to_string();
        for r in &self.remaps {
            if r.from == "__ns"
                && r.node
                    .as_deref()
                    .is_none_or(|n| n == original || n == remapped)
            {
                ns = r.to.clone();
            }
        }
        ns
    }

    /// Topic remapping rules (everything but `__node`, `__name` and `__ns`)
    /// that apply to a node called `original` or `remapped`.
    pub fn topic_remaps(&self, original: &str, remapped: &str) -> Vec<(String, String)> {
        self.remaps
            .iter()
            .filter(|r| !matches!(r.from.as_str(), "__node" | "__name" | "__ns"))
            .filter(|r| {
                r.node
                    .as_deref()
                    .is_none_or(|n| n == original || n == remapped)
            })
            .map(|r| (r.from.clone(), r.to.clone()))
            .collect()
    }
}

fn split_assignment(flag: &str, v: &str) -> Result<(String, String), ArgsError> {
    match v.split_once(":=") {
        Some((name, value)) if !name.is_empty() => Ok((name.to_string(), value.to_string())),
        _ => Err(ArgsError::Arg(format!("{flag} {v}: expected NAME:=VALUE"))),
    }
}

/// Types a value the way rcl does: as a YAML scalar (or a flat sequence).
pub fn parse_yaml_value(text: &str) -> Result<ParameterValue, String> {
    let docs = YamlLoader::load_from_str(text).map_err(|e| format!("bad YAML value: {e}"))?;
    match docs.into_iter().next() {
        None => Err("empty value".to_string()),
        Some(y) => yaml_to_value(&y),
    }
}

/// Converts a YAML node to a parameter value.
pub fn yaml_to_value(y: &Yaml) -> Result<ParameterValue, String> {
    Ok(match y {
        Yaml::Integer(i) => ParameterValue::Integer(*i),
        Yaml::Real(_) => ParameterValue::Double(
            y.as_f64()
                .ok_or_else(|| format!("bad floating-point value {y:?}"))?,
        ),
        Yaml::Boolean(b) => ParameterValue::Boolean(*b),
        Yaml::String(s) => ParameterValue::String(s.clone()),
        Yaml::Array(items) => array_value(items)?,
        Yaml::Null => return Err("empty value (null)".to_string()),
        Yaml::Hash(_) => return Err("a mapping is not a parameter value".to_string()),
        Yaml::Alias(_) | Yaml::BadValue => return Err("unsupported YAML value".to_string()),
    })
}

fn array_value(items: &[Yaml]) -> Result<ParameterValue, String> {
    let vals: Vec<ParameterValue> = items.iter().map(yaml_to_value).collect::<Result<_, _>>()?;
    let all = |f: fn(&ParameterValue) -> bool| vals.iter().all(f);
    if vals.is_empty() {
        return Ok(ParameterValue::StringArray(Vec::new()));
    }
    if all(|v| matches!(v, ParameterValue::Boolean(_))) {
        return Ok(ParameterValue::BooleanArray(
            vals.iter()
                .filter_map(|v| match v {
                    ParameterValue::Boolean(b) => Some(*b),
                    _ => None,
                })
                .collect(),
        ));
    }
    if all(|v| matches!(v, ParameterValue::Integer(_))) {
        return Ok(ParameterValue::IntegerArray(
            vals.iter()
                .filter_map(|v| match v {
                    ParameterValue::Integer(i) => Some(*i),
                    _ => None,
                })
                .collect(),
        ));
    }
    if all(|v| matches!(v, ParameterValue::Double(_))) {
        return Ok(ParameterValue::DoubleArray(
            vals.iter()
                .filter_map(|v| match v {
                    ParameterValue::Double(d) => Some(*d),
                    _ => None,
                })
                .collect(),
        ));
    }
    if all(|v| matches!(v, ParameterValue::String(_))) {
        return Ok(ParameterValue::StringArray(
            vals.iter()
                .filter_map(|v| match v {
                    ParameterValue::String(s) => Some(s.clone()),
                    _ => None,
                })
                .collect(),
        ));
    }
    Err("a sequence must hold values of one type".to_string())
}

/// How far DDS discovery may reach (`ROS_AUTOMATIC_DISCOVERY_RANGE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// This machine only.
    Localhost,
    /// The local subnet.
    Subnet,
    /// No automatic discovery (treated as localhost-only here).
    Off,
    /// The middleware's default (subnet, unless `ROS_LOCALHOST_ONLY=1`).
    SystemDefault,
}

impl fmt::Display for DiscoveryRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DiscoveryRange::Localhost => "LOCALHOST",
            DiscoveryRange::Subnet => "SUBNET",
            DiscoveryRange::Off => "OFF",
            DiscoveryRange::SystemDefault => "SYSTEM_DEFAULT",
        })
    }
}

/// The ROS environment of the node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RosEnv {
    /// `ROS_DOMAIN_ID`.
    pub domain_id: u16,
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE`.
    pub range: DiscoveryRange,
    /// `ROS_LOCALHOST_ONLY=1`.
    pub localhost_only_flag: bool,
}

/// Highest domain id ROS 2 accepts.
pub const MAX_DOMAIN_ID: u16 = 232;

impl RosEnv {
    /// Reads the process environment.
    pub fn from_process() -> Result<RosEnv, ArgsError> {
        RosEnv::from_lookup(|k| std::env::var(k).ok())
    }

    /// Reads the environment through `get` (for tests).
    pub fn from_lookup(get: impl Fn(&str) -> Option<String>) -> Result<RosEnv, ArgsError> {
        let domain_id = match get("ROS_DOMAIN_ID").map(|s| s.trim().to_string()) {
            None => 0,
            Some(s) if s.is_empty() => 0,
            Some(s) => match s.parse::<u16>() {
                Ok(d) if d <= MAX_DOMAIN_ID => d,
                _ => {
                    return Err(ArgsError::Env(format!(
                        "ROS_DOMAIN_ID={s:?} is not an integer in 0..={MAX_DOMAIN_ID}"
                    )))
                }
            },
        };
        let range = match get("ROS_AUTOMATIC_DISCOVERY_RANGE").map(|s| s.trim().to_string()) {
            None => DiscoveryRange::SystemDefault,
            Some(s) => match s.to_ascii_uppercase().as_str() {
                "" | "SYSTEM_DEFAULT" => DiscoveryRange::SystemDefault,
                "LOCALHOST" => DiscoveryRange::Localhost,
                "SUBNET" => DiscoveryRange::Subnet,
                "OFF" => DiscoveryRange::Off,
                _ => {
                    return Err(ArgsError::Env(format!(
                        "ROS_AUTOMATIC_DISCOVERY_RANGE={s:?} is not one of LOCALHOST, SUBNET, OFF, SYSTEM_DEFAULT"
                    )))
                }
            },
        };
        let localhost_only_flag = get("ROS_LOCALHOST_ONLY").is_some_and(|s| s.trim() == "1");
        Ok(RosEnv {
            domain_id,
            range,
            localhost_only_flag,
        })
    }

    /// True when all DDS traffic must stay on loopback.
    pub fn localhost_only(&self) -> bool {
        self.localhost_only_flag
            || matches!(self.range, DiscoveryRange::Localhost | DiscoveryRange::Off)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn parse(s: &str) -> Result<RosArgs, ArgsError> {
        RosArgs::parse(s.split_whitespace())
    }

    #[test]
    fn empty_and_help() {
        assert_eq!(parse("").unwrap(), RosArgs::default());
        assert!(parse("--help").unwrap().help);
        assert!(parse("stray").is_err());
    }

    #[test]
    fn full_ros_section() {
        let a = parse(
            "--ros-args --params-file a.yaml -p population:=50 --param w:=0.5 \
             -p algorithm:=nsga2 -p flag:=true -r __node:=planner -r __ns:=/team1 \
             --log-level DEBUG --params-file b.yaml --",
        )
        .unwrap();
        assert_eq!(
            a.params_files,
            vec![PathBuf::from("a.yaml"), PathBuf::from("b.yaml")]
        );
        assert_eq!(
            a.params,
            vec![
                ("population".into(), ParameterValue::Integer(50)),
                ("w".into(), ParameterValue::Double(0.5)),
                ("algorithm".into(), ParameterValue::String("nsga2".into())),
                ("flag".into(), ParameterValue::Boolean(true)),
            ]
        );
        assert_eq!(a.node_name("coalition_node"), "planner");
        assert_eq!(a.namespace("coalition_node", "planner"), "/team1");
        assert_eq!(a.log_level.as_deref(), Some("debug"));
        assert!(!a.help);
    }

    #[test]
    fn several_sections_and_trailing_args() {
        let a = parse("--ros-args -p seed:=3 -- --help --ros-args -p seed:=4").unwrap();
        assert!(a.help);
        assert_eq!(a.params.len(), 2);
        assert!(parse("--ros-args -p seed:=3 -- other").is_err());
    }

    #[test]
    fn values_are_typed_like_yaml() {
        let v = |s: &str| parse_yaml_value(s).unwrap();
        assert_eq!(v("5"), ParameterValue::Integer(5));
        assert_eq!(v("-5"), ParameterValue::Integer(-5));
        assert_eq!(v("5.0"), ParameterValue::Double(5.0));
        assert_eq!(v("1e3"), ParameterValue::Double(1000.0));
        assert_eq!(v("true"), ParameterValue::Boolean(true));
        assert_eq!(v("False"), ParameterValue::Boolean(false));
        assert_eq!(v("qmopso"), ParameterValue::String("qmopso".into()));
        assert_eq!(v("'5'"), ParameterValue::String("5".into()));
        assert_eq!(v("[1, 2]"), ParameterValue::IntegerArray(vec![1, 2]));
        assert_eq!(
            v("[a, b]"),
            ParameterValue::StringArray(vec!["a".into(), "b".into()])
        );
        assert!(parse_yaml_value("").is_err());
        assert!(parse_yaml_value("[1, a]").is_err());
        assert!(parse_yaml_value("{a: 1}").is_err());
    }

    #[test]
    fn bad_arguments_name_themselves() {
        let e = parse("--ros-args -p population").unwrap_err().to_string();
        assert!(e.contains("population"), "{e}");
        let e = parse("--ros-args --params-file").unwrap_err().to_string();
        assert!(e.contains("--params-file"), "{e}");
        let e = parse("--ros-args --frobnicate").unwrap_err().to_string();
        assert!(e.contains("--frobnicate"), "{e}");
        let e = parse("--ros-args --log-level loud")
            .unwrap_err()
            .to_string();
        assert!(e.contains("loud"), "{e}");
        assert!(parse("--ros-args -p :=1").is_err());
        assert!(parse("--ros-args -r __ns").is_err());
    }

    #[test]
    fn ignored_flags_and_node_prefixed_rules() {
        let a = parse(
            "--ros-args --disable-rosout-logs --enclave /x -r other:__ns:=/no \
             -r coalition_node:__ns:=/yes -r fleet/pose:=/robots/pose --log-level coalition_node:=warn",
        )
        .unwrap();
        assert_eq!(a.namespace("coalition_node", "coalition_node"), "/yes");
        assert_eq!(a.node_name("coalition_node"), "coalition_node");
        assert_eq!(
            a.topic_remaps("coalition_node", "coalition_node"),
            vec![("fleet/pose".to_string(), "/robots/pose".to_string())]
        );
        assert_eq!(a.log_level.as_deref(), Some("warn"));
    }

    fn env(pairs: &[(&str, &str)]) -> Result<RosEnv, ArgsError> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        RosEnv::from_lookup(|k| m.get(k).cloned())
    }

    #[test]
    fn environment() {
        let e = env(&[]).unwrap();
        assert_eq!(e.domain_id, 0);
        assert_eq!(e.range, DiscoveryRange::SystemDefault);
        assert!(!e.localhost_only());
        assert_eq!(env(&[("ROS_DOMAIN_ID", "")]).unwrap().domain_id, 0);
        assert_eq!(env(&[("ROS_DOMAIN_ID", "42")]).unwrap().domain_id, 42);
        assert_eq!(env(&[("ROS_DOMAIN_ID", "232")]).unwrap().domain_id, 232);
        for bad in ["233", "-1", "x", "1.5"] {
            let e = env(&[("ROS_DOMAIN_ID", bad)]).unwrap_err().to_string();
            assert!(e.contains("ROS_DOMAIN_ID"), "{e}");
        }
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")])
            .unwrap()
            .localhost_only());
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "localhost")])
            .unwrap()
            .localhost_only());
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")])
            .unwrap()
            .localhost_only());
        assert!(!env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")])
            .unwrap()
            .localhost_only());
        assert!(!env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SYSTEM_DEFAULT")])
            .unwrap()
            .localhost_only());
        assert!(env(&[("ROS_LOCALHOST_ONLY", "1")])
            .unwrap()
            .localhost_only());
        assert!(!env(&[("ROS_LOCALHOST_ONLY", "0")])
            .unwrap()
            .localhost_only());
        assert!(env(&[
            ("ROS_LOCALHOST_ONLY", "1"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
        ])
        .unwrap()
        .localhost_only());
        let e = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "MOON")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("ROS_AUTOMATIC_DISCOVERY_RANGE"), "{e}");
    }
}
