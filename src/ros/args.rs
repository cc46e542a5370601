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

use crate::app::params::{parse_yaml_value, LogLevel, Value};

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
    pub params: Vec<(String, Value)>,
    /// `-r` arguments, in order.
    pub remaps: Vec<Remap>,
    /// `--log-level` (the last one for the node).
    pub log_level: Option<LogLevel>,
    /// `--log-level rustdds:=LEVEL` / `ros2_client:=LEVEL`: the middleware
    /// libraries' levels, in order.
    pub library_levels: Vec<(String, LogLevel)>,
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
        let mut args = args.into_iter().map(Into::into);
        let mut out = RosArgs::default();
        let mut in_ros = false;
        while let Some(a) = args.next() {
            match (in_ros, a.as_str()) {
                (_, "--ros-args") => in_ros = true,
                (true, "--") => in_ros = false,
                (true, flag) => out.ros_arg(flag, &mut args)?,
                (false, "-h" | "--help") => out.help = true,
                (false, other) => {
                    return Err(ArgsError::Arg(format!(
                        "unexpected argument {other:?} (ROS arguments go after --ros-args)"
                    )))
                }
            }
        }
        Ok(out)
    }

    /// One argument of a ROS section; its value, if it takes one, is the
    /// next of `rest`.
    fn ros_arg(
        &mut self,
        flag: &str,
        rest: &mut impl Iterator<Item = String>,
    ) -> Result<(), ArgsError> {
        let mut value = || {
            rest.next()
                .ok_or_else(|| ArgsError::Arg(format!("{flag} needs a value")))
        };
        match flag {
            "--params-file" => self.params_files.push(PathBuf::from(value()?)),
            "-p" | "--param" => self.params.push(param(flag, &value()?)?),
            "-r" | "--remap" => self.remaps.push(remap(flag, &value()?)?),
            "--log-level" => self.log_level_arg(&value()?)?,
            "--enable-rosout-logs"
            | "--disable-rosout-logs"
            | "--enable-stdout-logs"
            | "--disable-stdout-logs"
            | "--enable-external-lib-logs"
            | "--disable-external-lib-logs" => {}
            "--log-config-file" | "-e" | "--enclave" => {
                value()?;
            }
            other => return Err(ArgsError::Arg(format!("unknown ROS argument {other:?}"))),
        }
        Ok(())
    }

    /// `--log-level LEVEL` (the node's) or `--log-level NAME:=LEVEL` (NAME
    /// `rustdds` or `ros2_client`: that library's; any other: the node's).
    fn log_level_arg(&mut self, v: &str) -> Result<(), ArgsError> {
        let (logger, level) = match v.split_once(":=") {
            Some((n, l)) => (Some(n), l),
            None => (None, v),
        };
        let level = LogLevel::parse(level).ok_or_else(|| {
            ArgsError::Arg(format!(
                "--log-level {v}: expected debug, info, warn, error or fatal"
            ))
        })?;
        match logger {
            Some(lib @ ("rustdds" | "ros2_client")) => {
                self.library_levels.push((lib.to_string(), level))
            }
            _ => self.log_level = Some(level),
        }
        Ok(())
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

/// `-p NAME:=VALUE`, the value typed as YAML.
fn param(flag: &str, v: &str) -> Result<(String, Value), ArgsError> {
    let (name, val) = split_assignment(flag, v)?;
    if name.contains(':') {
        return Err(ArgsError::Arg(format!(
            "{flag} {v}: a parameter name cannot contain ':'"
        )));
    }
    let typed = parse_yaml_value(&val)
        .map_err(|e| ArgsError::Arg(format!("{flag} {v}: parameter '{name}': {e}")))?;
    Ok((name, typed))
}

/// `-r [NODE:]FROM:=TO`.
fn remap(flag: &str, v: &str) -> Result<Remap, ArgsError> {
    let (from, to) = split_assignment(flag, v)?;
    let (node, from) = match from.split_once(':') {
        Some((node, f)) => (Some(node.to_string()), f.to_string()),
        None => (None, from),
    };
    Ok(Remap { node, from, to })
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
                ("population".into(), Value::Integer(50)),
                ("w".into(), Value::Double(0.5)),
                ("algorithm".into(), Value::String("nsga2".into())),
                ("flag".into(), Value::Boolean(true)),
            ]
        );
        assert_eq!(a.node_name("coalition_node"), "planner");
        assert_eq!(a.namespace("coalition_node", "planner"), "/team1");
        assert_eq!(a.log_level, Some(LogLevel::Debug));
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
    fn an_unknown_enum_value_on_the_command_line_names_the_allowed_values() {
        let a = parse("--ros-args -p algorithm:=foo").unwrap();
        let e = crate::app::params::load(&[], &a.params, "/", "n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter 'algorithm' (-p): must be qmopso, nsga2, spea2 or exact, got \"foo\""
        );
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
        assert_eq!(a.log_level, Some(LogLevel::Warn));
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
