"""Fixtures of the scenario tests against the real coalition_node binary.

Run inside a network namespace of loopback only, e.g.
    launch_scripts/netns_run.sh .venv/bin/python -m pytest tests/python -q
Each test gets an rclpy session in a DDS domain of its own (see
harness.session.next_domain_id), so nodes of different tests never meet.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import Rig, RosSession  # noqa: E402
from harness.node_proc import STARTED  # noqa: E402

# Default time limit of one test (pytest-timeout), unless a test sets its own.
DEFAULT_TIMEOUT_S = 180


def pytest_configure(config):
    # Hard rule: no DDS packet may leave the machine.
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST" and os.environ.get("ROS_LOCALHOST_ONLY") != "1":
        pytest.exit("refusing to run: set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST "
                    "(run the tests through launch_scripts/netns_run.sh)", returncode=2)
    config.addinivalue_line("markers", "slow: a test that takes tens of seconds (large fleets)")


def pytest_collection_modifyitems(items):
    for item in items:
        if item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(DEFAULT_TIMEOUT_S))


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    # Node processes started from here on belong to this test's report.
    item._coalition_first_node = len(STARTED)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """On failure, add the log of every node process of this test (and of any
    still running, e.g. module-scoped ones) to the report."""
    outcome = yield
    report = outcome.get_result()
    if not report.failed:
        return
    first = getattr(item, "_coalition_first_node", len(STARTED))
    procs = [p for i, p in enumerate(STARTED) if i >= first or p.running]
    for proc in procs:
        report.sections.append((f"coalition_node log ({proc.log_path}; {' '.join(proc.command)})",
                                proc.log_text(tail_lines=200)))


@pytest.fixture
def session():
    """An rclpy session in a fresh DDS domain."""
    with RosSession() as s:
        yield s


@pytest.fixture
def rig(session, tmp_path):
    """A rig in the root namespace; the test starts its node and fleet."""
    r = Rig(session, tmp_path)
    try:
        yield r
    finally:
        _close(r)


@pytest.fixture
def make_rig(session, tmp_path):
    """Factory of rigs in a given namespace (all closed at teardown)."""
    rigs = []

    def make(namespace: str = "/") -> Rig:
        r = Rig(session, tmp_path / f"rig{len(rigs)}", namespace)
        rigs.append(r)
        return r

    try:
        yield make
    finally:
        for r in rigs:
            _close(r)


@pytest.fixture(scope="module")
def module_session():
    """An rclpy session shared by the tests of one module."""
    with RosSession() as s:
        yield s


def _close(r: Rig) -> None:
    """Close a rig; a node that does not stop cleanly fails the test."""
    try:
        r.close()
    finally:
        if r.node is not None:
            r.node.kill()
