//! QoS of every endpoint, per the topic table of `docs/interface.md`.
//!
//! Subscriptions always get an explicit QoS. RustDDS caps a `KeepAll` reader
//! cache at 64 samples, so every reader is `KeepLast` with a large depth.
use std::time::Duration;

use ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};

/// Depth of the best-effort battery and pose readers: a burst of one message
/// per robot from 10,000 robots must fit.
pub const TELEMETRY_DEPTH: usize = 10_000;
/// Depth of the assignments writer (what a late subscriber gets), and the
/// spec's depth of the task request and task event topics.
pub const TASK_DEPTH: usize = 100;

/// Depth of the task request and task event readers: deeper than the spec's
/// 100 (depth is not part of QoS matching), because a reliable keep-last
/// reader that is not read in time loses samples, and a burst of 1,000
/// requests on a busy two-core machine can outrun the event loop by more
/// than 100 (the burst test of the reliability suite). A request is a few hundred bytes.
pub const TASK_INPUT_DEPTH: usize = 10_000;
/// Depth of the robot state transition writer.
pub const ROBOT_STATES_DEPTH: usize = 1000;
/// How long a reliable write of the node may wait for room in the send
/// window. RustDDS lets 8192 samples be unacknowledged and a reader's
/// acknowledgement may wait for the next heartbeat (up to 1 s), so a burst of
/// transitions (two per candidate and request) can fill the window; the writes
/// run on a publishing thread of their own, so waiting does not stall the event
/// loop, and nothing is lost to a short wait. Not part of QoS matching.
pub const WRITER_WAIT: Duration = Duration::from_secs(2);

fn profile(reliable: bool, transient_local: bool, depth: usize) -> QosProfile {
    let base = QosProfile::subscription_default().history(History::KeepLast {
        depth: depth.max(1),
    });
    let base = if reliable {
        base.reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
    } else {
        base.reliability(Reliability::BestEffort)
    };
    base.durability(if transient_local {
        Durability::TransientLocal
    } else {
        Durability::Volatile
    })
}

/// `fleet/capabilities` reader: reliable, transient local, keep last `depth`
/// (the `capabilities_depth` parameter).
pub fn capabilities(depth: usize) -> QosProfile {
    profile(true, true, depth)
}

/// `fleet/battery` and `fleet/pose` readers: best effort (matches reliable and
/// best-effort publishers), volatile, keep last [`TELEMETRY_DEPTH`].
pub fn telemetry() -> QosProfile {
    profile(false, false, TELEMETRY_DEPTH)
}

/// `coalition/task_requests` and `coalition/task_events` readers: reliable,
/// volatile, keep last [`TASK_INPUT_DEPTH`].
pub fn task_input() -> QosProfile {
    profile(true, false, TASK_INPUT_DEPTH)
}

fn writer(transient_local: bool, depth: usize) -> QosProfile {
    profile(true, transient_local, depth).reliability(Reliability::Reliable {
        when_full: WhenFull::Wait(WRITER_WAIT),
    })
}

/// `coalition/assignments` writer: reliable, transient local, keep last 100.
pub fn assignments() -> QosProfile {
    writer(true, TASK_DEPTH)
}

/// `coalition/robot_states` writer: reliable, volatile, keep last 1000.
pub fn robot_states() -> QosProfile {
    writer(false, ROBOT_STATES_DEPTH)
}

/// `coalition/robot_states_snapshot` writer: reliable, transient local, keep
/// last `depth` (the chunks of the largest snapshot), so a late joiner gets
/// the latest snapshot whole.
pub fn robot_states_snapshot(depth: usize) -> QosProfile {
    writer(true, depth.max(1))
}

/// `coalition/fleet_status` writer: reliable, transient local, keep last 1.
pub fn fleet_status() -> QosProfile {
    writer(true, 1)
}

/// The parameter services' requests and replies: reliable, volatile, keep
/// last 10 (rclcpp's service default).
pub fn services() -> QosProfile {
    profile(true, false, 10)
}

/// Depth of the `coalition/markers` writer: every chunk of several marker
/// updates (see `markers`).
pub const MARKERS_DEPTH: usize = 100;

/// `coalition/markers`: reliable, volatile, keep last [`MARKERS_DEPTH`]
/// (what RViz's MarkerArray display subscribes with matches it).
pub fn markers() -> QosProfile {
    writer(false, MARKERS_DEPTH)
}

/// `coalition/leader`, read and written by every instance: reliable,
/// volatile, keep last 100 (announcements are periodic: a late reader needs
/// none of the old ones).
pub fn leader() -> QosProfile {
    writer(false, TASK_DEPTH)
}

/// `coalition/journal`, read and written by every instance: reliable,
/// volatile, keep last 1000 batches (a standby that misses one asks for the
/// records again from where it is).
pub fn journal() -> QosProfile {
    writer(false, ROBOT_STATES_DEPTH)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(q: &QosProfile) -> (bool, bool, usize) {
        let depth = match q.history {
            History::KeepLast { depth } => depth,
            History::KeepAll => 0,
        };
        (
            matches!(q.reliability, Reliability::Reliable { .. }),
            q.durability == Durability::TransientLocal,
            depth,
        )
    }

    /// The QoS column of one row of the topic table: (reliable, transient
    /// local, depth), the depth the first number after "keep last".
    fn row_shape(qos: &str) -> (bool, bool, usize) {
        let depth = qos
            .split("keep last ")
            .nth(1)
            .and_then(|rest| {
                let digits: String = rest
                    .trim_start_matches(|c: char| !c.is_ascii_digit())
                    .chars()
                    .take_while(|c| c.is_ascii_digit() || *c == ',')
                    .filter(|c| *c != ',')
                    .collect();
                digits.parse().ok()
            })
            .unwrap_or_else(|| panic!("no depth in {qos:?}"));
        assert!(
            qos.starts_with("reliable") || qos.starts_with("best effort"),
            "{qos}"
        );
        assert!(
            qos.contains("transient local") || qos.contains("volatile"),
            "{qos}"
        );
        (
            qos.starts_with("reliable"),
            qos.contains("transient local"),
            depth,
        )
    }

    /// Every row of the topic table of `docs/interface.md` is the QoS the node
    /// gives that endpoint, and every endpoint has a row (both ways).
    #[test]
    fn every_row_of_the_docs_topic_table_is_the_endpoints_qos() {
        use crate::ros::names;
        let doc =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/interface.md"))
                .expect("docs/interface.md");
        let section = doc
            .split("\n## Topics and QoS\n")
            .nth(1)
            .expect("the topic section");
        let rows: Vec<(String, String)> = section
            .split("\n## ")
            .next()
            .unwrap_or("")
            .lines()
            .filter_map(|l| l.strip_prefix("| `"))
            .map(|l| {
                let cells: Vec<&str> = l.split(" | ").collect();
                let topic = cells[0].trim_end_matches('`').to_string();
                (topic, cells[3].trim_end_matches(" |").trim().to_string())
            })
            .collect();
        let snapshot_depth = crate::app::MAX_ROBOTS.div_ceil(crate::ros::node::SNAPSHOT_CHUNK);
        let endpoints = [
            (names::CAPABILITIES, capabilities(10_000)),
            (names::BATTERY, telemetry()),
            (names::POSE, telemetry()),
            (names::TASK_REQUESTS, task_input()),
            (names::TASK_EVENTS, task_input()),
            (names::ASSIGNMENTS, assignments()),
            (names::ROBOT_STATES, robot_states()),
            (names::FLEET_STATUS, fleet_status()),
            (
                names::ROBOT_STATES_SNAPSHOT,
                robot_states_snapshot(snapshot_depth),
            ),
            (names::MARKERS, markers()),
            (names::LEADER, leader()),
            (names::JOURNAL, journal()),
        ];
        assert_eq!(rows.len(), endpoints.len(), "{rows:?}");
        for (topic, q) in &endpoints {
            let row = rows.iter().find(|(t, _)| t == topic);
            let (_, text) = row.unwrap_or_else(|| panic!("{topic} has no row"));
            assert_eq!(shape(q), row_shape(text), "{topic}: {text}");
        }
    }

    /// The topic table of `docs/interface.md`, as literals (reliable, transient local,
    /// depth), so that a changed constant fails here instead of moving the
    /// expectation with it.
    #[test]
    fn qos_table_of_the_spec() {
        assert_eq!(shape(&capabilities(10_000)), (true, true, 10_000));
        assert_eq!(shape(&capabilities(0)), (true, true, 1));
        assert_eq!(shape(&telemetry()), (false, false, 10_000));
        // The spec's task topics keep last 100; the reader is deliberately
        // deeper (depth is not part of QoS matching), never shallower.
        assert_eq!(shape(&task_input()), (true, false, 10_000));
        assert!(shape(&task_input()).2 >= 100);
        assert_eq!(shape(&assignments()), (true, true, 100));
        assert_eq!(shape(&robot_states()), (true, false, 1000));
        assert_eq!(shape(&fleet_status()), (true, true, 1));
        assert_eq!(shape(&leader()), (true, false, 100));
        assert_eq!(shape(&journal()), (true, false, 1000));
        assert_eq!(telemetry().deadline, None);
    }
}
