"""A pure Eclipse Cyclone DDS participant (the `cyclonedds` Python binding,
which ships the C library) talking to the node as a ROS 2 graph on
rmw_cyclonedds_cpp would: the ROS 2 wire mapping by hand (topic
`rt/<ns>/<topic>`, type `<pkg>::msg::dds_::<Type>_`, plain CDR), the
messages as `IdlStruct`s with the ROS 2 type names.

No rclpy here. Waiting never sleeps for a fixed time: `CycloneSession.wait_until`
re-checks its condition after each `poll()` (which takes whatever arrived) and
waits at most POLL_S between checks.
"""


import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Sequence

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float32, float64, int32, sequence, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from .session import WaitTimeout

POLL_S = 0.02

# Loopback only (the test namespace has nothing else), multicast allowed on it.
CONFIG = """<CycloneDDS><Domain id="any"><General>
<Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces>
<AllowMulticast>true</AllowMulticast></General></Domain></CycloneDDS>"""


def _msg(pkg: str, name: str) -> str:
    return f"{pkg}::msg::dds_::{name}_"


@dataclass
class Time(IdlStruct, typename=_msg("builtin_interfaces", "Time")):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename=_msg("std_msgs", "Header")):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Point(IdlStruct, typename=_msg("geometry_msgs", "Point")):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class RobotCapabilities(IdlStruct, typename=_msg("coalition_msgs", "RobotCapabilities")):
    header: Header
    robot_id: str
    sensing: sequence[float64]
    actuating: sequence[float64]
    speed: float64
    deployment_cost: float64


@dataclass
class RobotBattery(IdlStruct, typename=_msg("coalition_msgs", "RobotBattery")):
    header: Header
    robot_id: str
    percentage: float32


@dataclass
class RobotPose(IdlStruct, typename=_msg("coalition_msgs", "RobotPose")):
    header: Header
    robot_id: str
    position: Point


@dataclass
class SubTask(IdlStruct, typename=_msg("coalition_msgs", "SubTask")):
    name: str
    sensing: sequence[float64]
    actuating: sequence[float64]


@dataclass
class LocationalConstraint(IdlStruct, typename=_msg("coalition_msgs", "LocationalConstraint")):
    sensor: uint32
    actuator: uint32
    relation: uint8


@dataclass
class TaskRequest(IdlStruct, typename=_msg("coalition_msgs", "TaskRequest")):
    header: Header
    task_id: str
    target: Point
    subtasks: sequence[SubTask]
    locational_constraints: sequence[LocationalConstraint]
    max_robots: uint32 = 0
    max_time: float64 = 0.0
    max_cost: float64 = 0.0
    min_battery: float32 = -1.0
    weight_time: float64 = 0.0
    weight_cost: float64 = 0.0
    weight_robots: float64 = 0.0
    coverage: uint8 = 0
    priority: uint8 = 0
    deadline: float64 = 0.0


@dataclass
class TaskEvent(IdlStruct, typename=_msg("coalition_msgs", "TaskEvent")):
    header: Header
    task_id: str
    event: uint8
    robot_ids: sequence[str]


@dataclass
class SubTaskAssignment(IdlStruct, typename=_msg("coalition_msgs", "SubTaskAssignment")):
    name: str
    robot_ids: sequence[str]
    covered: bool


@dataclass
class CoalitionAssignment(IdlStruct, typename=_msg("coalition_msgs", "CoalitionAssignment")):
    header: Header
    task_id: str
    status: uint8
    reason: str
    robot_ids: sequence[str]
    subtasks: sequence[SubTaskAssignment]
    time: float64
    cost: float64
    robot_count: uint32
    candidates: uint32
    front_size: uint32
    solve_seconds: float64
    algorithm: str
    revision: uint32
    term: uint32


@dataclass
class RobotStateTransition(IdlStruct, typename=_msg("coalition_msgs", "RobotStateTransition")):
    header: Header
    robot_id: str
    from_state: uint8
    to_state: uint8
    task_id: str
    reason: str
    term: uint32


@dataclass
class FleetStatus(IdlStruct, typename=_msg("coalition_msgs", "FleetStatus")):
    header: Header
    robots_known: uint32
    idle: uint32
    allocated: uint32
    busy: uint32
    offline: uint32
    tasks_queued: uint32
    tasks_active: uint32


# -- visualization_msgs/MarkerArray (Jazzy) ---------------------------------------------
@dataclass
class Quaternion(IdlStruct, typename=_msg("geometry_msgs", "Quaternion")):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename=_msg("geometry_msgs", "Pose")):
    position: Point
    orientation: Quaternion


@dataclass
class Vector3(IdlStruct, typename=_msg("geometry_msgs", "Vector3")):
    x: float64
    y: float64
    z: float64


@dataclass
class ColorRGBA(IdlStruct, typename=_msg("std_msgs", "ColorRGBA")):
    r: float32
    g: float32
    b: float32
    a: float32


@dataclass
class Duration(IdlStruct, typename=_msg("builtin_interfaces", "Duration")):
    sec: int32
    nanosec: uint32


@dataclass
class CompressedImage(IdlStruct, typename=_msg("sensor_msgs", "CompressedImage")):
    header: Header
    format: str
    data: sequence[uint8]


@dataclass
class UVCoordinate(IdlStruct, typename=_msg("visualization_msgs", "UVCoordinate")):
    u: float32
    v: float32


@dataclass
class MeshFile(IdlStruct, typename=_msg("visualization_msgs", "MeshFile")):
    filename: str
    data: sequence[uint8]


@dataclass
class Marker(IdlStruct, typename=_msg("visualization_msgs", "Marker")):
    header: Header
    ns: str
    id: int32
    type: int32
    action: int32
    pose: Pose
    scale: Vector3
    color: ColorRGBA
    lifetime: Duration
    frame_locked: bool
    points: sequence[Point]
    colors: sequence[ColorRGBA]
    texture_resource: str
    texture: CompressedImage
    uv_coordinates: sequence[UVCoordinate]
    text: str
    mesh_resource: str
    mesh_file: MeshFile
    mesh_use_embedded_materials: bool


@dataclass
class MarkerArray(IdlStruct, typename=_msg("visualization_msgs", "MarkerArray")):
    markers: sequence[Marker]


def qos(depth: int, reliable: bool = True, transient_local: bool = False) -> Qos:
    """A keep-last QoS as the harness's rclpy endpoints use."""
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)) if reliable else Policy.Reliability.BestEffort,
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.History.KeepLast(depth),
    )


def dds_topic(namespace: str, relative: str) -> str:
    """The DDS topic of a ROS topic: `rt` + its absolute name."""
    ns = "/" + namespace.strip("/")
    return f"rt/{relative}" if ns == "/" else f"rt{ns}/{relative}"


class Collector:
    """Every sample of one DataReader, in arrival order (filled by `poll`)."""

    def __init__(self, reader: DataReader):
        self.reader = reader
        self.items: List[Any] = []

    def poll(self) -> None:
        while True:
            batch = self.reader.take(N=1000)
            if not batch:
                return
            self.items.extend(batch)


class CycloneSession:
    """One Cyclone DDS participant in `domain_id`, its readers and writers."""

    def __init__(self, domain_id: int):
        self.domain = Domain(domain_id, CONFIG)
        self.participant = DomainParticipant(domain_id)
        self.collectors: List[Collector] = []
        self.lock = threading.Lock()  # writers are used from the fleet thread too
        self.publications = Collector(BuiltinDataReader(self.participant, BuiltinTopicDcpsPublication))
        self.subscriptions = Collector(BuiltinDataReader(self.participant, BuiltinTopicDcpsSubscription))
        self.collectors += [self.publications, self.subscriptions]

    def reader(self, topic: str, data_type, q: Qos) -> Collector:
        c = Collector(DataReader(self.participant, Topic(self.participant, topic, data_type), qos=q))
        self.collectors.append(c)
        return c

    def writer(self, topic: str, data_type, q: Qos) -> DataWriter:
        return DataWriter(self.participant, Topic(self.participant, topic, data_type), qos=q)

    def poll(self) -> None:
        for c in list(self.collectors):
            c.poll()

    def wait_until(self, predicate: Callable[[], Any], timeout: float, what: str) -> Any:
        deadline = time.monotonic() + timeout
        while True:
            self.poll()
            value = predicate()
            if value:
                return value
            if time.monotonic() >= deadline:
                raise WaitTimeout(f"timed out after {timeout:.1f}s waiting for {what}")
            time.sleep(POLL_S)


class CycloneFleet:
    """The robots' side over Cyclone: capabilities once (transient local),
    battery and pose every `period_s` from a thread of its own."""

    def __init__(self, session: CycloneSession, robots: Sequence, namespace: str = "/", period_s: float = 0.25):
        self.session = session
        self.robots = {r.id: r for r in robots}
        self.period_s = period_s
        self.capabilities = session.writer(dds_topic(namespace, "fleet/capabilities"), RobotCapabilities,
                                           qos(max(1, len(robots)), transient_local=True))
        self.battery = session.writer(dds_topic(namespace, "fleet/battery"), RobotBattery, qos(1000, reliable=False))
        self.pose = session.writer(dds_topic(namespace, "fleet/pose"), RobotPose, qos(1000, reliable=False))
        self.rounds = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="cyclone-fleet", daemon=True)

    def start(self) -> "CycloneFleet":
        for r in self.robots.values():
            self.capabilities.write(RobotCapabilities(Header(), r.id, list(map(float, r.sensing)),
                                                      list(map(float, r.actuating)), float(r.speed), float(r.cost)))
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set():
            for r in self.robots.values():
                self.battery.write(RobotBattery(Header(), r.id, float(r.battery)))
                self.pose.write(RobotPose(Header(), r.id, Point(*map(float, r.position))))
            self.rounds += 1
            self._stop.wait(self.period_s)

    def stop(self) -> None:
        self._stop.set()
        if self._thread.ident is not None:  # started
            self._thread.join(timeout=10.0)


def endpoints_of(collector: Collector, prefix: str) -> Dict[str, Any]:
    """topic name -> the last announced endpoint whose topic starts with `prefix`."""
    return {e.topic_name: e for e in collector.items if e.topic_name.startswith(prefix)}
