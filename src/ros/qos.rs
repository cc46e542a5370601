//! QoS of every endpoint, per the spec's table (`ros-interface.md`).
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

    /// The table of `ros-interface.md`, as literals (reliable, transient local,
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
        assert_eq!(telemetry().deadline, None);
    }
}
