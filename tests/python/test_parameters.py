"""Parameters: the command line (-p, --params-file) changes behaviour, an
unknown parameter stops start-up, and the standard parameter services list,
get and set them, refusing invalid values (spec: Behaviour, parameters)."""

import pytest

from coalition_msgs.msg import CoalitionAssignment

from harness import ParamClient, generate_robots, make_request, names
from harness.checks import assert_status

N = 15

# Every parameter the node declares (params/coalition_node.yaml).
PARAMETERS = [
    "algorithm", "profile", "population", "iterations", "w", "c1", "c2", "alpha", "beta",
    "min_battery", "feasibility_weight_t", "feasibility_weight_c", "weight_time", "weight_cost",
    "weight_robots", "stale_after_s", "capabilities_depth", "status_period_s", "seed", "state_dir",
    "solver_threads", "exact_time_limit_s", "concurrent_solves", "max_queued_requests",
]

# Defaults fixed by the spec and problem.md.
DEFAULTS = {
    "algorithm": "qmopso", "min_battery": 0.4, "feasibility_weight_t": 0.5, "feasibility_weight_c": 0.5,
    "weight_time": 1.0, "weight_cost": 0.0, "weight_robots": 0.0, "stale_after_s": 5.0,
    "capabilities_depth": 10000, "status_period_s": 1.0, "state_dir": "", "solver_threads": 0,
}


def small_request(task_id):
    return make_request(task_id, [("s", [1, 0, 0], [0, 1, 0])], max_robots=3, min_battery=0.0)


def start(rig, ros_args=(), defaults=True):
    rig.start_node(ros_args, defaults=defaults)
    rig.start_fleet(generate_robots(N, seed=71))
    rig.wait_ready()
    return rig


@pytest.mark.parametrize("algorithm", ["qmopso", "nsga2", "spea2"])
def test_algorithm_parameter_on_command_line(rig, algorithm):
    start(rig, ["-p", f"algorithm:={algorithm}"])
    a = rig.solve(small_request(f"t-{algorithm}"))
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert a.algorithm == algorithm


def test_params_file(rig, session, tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("coalition_node:\n"
                    "  ros__parameters:\n"
                    "    algorithm: spea2\n"
                    "    population: 24\n"
                    "    iterations: 15\n"
                    "    stale_after_s: 7.5\n", encoding="utf-8")
    start(rig, ["--params-file", str(path)])
    a = rig.solve(small_request("t-file"))
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert a.algorithm == "spea2"
    client = ParamClient(session, names.fully_qualified_node_name())
    client.wait_ready()
    assert client.get(["population", "iterations", "stale_after_s"]) == \
        {"population": 24, "iterations": 15, "stale_after_s": 7.5}


@pytest.mark.parametrize("bad", ["no_such:=1", "populaton:=50"])
def test_unknown_parameter_stops_startup(rig, bad):
    node = rig.start_node(["-p", bad])
    code = node.wait_exit(timeout=15.0)
    if code is not None:
        rig.node = None  # exited by itself: nothing to stop at teardown
    assert code is not None, "the node kept running with an unknown parameter"
    assert code != 0, "an unknown parameter must give a non-zero exit code"
    name = bad.split(":=")[0]
    assert name in node.log_text(), f"the node's output does not name {name!r}:\n{node.log_text(40)}"


def test_parameter_services_list_and_defaults(rig, session):
    start(rig, defaults=False)
    client = ParamClient(session, names.fully_qualified_node_name())
    client.wait_ready()
    listed = set(client.list())
    missing = [p for p in PARAMETERS if p not in listed]
    assert not missing, f"parameters not listed: {missing} (listed: {sorted(listed)})"
    values = client.get(list(DEFAULTS))
    assert values == DEFAULTS


def test_parameter_set_and_get(rig, session):
    start(rig)
    client = ParamClient(session, names.fully_qualified_node_name())
    client.wait_ready()
    assert client.set(population=77)["population"][0], "setting population to 77 was refused"
    assert client.get(["population"]) == {"population": 77}


def test_parameter_set_changes_behaviour(rig, session):
    start(rig)
    client = ParamClient(session, names.fully_qualified_node_name())
    client.wait_ready()
    ok, reason = client.set(algorithm="nsga2")["algorithm"]
    assert ok, f"setting algorithm to nsga2 was refused: {reason}"
    a = rig.solve(small_request("t-after-set"))
    assert_status(a, CoalitionAssignment.ASSIGNED)
    assert a.algorithm == "nsga2", "a parameter set at run time must apply to the next request"


@pytest.mark.parametrize("name, value", [
    ("population", -5), ("algorithm", "foo"), ("profile", "bogus"), ("min_battery", 1.5),
    ("stale_after_s", -1.0), ("population", "many"),
], ids=["population-negative", "algorithm-unknown", "profile-unknown", "min-battery-above-one",
        "stale-negative", "population-wrong-type"])
def test_invalid_parameter_set_refused(rig, session, name, value):
    start(rig)
    client = ParamClient(session, names.fully_qualified_node_name())
    client.wait_ready()
    before = client.get([name])
    ok, reason = client.set(**{name: value})[name]
    assert not ok, f"setting {name} to {value!r} was accepted"
    assert client.get([name]) == before, "a refused set changed the value"
