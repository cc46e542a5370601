//! Every ROS name the node uses, in one place (as Open-RMF keeps its topic
//! names), and the rules for node names and namespaces.
//!
//! Topic names are relative, so the node's namespace applies. ros2-client turns
//! a relative name on a root-namespace node into `rt//name`, so the node always
//! builds the absolute name itself with [`absolute`].

/// Robot capabilities (in).
pub const CAPABILITIES: &str = "fleet/capabilities";
/// Robot battery (in).
pub const BATTERY: &str = "fleet/battery";
/// Robot pose (in).
pub const POSE: &str = "fleet/pose";
/// Task requests (in).
pub const TASK_REQUESTS: &str = "coalition/task_requests";
/// Task events (in).
pub const TASK_EVENTS: &str = "coalition/task_events";
/// Assignments (out).
pub const ASSIGNMENTS: &str = "coalition/assignments";
/// Robot state transitions (out).
pub const ROBOT_STATES: &str = "coalition/robot_states";
/// Periodic fleet status (out).
pub const FLEET_STATUS: &str = "coalition/fleet_status";
/// RViz markers of the fleet and the tasks (`visualization_msgs/MarkerArray`).
pub const MARKERS: &str = "coalition/markers";
/// Every robot's state in chunks, for late or lagging clients (out).
pub const ROBOT_STATES_SNAPSHOT: &str = "coalition/robot_states_snapshot";

/// The instances' announcements (in and out, `coalition_msgs/Leader`).
pub const LEADER: &str = "coalition/leader";
/// The active instance's journal records, for its standbys (in and out).
pub const JOURNAL: &str = "coalition/journal";

/// The node's default name.
pub const DEFAULT_NODE_NAME: &str = "coalition_node";

/// The absolute name of the relative `name` under `namespace` (`/` is the
/// root): `absolute("/", "fleet/pose") == "/fleet/pose"`,
/// `absolute("/team1", "fleet/pose") == "/team1/fleet/pose"`.
pub fn absolute(namespace: &str, name: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    let name = name.trim_start_matches('/');
    format!("{ns}/{name}")
}

/// What is wrong with a node name or a namespace.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NameError {
    /// No node name at all.
    #[error("the node name is empty")]
    Empty,
    /// A node name starting with a character other than a letter or `_`.
    #[error("node name {0:?} must not start with {1:?}")]
    NodeStart(String, char),
    /// A namespace token (`ns`, the token, its first character) likewise.
    #[error("namespace {0:?}: token {1:?} must not start with {2:?}")]
    TokenStart(String, String, char),
    /// A character, `__` or `//` that ROS names do not allow.
    #[error("{kind} {name:?} contains {what}")]
    Contains {
        /// "node name" or "namespace".
        kind: &'static str,
        /// The name as given.
        name: String,
        /// What it contains, quoted.
        what: String,
    },
}

/// Why a token is not `[A-Za-z_][A-Za-z0-9_]*` without `__`.
enum Fault {
    Empty,
    Start(char),
    /// What it contains, quoted.
    Contains(String),
}

fn check_token(tok: &str) -> Result<(), Fault> {
    let mut chars = tok.chars();
    match chars.next() {
        None => return Err(Fault::Empty),
        Some(c) if c.is_ascii_alphabetic() || c == '_' => {}
        Some(c) => return Err(Fault::Start(c)),
    }
    if let Some(c) = chars.find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
        return Err(Fault::Contains(format!("{c:?}")));
    }
    if tok.contains("__") {
        return Err(Fault::Contains("\"__\"".into()));
    }
    Ok(())
}

/// Checks a node name: `[A-Za-z_][A-Za-z0-9_]*`, no `__`.
pub fn check_node_name(name: &str) -> Result<(), NameError> {
    let contains = |what| NameError::Contains {
        kind: "node name",
        name: name.to_string(),
        what,
    };
    check_token(name).map_err(|e| match e {
        Fault::Start(c) => NameError::NodeStart(name.to_string(), c),
        Fault::Empty => NameError::Empty,
        Fault::Contains(what) => contains(what),
    })
}

/// Normalizes and checks a namespace: the result is absolute and has no
/// trailing slash (`/` for the root). A relative namespace (`team1`) is taken
/// as absolute (`/team1`).
pub fn normalize_namespace(ns: &str) -> Result<String, NameError> {
    let trimmed = ns.trim_matches('/');
    if trimmed.is_empty() {
        return Ok("/".into());
    }
    let contains = |what: String| NameError::Contains {
        kind: "namespace",
        name: ns.to_string(),
        what,
    };
    for tok in trimmed.split('/') {
        check_token(tok).map_err(|e| match e {
            Fault::Start(c) => NameError::TokenStart(ns.to_string(), tok.to_string(), c),
            Fault::Empty => contains("\"//\"".into()),
            Fault::Contains(what) => contains(what),
        })?;
    }
    Ok(format!("/{trimmed}"))
}

/// The absolute name of the relative topic `name` under `namespace`, after the
/// remapping rules `(from, to)` (relative sides resolved against the
/// namespace; the last matching rule wins).
pub fn resolve(namespace: &str, name: &str, remaps: &[(String, String)]) -> String {
    let full = |n: &str| {
        if n.starts_with('/') {
            n.to_string()
        } else {
            absolute(namespace, n)
        }
    };
    let default = absolute(namespace, name);
    let mut out = default.clone();
    for (from, to) in remaps {
        if full(from) == default {
            out = full(to);
        }
    }
    out
}

/// The fully qualified node name `/ns/name`.
pub fn fully_qualified(namespace: &str, name: &str) -> String {
    absolute(namespace, name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_names() {
        assert_eq!(absolute("/", CAPABILITIES), "/fleet/capabilities");
        assert_eq!(absolute("/team1", POSE), "/team1/fleet/pose");
        assert_eq!(
            absolute("/a/b/", TASK_REQUESTS),
            "/a/b/coalition/task_requests"
        );
        assert_eq!(fully_qualified("/", DEFAULT_NODE_NAME), "/coalition_node");
    }

    #[test]
    fn remapping() {
        let r = vec![
            ("fleet/pose".to_string(), "/robots/pose".to_string()),
            ("/team1/fleet/battery".to_string(), "power".to_string()),
        ];
        assert_eq!(resolve("/team1", POSE, &r), "/robots/pose");
        assert_eq!(resolve("/team1", BATTERY, &r), "/team1/power");
        assert_eq!(resolve("/", BATTERY, &r), "/fleet/battery");
        assert_eq!(resolve("/", CAPABILITIES, &[]), "/fleet/capabilities");
    }

    #[test]
    fn every_topic_parses_as_a_ros_name() {
        for t in [
            CAPABILITIES,
            BATTERY,
            POSE,
            TASK_REQUESTS,
            TASK_EVENTS,
            ASSIGNMENTS,
            ROBOT_STATES,
            FLEET_STATUS,
            ROBOT_STATES_SNAPSHOT,
        ] {
            let n = ros2_client::Name::parse(&absolute("/ns", t)).expect("valid");
            assert!(n.is_absolute());
            assert_eq!(n.to_string(), format!("/ns/{t}"));
        }
    }

    #[test]
    fn node_names_and_namespaces() {
        assert!(check_node_name("coalition_node").is_ok());
        assert!(check_node_name("_x1").is_ok());
        assert!(check_node_name("").is_err());
        assert!(check_node_name("1abc").is_err());
        assert!(check_node_name("a-b").is_err());
        assert!(check_node_name("a__b").is_err());
        assert_eq!(normalize_namespace("/").unwrap(), "/");
        assert_eq!(normalize_namespace("").unwrap(), "/");
        assert_eq!(normalize_namespace("/team1/").unwrap(), "/team1");
        assert_eq!(normalize_namespace("team1/sub").unwrap(), "/team1/sub");
        assert!(normalize_namespace("/a//b").is_err());
        assert!(normalize_namespace("/9a").is_err());
        assert!(normalize_namespace("/a b").is_err());
        // the messages name the name and what is wrong with it
        let msg = |r: Result<(), NameError>| r.unwrap_err().to_string();
        assert_eq!(msg(check_node_name("")), "the node name is empty");
        assert_eq!(
            msg(check_node_name("1abc")),
            "node name \"1abc\" must not start with '1'"
        );
        assert_eq!(
            msg(check_node_name("a-b")),
            "node name \"a-b\" contains '-'"
        );
        assert_eq!(
            msg(check_node_name("a__b")),
            "node name \"a__b\" contains \"__\""
        );
        let ns = |n| normalize_namespace(n).unwrap_err().to_string();
        assert_eq!(ns("/a//b"), "namespace \"/a//b\" contains \"//\"");
        assert_eq!(
            ns("/9a"),
            "namespace \"/9a\": token \"9a\" must not start with '9'"
        );
        assert_eq!(ns("/a b"), "namespace \"/a b\" contains ' '");
        assert_eq!(ns("/a__b"), "namespace \"/a__b\" contains \"__\"");
    }
}
