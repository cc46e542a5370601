//! The node's subscriptions and publishers: each created with its QoS and
//! logged, and a publisher that counts its failures.
use log::{info, warn};
use ros2_client::qos::{Durability, History, QosProfile, Reliability};
use ros2_client::{Name, Node, Publisher, Subscription};
use rustdds::Topic;
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::app::{count_and_log_now, MAX_ROBOTS};
use crate::ros::marker_msgs::MarkerArray;
use crate::ros::msgs::{
    CoalitionAssignment, FleetStatus, JournalRecords, Leader, RobotBattery, RobotCapabilities,
    RobotPose, RobotStateSnapshot, RobotStateTransition, RosType, TaskEvent, TaskRequest,
};
use crate::ros::start_error::StartError;
use crate::ros::{names, qos};

use super::{Settings, SNAPSHOT_CHUNK};

fn describe(q: &QosProfile) -> String {
    format!(
        "{}, {}, {}",
        match q.reliability {
            Reliability::BestEffort => "best effort",
            Reliability::Reliable { .. } => "reliable",
        },
        match q.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient local",
        },
        match q.history {
            History::KeepLast { depth } => format!("keep last {depth}"),
            History::KeepAll => "keep all".to_string(),
        }
    )
}

/// An endpoint of `M` on `topic`, made by `make` on its topic (`doing` and
/// `done` say what it is, for the error and the log).
fn endpoint<M: RosType, T, E: std::fmt::Display>(
    node: &mut Node,
    (topic, qos): (&str, QosProfile),
    (doing, done): (&str, &str),
    make: impl FnOnce(&mut Node, &Topic, QosProfile) -> Result<T, E>,
) -> Result<T, StartError> {
    let name = Name::parse(topic).map_err(|e| StartError::name("topic", topic, &e))?;
    let t = node
        .create_topic(&name, M::type_name(), &qos)
        .map_err(|e| StartError::middleware(format!("create topic {topic}"))(&e))?;
    let made = make(node, &t, qos.clone())
        .map_err(|e| StartError::middleware(format!("{doing} {topic}"))(&e))?;
    let (package, type_name) = (M::PACKAGE, M::NAME);
    info!(
        "{done} {topic} [{package}/msg/{type_name}] ({})",
        describe(&qos)
    );
    Ok(made)
}

fn subscribe<M: RosType + DeserializeOwned + 'static>(
    node: &mut Node,
    topic: &str,
    qos: QosProfile,
) -> Result<Subscription<M>, StartError> {
    let names = ("subscribe to", "subscribed to");
    endpoint::<M, _, _>(node, (topic, qos), names, |n, t, q| {
        n.create_subscription::<M>(t, Some(q))
    })
}

fn advertise<M: RosType + Serialize>(
    node: &mut Node,
    topic: &str,
    qos: QosProfile,
) -> Result<Publisher<M>, StartError> {
    let names = ("publish on", "publishing on");
    endpoint::<M, _, _>(node, (topic, qos), names, |n, t, q| {
        n.create_publisher::<M>(t, Some(q))
    })
}

/// A publisher that counts and logs (sparingly) its failures.
pub(super) struct Out<M: Serialize> {
    pub(super) publisher: Publisher<M>,
    pub(super) topic: String,
    pub(super) failures: u64,
}

impl<M: Serialize> Out<M> {
    pub(super) async fn publish(&mut self, m: M) {
        if let Err(e) = self.publisher.async_publish(m).await {
            if count_and_log_now(&mut self.failures, 1000) {
                warn!(
                    "{}: publish failed ({} failure(s) so far): {e}",
                    self.topic, self.failures
                );
            }
        }
    }
}

pub(super) struct Subs {
    pub(super) caps: Subscription<RobotCapabilities>,
    pub(super) battery: Subscription<RobotBattery>,
    pub(super) pose: Subscription<RobotPose>,
    pub(super) requests: Subscription<TaskRequest>,
    pub(super) events: Subscription<TaskEvent>,
    pub(super) leader: Subscription<Leader>,
    pub(super) journal: Subscription<JournalRecords>,
}

pub(super) struct Outs {
    pub(super) assignments: Out<CoalitionAssignment>,
    pub(super) states: Out<RobotStateTransition>,
    pub(super) status: Out<FleetStatus>,
    pub(super) snapshot: Out<RobotStateSnapshot>,
    pub(super) leader: Out<Leader>,
    pub(super) journal: Out<JournalRecords>,
}

pub(super) struct Endpoints {
    pub(super) subs: Subs,
    pub(super) outs: Outs,
    /// The markers, published by a writer of their own.
    pub(super) markers: Out<MarkerArray>,
}

impl Endpoints {
    pub(super) fn create(node: &mut Node, s: &Settings) -> Result<Endpoints, StartError> {
        let t = |rel: &str| names::resolve(&s.namespace, rel, &s.remaps);
        let depth = usize::try_from(s.params.capabilities_depth).unwrap_or(1);
        fn out<M: Serialize>(topic: String, publisher: Publisher<M>) -> Out<M> {
            Out {
                publisher,
                topic,
                failures: 0,
            }
        }
        Ok(Endpoints {
            subs: Subs {
                caps: subscribe(node, &t(names::CAPABILITIES), qos::capabilities(depth))?,
                battery: subscribe(node, &t(names::BATTERY), qos::telemetry())?,
                pose: subscribe(node, &t(names::POSE), qos::telemetry())?,
                requests: subscribe(node, &t(names::TASK_REQUESTS), qos::task_input())?,
                events: subscribe(node, &t(names::TASK_EVENTS), qos::task_input())?,
                leader: subscribe(node, &t(names::LEADER), qos::leader())?,
                journal: subscribe(node, &t(names::JOURNAL), qos::journal())?,
            },
            outs: Outs {
                assignments: out(
                    t(names::ASSIGNMENTS),
                    advertise(node, &t(names::ASSIGNMENTS), qos::assignments())?,
                ),
                states: out(
                    t(names::ROBOT_STATES),
                    advertise(node, &t(names::ROBOT_STATES), qos::robot_states())?,
                ),
                status: out(
                    t(names::FLEET_STATUS),
                    advertise(node, &t(names::FLEET_STATUS), qos::fleet_status())?,
                ),
                snapshot: out(
                    t(names::ROBOT_STATES_SNAPSHOT),
                    advertise(
                        node,
                        &t(names::ROBOT_STATES_SNAPSHOT),
                        qos::robot_states_snapshot(MAX_ROBOTS.div_ceil(SNAPSHOT_CHUNK)),
                    )?,
                ),
                leader: out(
                    t(names::LEADER),
                    advertise(node, &t(names::LEADER), qos::leader())?,
                ),
                journal: out(
                    t(names::JOURNAL),
                    advertise(node, &t(names::JOURNAL), qos::journal())?,
                ),
            },
            markers: out(
                t(names::MARKERS),
                advertise(node, &t(names::MARKERS), qos::markers())?,
            ),
        })
    }
}
