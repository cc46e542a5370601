"""The scenario runner (launch_scripts/scenario.sh, the coalition_sim
package) and its Python API example, against the real node.

- A scenario whose member goes silent on its way: the runner's report shows
  the repair (a revision) and the replacement driving to the site (its
  arrival, a map with its path), and a deliberately wrong expectation makes
  the runner exit 1 naming it while the true ones pass.
- Invalid scenario files are refused (exit code 2) with the field named,
  before any node starts.
- tests/scenarios/api_example.py works as docs/scenarios.md says.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from coalition_msgs.msg import TaskRequest

from coalition_sim import Scenario, ScenarioError, SubTaskSpec, TaskSpec
from harness.node_proc import REPO_ROOT

SILENT_ON_THE_WAY = textwrap.dedent("""
    name: silent-on-the-way
    seed: 2
    sim: {speed: 20, duration: 900, stale_after_s: 30}
    fleet:
      generate: {count: 50, seed: 9, battery: [0.6, 1.0]}
    timeline:
      - at: 1
        request:
          id: site
          target: [500, 500, 0]
          max_robots: 10
          subtasks:
            - {name: search, sensing: [3, 3, 0], actuating: [0, 0, 0], duration: 30}
            - {name: lift, sensing: [0, 0, 0], actuating: [3, 2, 0], duration: 30}
      - after: {assigned: site, delay: 2}
        silence: {member_of: site, travelling: true}
    expect:
      - assigned_within: {task: site, seconds: 30}
      - repaired: {task: site}
      - replacement_arrived: {task: site}
      - exclusive_members: true
      - completed_by: {task: site, seconds: 5}
        name: deliberately wrong - done within 5 s
""")


def run(args, timeout=240):
    return subprocess.run(args, cwd=REPO_ROOT, capture_output=True, text=True, timeout=timeout)


@pytest.mark.timeout(300)
def test_wrong_expectation_fails_the_runner_and_the_report_shows_the_repair(tmp_path):
    scenario = tmp_path / "silent.yaml"
    scenario.write_text(SILENT_ON_THE_WAY, encoding="utf-8")
    out = tmp_path / "report"
    p = run(["bash", "launch_scripts/scenario.sh", str(scenario), "--speed", "20", "--out", str(out)])
    log = p.stdout + p.stderr
    assert p.returncode == 1, f"exit code {p.returncode}:\n{log}"
    assert "[scenario] FAIL: deliberately wrong - done within 5 s: 1 of 1 task(s): site: completed at" in log, log
    assert "1 expectation(s) failed: deliberately wrong - done within 5 s" in log, log
    for name in ("assigned_within site 30 s", "repaired site", "replacement_arrived site",
                 "no robot in two coalitions"):
        assert f"[scenario] PASS: {name}:" in log, log

    report = (out / "report.md").read_text(encoding="utf-8")
    assert "Result: **FAIL**" in report
    assert "| FAIL | deliberately wrong - done within 5 s |" in report
    rows = [line for line in report.splitlines() if line.startswith("| ") and " | site | " in line]
    kinds = [line.split(" | ")[1] for line in rows]
    for kind in ("request", "answer", "fault", "revision", "arrived", "completed"):
        assert kind in kinds, f"no {kind!r} row in the timeline: {kinds}"
    assert kinds.index("revision") < kinds.index("arrived") < kinds.index("completed"), kinds
    replaced = next(line for line in rows if " | arrived | " in line).split(" | ")[3]
    revision = next(line for line in rows if " | revision | " in line)
    assert replaced in revision, f"the robot that arrived ({replaced}) is not in the revision: {revision}"
    # The map taken when the replacement reached the site draws the path it drove.
    arrival_map = next(line for line in report.splitlines() if "reached site" in line)
    svg = (out / arrival_map.split("](")[1].rstrip(")")).read_text(encoding="utf-8")
    assert "<polyline" in svg and f"{replaced} there" in svg, arrival_map


BAD_FILES = {
    "fleet.generate[0].count": "fleet: {generate: {count: 0}}\ntimeline: [{at: 0, snapshot: x}]\n",
    "timeline[0].request.subtasks[0].sensing[1]": (
        "fleet: {generate: {count: 3}}\ntimeline:\n  - at: 0\n    request: {id: a, target: [0, 0, 0], "
        "subtasks: [{sensing: [1, -2, 0], actuating: [0, 0, 0]}]}\n"),
    "timeline[0]: give exactly one of `at`": "fleet: {generate: {count: 3}}\ntimeline: [{cancel: a}]\n",
    "expect[0].completed_by.seconds": (
        "fleet: {generate: {count: 3}}\ntimeline: [{at: 0, snapshot: x}]\n"
        "expect: [{completed_by: {task: a, seconds: soon}}]\n"),
    "timeline[1]: no earlier entry has label 'x'": (
        "fleet: {generate: {count: 3}}\ntimeline: [{at: 0, snapshot: a}, {at: 1, resume: {fault: x}}]\n"),
    "timeline[1].after.assigned: task 'b' is not requested": (
        "fleet: {generate: {count: 3}}\ntimeline:\n  - at: 0\n    request: {id: a, target: [0, 0, 0], "
        "subtasks: [{sensing: [1, 0, 0], actuating: [0, 0, 0]}]}\n"
        "  - {after: {assigned: b}, silence: {member_of: a}}\n"),
    "expect[0].completed_by.task: 'x*' matches no requested task": (
        "fleet: {generate: {count: 3}}\ntimeline:\n  - at: 0\n    request: {id: a, target: [0, 0, 0], "
        "subtasks: [{sensing: [1, 0, 0], actuating: [0, 0, 0]}]}\n"
        "expect: [{completed_by: {task: 'x*', seconds: 5}}]\n"),
    "sim: unknown field(s) ['sped']": (
        "sim: {sped: 3}\nfleet: {generate: {count: 3}}\ntimeline: [{at: 0, snapshot: a}]\n"),
}


@pytest.mark.parametrize("field", sorted(BAD_FILES))
def test_invalid_scenario_names_the_field(tmp_path, field):
    path = tmp_path / "bad.yaml"
    path.write_text(BAD_FILES[field], encoding="utf-8")
    with pytest.raises(ScenarioError) as e:
        Scenario.load(path)
    assert field in str(e.value)


def test_runner_refuses_an_invalid_file_with_exit_code_2(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(BAD_FILES["fleet.generate[0].count"], encoding="utf-8")
    p = run([sys.executable, "-m", "coalition_sim", str(path), "--out", str(tmp_path / "out")], timeout=60)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "fleet.generate[0].count: must be >= 1" in p.stderr
    assert not (tmp_path / "out").exists(), "no node and no report for an invalid file"


def test_examples_parse():
    paths = sorted((REPO_ROOT / "tests" / "scenarios").glob("*.yaml"))
    assert [p.name for p in paths] == ["earthquake.yaml", "flood.yaml"], paths
    for path in paths:
        sc = Scenario.load(path)
        assert sc.expect and sc.timeline, path


@pytest.mark.timeout(240)
def test_api_example_works_as_documented(tmp_path):
    # As docs/scenarios.md says (a namespace of its own, so no other test's domain is shared).
    p = run(["launch_scripts/netns_run.sh", ".venv/bin/python", "tests/scenarios/api_example.py", "--out",
             str(tmp_path / "api")])
    log = p.stdout + p.stderr
    assert p.returncode == 0, log
    assert "FAIL" not in log and log.count("PASS: ") == 5, log
    assert (Path(tmp_path) / "api" / "report.md").is_file()


def test_a_burst_expands_into_requests_with_ids_times_and_seeded_targets():
    text = textwrap.dedent("""
        seed: 4
        fleet: {generate: {count: 3}}
        timeline:
          - at: 5
            count: 3
            spread: 2
            area: [100, 200, 300, 400]
            request: {id: "b-{i}", subtasks: [{sensing: [1, 0, 0], actuating: [0, 0, 0]}]}
    """)
    first = Scenario.parse(yaml.safe_load(text))
    again = Scenario.parse(yaml.safe_load(text))
    assert [e.task.id for e in first.timeline] == ["b-0", "b-1", "b-2"]
    assert [e.at for e in first.timeline] == [5.0, 7.0, 9.0]
    targets = [e.task.target for e in first.timeline]
    assert all(100 <= x <= 300 and 200 <= y <= 400 and z == 0 for x, y, z in targets), targets
    assert len({tuple(t) for t in targets}) == 3, "each request of the burst has a target of its own"
    assert targets == [e.task.target for e in again.timeline], "the same seed gives the same targets"


def test_coverage_goes_into_the_request_when_the_message_has_the_field():
    spec = TaskSpec("c", [0.0, 0.0, 0.0], [SubTaskSpec("s", [1, 0, 0], [0, 0, 0])], coverage="task")
    assert hasattr(TaskRequest(), "coverage"), "msg/msg/TaskRequest.msg has the coverage field"
    assert spec.to_request().coverage == TaskRequest.COVERAGE_TASK
    spec.coverage = "default"
    assert spec.to_request().coverage == TaskRequest.COVERAGE_DEFAULT


def test_the_clock_waits_at_an_owed_answers_deadline_and_goes_on_after_it():
    """`assigned_within` is simulated time: the world stands still at the
    request time + N until the answer comes (however slow the node), then goes
    on from there; a hold longer than max_hold_wall is dropped. Driven by a
    fake wall clock, so no wall time is read."""
    from coalition_sim.clock import SimClock
    wall = [100.0]
    clock = SimClock(speed=10.0, max_hold_wall=60.0, monotonic=lambda: wall[0])
    clock.start()
    clock.hold("t", 30.0)
    wall[0] += 2.0
    assert clock.now() == 20.0
    wall[0] += 50.0  # 500 simulated seconds of wall time: held at 30
    assert clock.now() == 30.0
    assert clock.at_monotonic(wall[0] - 1.0) == 30.0, "an answer that arrived while held is at the deadline"
    assert clock.release("t") == 49.0, "the wall seconds it stood still"
    wall[0] += 1.0
    assert clock.now() == 40.0, "it goes on from the deadline, not from the wall"
    assert clock.at_monotonic(101.0) == 10.0, "times before the hold are unchanged"
    clock.hold("u", 45.0)
    wall[0] += 1.0
    assert clock.now() == 45.0
    wall[0] += 61.0
    assert clock.now() == 45.0
    wall[0] += 1.0
    assert clock.now() == 55.0, "a hold past max_hold_wall is dropped: the world goes on"
    assert clock.release("u") == 0.0
