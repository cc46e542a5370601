"""The coalition_sim Python API: the objects launch_scripts/scenario.sh uses,
scripted in code instead of YAML.

A landslide: 80 generated robots, one task with two sub-tasks; the member
farthest from the site goes silent on its way, the node repairs the
coalition, the replacement drives to the site, the work gets done, and the
silent robot comes back. Then the expectations are checked and the same
report as the runner's is written.

From a fresh clone (docs/scenarios.md, "The Python API"):
    bash launch_scripts/setup.sh
    launch_scripts/netns_run.sh .venv/bin/python tests/scenarios/api_example.py [--speed K] [--out DIR]
Exit code 0 when every expectation holds.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from coalition_sim import Expectation, Simulation, SubTaskSpec, TaskSpec, check_all, fleet, report


def main() -> int:
    p = argparse.ArgumentParser(description="a landslide scripted with the coalition_sim API")
    p.add_argument("--speed", type=float, default=20.0, help="time factor (20)")
    p.add_argument("--out", default="target/scenarios/api_example", help="report folder")
    a = p.parse_args()

    robots = fleet(80, seed=4)  # problem.md's generator, seeded
    for r in robots:
        r.battery = max(r.battery, 0.6)  # above the node's default min_battery (0.4)
    task = TaskSpec("landslide", target=[400.0, 600.0, 0.0], max_robots=12, subtasks=[
        SubTaskSpec("search", sensing=[3, 3, 0], actuating=[0, 0, 0], duration=60),
        SubTaskSpec("dig", sensing=[0, 0, 0], actuating=[4, 3, 0], duration=90),
    ])

    # The world waits at 30 simulated seconds after the request for the answer
    # (the "assigned within 30 s" below is then simulated time, not wall time).
    with Simulation(robots, speed=a.speed, stale_after_s=30, out_dir=Path(a.out), seed=1,
                    answer_within={"landslide": 30}) as sim:
        sim.send(task)
        answer = sim.wait_answer("landslide", sim_seconds=120)
        print(f"t={answer.t:.1f} s: {answer.status}, members {answer.robots}")
        if answer.status != "ASSIGNED":
            return 1
        lost = sim.pick("landslide", count=1, travelling=True)
        print(f"t={sim.now():.1f} s: {lost} goes silent on its way")
        for rid in lost:
            sim.silence(rid)
        revision = sim.wait_revision("landslide", 1, sim_seconds=120)
        print(f"t={revision.t:.1f} s: revision 1 {revision.status}, members {revision.robots}")
        done = sim.wait_completed("landslide", sim_seconds=1500)
        print(f"t={done:.1f} s: the fleet finished the landslide's work")
        for rid in lost:
            sim.resume(rid)

    expectations = [
        Expectation("assigned_within", "assigned within 30 s", task="landslide", seconds=30),
        Expectation("repaired", "the silent member was replaced", task="landslide"),
        Expectation("replacement_arrived", "the replacement reached the site", task="landslide"),
        Expectation("exclusive_members", "no robot in two coalitions"),
        Expectation("completed_by", "done by 1500 s", task="landslide", seconds=1500),
    ]
    results = check_all(expectations, sim.record)
    for r in results:
        print(f"{'PASS' if r.ok else 'FAIL'}: {r.name}: {r.detail}")
    print(f"report: {report.write(Path(a.out), 'api_example', a.speed, sim.record, results, sim.node_log)}")
    return 0 if all(r.ok for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
