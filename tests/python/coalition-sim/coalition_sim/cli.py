"""`python -m coalition_sim FILE [--speed K] [--out DIR]`: play a scenario
file against a fresh coalition_node, check its expectations and write the
report. Exit code 0 when every expectation holds, 1 when one fails (each
failing one is printed with its name), 2 for an invalid scenario file or a
node that could not be started. launch_scripts/scenario.sh runs this inside
the loopback-only network namespace."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from harness.node_proc import REPO_ROOT

from . import expectations, report
from .expectations import Result, check_all
from .player import Player
from .scenario import Scenario
from .simulation import Simulation
from .spec import ScenarioError


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="coalition_sim", description=__doc__.split("\n\n")[0])
    p.add_argument("file", help="the scenario file (YAML, see docs/scenarios.md)")
    p.add_argument("--speed", type=float, help="time factor (default: the file's sim.speed)")
    p.add_argument("--out", help="report folder (default target/scenarios/NAME)")
    a = p.parse_args(argv)
    try:
        sc = Scenario.load(a.file)
        if a.speed is not None and not a.speed > 0:
            raise ScenarioError(f"--speed: must be > 0, got {a.speed}")
    except ScenarioError as e:
        print(f"[scenario] invalid scenario: {e}", file=sys.stderr)
        return 2
    speed = a.speed or sc.speed
    out = Path(a.out) if a.out else REPO_ROOT / "target" / "scenarios" / sc.name
    print(f"[scenario] {sc.name}: {len(sc.robots)} robots, {len(sc.timeline)} timeline entries, "
          f"{len(sc.expect)} expectations, speed {speed:g}, report in {out}", flush=True)
    sim = Simulation(sc.robots, speed=speed, stale_after_s=sc.stale_after_s, battery=sc.battery,
                     node_params=sc.node_params, out_dir=out, seed=sc.seed,
                     answer_within=expectations.answer_deadlines(sc.expect))
    try:
        sim.start()
    except (ScenarioError, AssertionError) as e:
        print(f"[scenario] could not start: {e}", file=sys.stderr)
        try:
            sim.close()
        except AssertionError as again:
            print(f"[scenario] and the node did not stop cleanly: {again}", file=sys.stderr)
        return 2
    node_error = None
    try:
        Player(sim, sc, log=lambda m: print(m, flush=True)).play()
    finally:
        try:
            sim.close()
        except AssertionError as e:  # the node had died, or did not stop cleanly on SIGINT
            node_error = str(e)
    results = check_all(sc.expect, sim.record)
    if node_error is not None:
        results.append(Result("the node ran to the end and stopped cleanly", False, node_error))
    path = report.write(out, sc.name, speed, sim.record, results, node_log=sim.node_log)
    for r in results:
        print(f"[scenario] {'PASS' if r.ok else 'FAIL'}: {r.name}: {r.detail}", flush=True)
    failed = [r.name for r in results if not r.ok]
    print(f"[scenario] report: {path}")
    if failed:
        print(f"[scenario] {sc.name}: {len(failed)} expectation(s) failed: {', '.join(failed)}", flush=True)
        return 1
    print(f"[scenario] {sc.name}: all {len(results)} expectations hold", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
