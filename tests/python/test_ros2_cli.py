"""The node through the real `ros2` command line, as a ROS 2 user meets it:
`ros2 node/topic/param`, `ros2 run coalition coalition_node` and `ros2 launch
coalition coalition.launch.py` (installed by launch_scripts/setup.sh into the
venv prefix; launch_scripts/netns_run.sh puts .venv/bin first on PATH and sets
AMENT_PREFIX_PATH).

One node with a small fleet serves the graph, topic and parameter tests (a
module fixture: each `ros2` call costs a Python start and a discovery); `ros2
run` and `ros2 launch` start nodes of their own in fresh DDS domains."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
import yaml

from coalition_msgs.msg import CoalitionAssignment

from harness import Rig, RosSession, TaskClient, generate_robots, make_request
from harness.node_proc import REPO_ROOT
from harness.outputs import NodeOutputs

NODE = "/coalition_node"
ROBOTS = 30
PARAMS_FILE = REPO_ROOT / "params" / "coalition_node.yaml"


def ros2_executable() -> str:
    found = shutil.which("ros2")
    if found:
        return found
    return str(REPO_ROOT / ".venv" / "bin" / "ros2")


def ros2(domain_id: int, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    """`ros2 ARGS` in DDS domain `domain_id`; stdout and stderr captured."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    return subprocess.run([ros2_executable(), *args], capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=REPO_ROOT)


def ros2_ok(domain_id: int, *args: str, timeout: float = 60.0) -> str:
    r = ros2(domain_id, *args, timeout=timeout)
    assert r.returncode == 0, f"ros2 {' '.join(args)}: exit {r.returncode}\n{r.stdout}\n{r.stderr}"
    # `ros2 param set` reports a refusal on stderr with exit code 0.
    return r.stdout + r.stderr


def eventually(domain_id: int, args, accept, what: str, timeout: float = 30.0) -> str:
    """Repeats `ros2 ARGS` until `accept(stdout)` (discovery takes a moment)."""
    deadline = time.monotonic() + timeout
    last = None
    while True:
        last = ros2(domain_id, *args)
        if last.returncode == 0 and accept(last.stdout):
            return last.stdout
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: `ros2 {' '.join(args)}` never gave it; last exit {last.returncode}:\n"
                                 f"{last.stdout}\n{last.stderr}")
        time.sleep(0.5)


def parameter_names() -> list:
    with open(PARAMS_FILE) as f:
        return list(yaml.safe_load(f)["coalition_node"]["ros__parameters"])


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """The node (status every 0.2 s, markers at 2 Hz) with 30 robots, ready."""
    with RosSession() as s:
        rig = Rig(s, tmp_path_factory.mktemp("ros2_cli"))
        rig.start_node(["-p", "markers_rate_hz:=2.0"])
        rig.start_fleet(generate_robots(ROBOTS, seed=5), period_s=0.25)
        rig.wait_ready()
        yield rig
        rig.close()


# -- graph ---------------------------------------------------------------------------
def test_ros2_node_list_and_info(live):
    d = live.session.domain_id
    eventually(d, ["node", "list", "--no-daemon"], lambda out: NODE in out.split(), "the node in `ros2 node list`")
    info = eventually(d, ["node", "info", NODE, "--no-daemon"], lambda out: "/coalition/markers" in out,
                      "the node's endpoints in `ros2 node info`")
    for line in ["/fleet/capabilities: coalition_msgs/msg/RobotCapabilities",
                 "/coalition/task_requests: coalition_msgs/msg/TaskRequest",
                 "/coalition/assignments: coalition_msgs/msg/CoalitionAssignment",
                 "/coalition/markers: visualization_msgs/msg/MarkerArray",
                 f"{NODE}/describe_parameters: rcl_interfaces/srv/DescribeParameters",
                 f"{NODE}/set_parameters: rcl_interfaces/srv/SetParameters"]:
        assert line in info, f"`ros2 node info` lacks {line!r}:\n{info}"


def test_ros2_topic_list_shows_types(live):
    out = eventually(live.session.domain_id, ["topic", "list", "-t", "--no-daemon"],
                     lambda o: "/coalition/markers" in o, "the node's topics")
    for topic, ty in [("/fleet/battery", "coalition_msgs/msg/RobotBattery"),
                      ("/fleet/pose", "coalition_msgs/msg/RobotPose"),
                      ("/coalition/task_events", "coalition_msgs/msg/TaskEvent"),
                      ("/coalition/robot_states", "coalition_msgs/msg/RobotStateTransition"),
                      ("/coalition/fleet_status", "coalition_msgs/msg/FleetStatus"),
                      ("/coalition/markers", "visualization_msgs/msg/MarkerArray")]:
        assert f"{topic} [{ty}]" in out, f"{topic} [{ty}] missing:\n{out}"


def interface_topic_rows():
    """(topic, direction, reliability, durability, depth) of every row of the
    topic table of docs/interface.md."""
    text = (REPO_ROOT / "docs" / "interface.md").read_text()
    section = text.split("\n## Topics and QoS\n", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        if not line.startswith("| `"):
            continue
        cells = [c.strip() for c in line.strip("|").split(" | ")]
        topic, direction, qos = cells[0].strip("`"), cells[2].split(",")[0].strip(), cells[3]
        depth = int(re.search(r"keep last\D*?([0-9][0-9,]*)", qos).group(1).replace(",", ""))
        rows.append(("/" + topic, direction, "RELIABLE" if qos.startswith("reliable") else "BEST_EFFORT",
                     "TRANSIENT_LOCAL" if "transient local" in qos else "VOLATILE", depth))
    return rows


def test_the_interface_table_has_every_topic():
    rows = interface_topic_rows()
    assert len(rows) == 12, rows
    assert {r[1] for r in rows} == {"in", "out", "in and out"}, rows


@pytest.mark.parametrize("topic,direction,reliability,durability,depth", interface_topic_rows(),
                         ids=[r[0] for r in interface_topic_rows()])
def test_ros2_topic_info_verbose_shows_the_interface_qos(live, topic, direction, reliability, durability, depth):
    """Each row of docs/interface.md's topic table against the running node,
    read with the real `ros2 topic info -v`: the node's endpoint is a
    publisher (out) or a subscription (in) with that reliability and
    durability, keep last; the depth where DDS discovery carries it (it does
    not carry a history: `ros2` then prints UNKNOWN, and the depth is checked
    against the QoS functions in src/ros/qos.rs's tests)."""
    kinds = {"out": ["PUBLISHER"], "in": ["SUBSCRIPTION"], "in and out": ["PUBLISHER", "SUBSCRIPTION"]}[direction]
    out = eventually(live.session.domain_id, ["topic", "info", "-v", topic, "--no-daemon"],
                     lambda o: o.count("Node name: coalition_node") == len(kinds), f"the node's endpoints on {topic}")
    # The node's endpoint blocks (the test's own rclpy endpoints are listed too).
    blocks = [b for b in out.split("\n\n") if "Node name: coalition_node" in b]
    assert sorted(k for b in blocks for k in kinds if f"Endpoint type: {k}" in b) == sorted(kinds), out
    for block in blocks:
        assert f"Reliability: {reliability}" in block, block
        assert f"Durability: {durability}" in block, block
        history = re.search(r"History \(Depth\): (\w+)(?: \((\d+)\))?", block)
        assert history, block
        if history.group(1) != "UNKNOWN":
            assert history.group(1) == "KEEP_LAST" and int(history.group(2)) == depth, block


# -- data -----------------------------------------------------------------------------
def test_ros2_topic_echo_once_gets_the_fleet_status(live):
    out = ros2(live.session.domain_id, "topic", "echo", "--once", "/coalition/fleet_status", timeout=30).stdout
    status = yaml.safe_load(out.split("---")[0])
    assert status["robots_known"] == ROBOTS, out
    assert status["idle"] + status["allocated"] + status["busy"] + status["offline"] == ROBOTS, out


def test_ros2_topic_hz_reads_the_status_and_the_node_keeps_its_period(live):
    """`ros2 topic hz` reports a rate for the fleet status; on the node's own
    stamps (status_period_s 0.2, the rig's default) the statuses are new
    readings in order, and over the window between the first and the last
    the node sent no more than its timer allows (one tick per period, two of
    slack for a late first tick). The machine's speed cannot make it pass or
    fail: no wall time is read."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(live.session.domain_id))
    proc = subprocess.Popen([ros2_executable(), "topic", "hz", "/coalition/fleet_status", "--window", "10"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    mark = live.outputs.status.mark()
    try:
        live.session.wait_until(lambda: any("average rate:" in ln for ln in list(lines)), 60.0,
                                "a rate from `ros2 topic hz`")
        live.session.wait_until(lambda: len(live.outputs.status.messages(since=mark)) >= 16, 60.0,
                                "16 fleet statuses")
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=15)
        reader.join(timeout=15)
    rates = [float(x) for x in re.findall(r"average rate: ([0-9.]+)", "".join(lines))]
    assert rates and all(r > 0 for r in rates), lines
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in live.outputs.status.messages(since=mark)]
    assert all(a < b for a, b in zip(stamps, stamps[1:])), "the node's stamps go forward"
    period = 0.2
    window = stamps[-1] - stamps[0]
    assert len(stamps) - 1 <= window / period + 2, f"{len(stamps)} statuses in {window:.2f} s of node time"


def test_ros2_topic_pub_once_request_is_answered(live):
    mark = live.outputs.assignments.mark()
    request = ("{task_id: cli-pub-1, target: {x: 100.0, y: 200.0, z: 0.0}, "
               "subtasks: [{name: s1, sensing: [1.0, 0.0, 0.0], actuating: [0.0, 1.0, 0.0]}], "
               "max_robots: 10, max_time: 1.0e9, max_cost: 1.0e9, min_battery: 0.0}")
    # `--keep-alive 3`: the publisher stays up 3 s after its one sample (the
    # default is 0.1 s), so the reliable writer can still resend it if the first
    # try was lost on a loaded machine.
    ros2_ok(live.session.domain_id, "topic", "pub", "--once", "-w", "1", "--keep-alive", "3",
            "/coalition/task_requests", "coalition_msgs/msg/TaskRequest", request, timeout=60)
    answer = live.outputs.wait_assignment("cli-pub-1", 30.0, since=mark)
    assert answer.status == CoalitionAssignment.ASSIGNED, answer.reason
    assert 1 <= len(answer.robot_ids) <= 10


# -- parameters -----------------------------------------------------------------------
def test_ros2_param_list_get_dump(live):
    d = live.session.domain_id
    listed = ros2_ok(d, "param", "list", NODE).split()
    for name in parameter_names() + ["use_sim_time"]:
        assert name in listed, f"{name} not in `ros2 param list`: {listed}"
    # And the other way: the node has no parameter the file does not list.
    extra = [n for n in listed if n != f"{NODE}:" and n not in parameter_names() + ["use_sim_time"]]
    assert not extra, f"parameters not in params/coalition_node.yaml: {extra}"
    assert "Double value is: 0.4" in ros2_ok(d, "param", "get", NODE, "min_battery")
    assert "String value is: qmopso" in ros2_ok(d, "param", "get", NODE, "algorithm")
    dumped = yaml.safe_load(ros2(d, "param", "dump", NODE).stdout)
    values = dumped[NODE]["ros__parameters"]
    for name in parameter_names():
        assert name in values, f"{name} missing from `ros2 param dump`"
    assert values["population"] == 100 and values["markers_frame_id"] == "map"


def test_ros2_param_describe_shows_descriptions_ranges_and_read_only(live):
    d = live.session.domain_id
    out = ros2_ok(d, "param", "describe", NODE, "min_battery", "capabilities_depth", "alpha", "algorithm")
    sections = dict((s.split("\n", 1)[0].strip(), s) for s in out.split("Parameter name: ")[1:])
    mb = sections["min_battery"]
    assert "Type: double" in mb and "Min value: 0.0" in mb and "Max value: 1.0" in mb, mb
    assert "Description: " in mb and "description missing" not in mb, mb
    cd = sections["capabilities_depth"]
    assert "Read only: true" in cd and "Min value: 1" in cd, cd
    assert "alpha + beta = 1" in sections["alpha"], sections["alpha"]
    assert "qmopso, nsga2, spea2" in sections["algorithm"], sections["algorithm"]
    # Every parameter has a description of its own.
    out = ros2_ok(d, "param", "describe", NODE, *parameter_names())
    assert "description missing" not in out and "not a parameter" not in out, out
    assert out.count("Description: ") == len(parameter_names()), out


def test_ros2_param_set_valid_out_of_range_wrong_type_read_only(live):
    d = live.session.domain_id
    assert "Set parameter successful" in ros2_ok(d, "param", "set", NODE, "min_battery", "0.3")
    assert "Double value is: 0.3" in ros2_ok(d, "param", "get", NODE, "min_battery")
    out = ros2_ok(d, "param", "set", NODE, "min_battery", "7.0")
    assert "Setting parameter failed" in out and "[0, 1]" in out, out
    assert "Double value is: 0.3" in ros2_ok(d, "param", "get", NODE, "min_battery")
    out = ros2_ok(d, "param", "set", NODE, "population", "many")
    assert "Setting parameter failed" in out and "population" in out and "Integer" in out, out
    out = ros2_ok(d, "param", "set", NODE, "capabilities_depth", "5")
    assert "Setting parameter failed" in out and "read-only" in out, out
    ros2_ok(d, "param", "set", NODE, "min_battery", "0.4")


def test_ros2_param_set_takes_effect_on_the_markers(live):
    d = live.session.domain_id
    assert "Set parameter successful" in ros2_ok(d, "param", "set", NODE, "markers_frame_id", "odom")
    try:
        out = eventually(d, ["topic", "echo", "--once", "/coalition/markers"],
                         lambda o: "frame_id: odom" in o, "markers in frame odom", timeout=30)
        assert "ns: robots" in out or "ns: targets" in out or "ns: labels" in out, out
    finally:
        ros2_ok(d, "param", "set", NODE, "markers_frame_id", "map")


# -- ros2 run, ros2 launch --------------------------------------------------------------
def _default_sigint():
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Started:
    """A `ros2 run` / `ros2 launch` process in a domain of its own, output to a
    file, in a process group of its own. `ros2 run` leaves SIGINT to its child
    (both get it from a terminal's Ctrl-C): stop it with `group=True`. `ros2
    launch` forwards SIGINT to the node itself: signal only it."""

    def __init__(self, args, session: RosSession, log: Path, group: bool):
        self.group = group
        self.log = log
        env = dict(os.environ, ROS_DOMAIN_ID=str(session.domain_id))
        env.pop("RUST_LOG", None)
        self._out = open(log, "wb")
        # SIGINT back to its default in the child: a runner started in the
        # background of a script (`cmd &` without job control) ignores SIGINT,
        # its children inherit that, and `ros2 launch` then never stops on it.
        self.proc = subprocess.Popen([ros2_executable(), *args], stdout=self._out, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=env, cwd=REPO_ROOT, start_new_session=True,
                                     preexec_fn=_default_sigint)

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def stop(self) -> int:
        if self.proc.poll() is None:
            if self.group:
                os.killpg(self.proc.pid, signal.SIGINT)
            else:
                self.proc.send_signal(signal.SIGINT)
            try:
                return self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
                raise AssertionError(f"did not stop on SIGINT:\n{self.text()}")
        return self.proc.returncode


def test_ros2_run_starts_the_node_with_its_arguments_and_quiet_logs(session, tmp_path):
    d = session.domain_id
    run = Started(["run", "coalition", "coalition_node", "--ros-args", "-r", "__node:=runner",
                   "-p", "algorithm:=nsga2", "-p", "population:=20", "-p", "iterations:=10"], session,
                  tmp_path / "ros2_run.log", group=True)
    try:
        eventually(d, ["node", "list", "--no-daemon"], lambda o: "/runner" in o.split(), "/runner in the graph")
        assert "String value is: nsga2" in ros2_ok(d, "param", "get", "/runner", "algorithm")
        outputs = NodeOutputs(session, "/", transitions=False)
        tasks = TaskClient(session)
        outputs.wait_matched(30.0)
        tasks.wait_matched(30.0)
        for i in range(3):
            tasks.send(make_request(f"run-{i}", [("s1", [1, 0, 0], [0, 0, 0])], max_robots=5))
            outputs.wait_assignment(f"run-{i}", 30.0)
        # The log line of the last answer.
        session.wait_until(lambda: '"run-2"' in run.text(), 30.0, "the log line of run-2")
    finally:
        rc = run.stop()
    log = run.text()
    assert rc == 0, log
    # Quiet: no middleware lines, no warnings of a normal start and run.
    assert "rustdds" not in log and "ros2_client" not in log, log
    assert " WARN " not in log, log
    # One info line per request (here all INFEASIBLE: the fleet is empty).
    for i in range(3):
        lines = [ln for ln in log.splitlines() if f'"run-{i}"' in ln]
        assert len(lines) == 1, f"run-{i}: {lines}"


def test_ros2_launch_applies_namespace_name_and_overrides(session, tmp_path):
    d = session.domain_id
    launch = Started(["launch", "coalition", "coalition.launch.py", "namespace:=team7", "node_name:=planner",
                      "population:=40", "algorithm:=spea2", "markers_frame_id:=world", "log_level:=warn"],
                     session, tmp_path / "ros2_launch.log", group=False)
    try:
        eventually(d, ["node", "list", "--no-daemon"], lambda o: "/team7/planner" in o.split(),
                   "/team7/planner in the graph", timeout=45)
        assert "Integer value is: 40" in ros2_ok(d, "param", "get", "/team7/planner", "population")
        assert "String value is: spea2" in ros2_ok(d, "param", "get", "/team7/planner", "algorithm")
        assert "String value is: world" in ros2_ok(d, "param", "get", "/team7/planner", "markers_frame_id")
        # From the parameter file (params_file's default).
        assert "Double value is: 0.4" in ros2_ok(d, "param", "get", "/team7/planner", "min_battery")
        topics = ros2_ok(d, "topic", "list", "--no-daemon")
        assert "/team7/coalition/assignments" in topics and "/team7/coalition/markers" in topics, topics
    finally:
        rc = launch.stop()
    log = launch.text()
    assert rc == 0, log
    # log_level:=warn: the node's info lines (e.g. "ready") are not printed.
    assert "ready" not in log, log


def test_ros2_launch_failover_starts_an_active_and_a_standby(session, tmp_path):
    from coalition_msgs.msg import Leader
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from harness import Collector, names
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                     history=HistoryPolicy.KEEP_LAST, depth=100)
    leaders = Collector(session, Leader, names.topic("/team3", names.LEADER), qos)
    launch = Started(["launch", "coalition", "failover.launch.py", "namespace:=team3",
                      f"state_root:={tmp_path / 'state'}"], session, tmp_path / "failover_launch.log", group=False)

    def roles():
        last = {}
        for m in leaders.messages():
            last[m.node_name] = (m.role, m.instance_rank, m.term)
        return last

    try:
        session.wait_until(lambda: roles().get("/team3/coalition_node_a", (None,))[0] == Leader.ROLE_ACTIVE
                           and roles().get("/team3/coalition_node_b", (None,))[0] == Leader.ROLE_STANDBY,
                           45, "coalition_node_a ACTIVE and coalition_node_b STANDBY")
        r = roles()
        assert r["/team3/coalition_node_a"][1:] == (0, 1) and r["/team3/coalition_node_b"][1:] == (1, 1), r
    finally:
        rc = launch.stop()
    assert rc == 0, launch.text()
    assert (tmp_path / "state" / "a" / "journal.jsonl").is_file()
    assert (tmp_path / "state" / "b" / "journal.jsonl").is_file()


def test_ros2_launch_demo_runs_node_fleet_and_requests_and_writes_the_map(session, tmp_path):
    map_svg = tmp_path / "demo_map.svg"
    demo = Started(["launch", "coalition", "demo.launch.py", "robots:=150", "requests:=4", "interval:=0.5",
                    f"map:={map_svg}"], session, tmp_path / "demo_launch.log", group=False)
    try:
        rc = demo.proc.wait(timeout=150)
    except subprocess.TimeoutExpired:
        demo.stop()
        raise AssertionError(f"the demo did not end by itself:\n{demo.text()}")
    log = demo.text()
    assert rc == 0, log
    assert re.search(r"answers: .*ASSIGNED", log), log
    svg = map_svg.read_text()
    assert "<svg" in svg and "target" in svg and "robot(s)" in svg
