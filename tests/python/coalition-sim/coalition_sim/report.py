"""The report of a play (report.md in the output folder, plus the map
pictures map_N.svg and the raw record.json): the expectations, a timeline
table of requests, answers, revisions, faults and completions, per-task
times to assignment and completion, robot utilisation, and the maps."""

from __future__ import annotations

import json
from pathlib import Path
from statistics import mean, median
from typing import List

from .expectations import Result
from .record import Record
from .svg import render

# The timeline table shows at most this many rows (the rest is in record.json).
MAX_ROWS = 400
# Map pictures: at most this many snapshots, chosen evenly (repairs first).
MAX_MAPS = 8


def write(out_dir: Path, title: str, speed: float, record: Record, results: List[Result],
          node_log=None) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "record.json").write_text(json.dumps(record.to_json(), indent=1), encoding="utf-8")
    lines = [f"# Scenario {title}", ""]
    ok = all(r.ok for r in results)
    lines += [f"Result: **{'PASS' if ok else 'FAIL'}**; speed factor {speed:g}; {record.robot_count} robots; "
              f"played {record.end_time:.0f} simulated s. Times are simulated seconds from the start."
              + (f" Node log: `{node_log}`." if node_log else ""), ""]
    lines += ["## Expectations", "", "| result | expectation | detail |", "| --- | --- | --- |"]
    lines += [f"| {'PASS' if r.ok else 'FAIL'} | {_cell(r.name)} | {_cell(r.detail)} |" for r in results]
    lines += ["", "## Response per priority level", ""] + _priorities(record)
    lines += ["", "## Tasks", ""] + _tasks(record)
    lines += ["", "## Utilisation", ""] + _utilisation(record)
    lines += ["", "## Maps", ""] + _maps(out_dir, record)
    lines += ["", "## Timeline", ""] + _timeline(record)
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _cell(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def _tasks(record: Record) -> List[str]:
    rows = ["| task | requested | first answer | to assignment (s) | revisions | members (last) | finished | "
            "to completion (s) |", "| --- | ---: | --- | ---: | ---: | ---: | --- | ---: |"]
    for task in record.tasks():
        req = record.requested[task]
        answers = record.answers_for(task)
        first = record.first_answer(task)
        assigned = record.assigned_at(task)
        done = record.completed.get(task)
        closed = record.closed.get(task)
        finished = f"completed {done:.1f}" if done is not None else (
            f"{closed[1]} {closed[0]:.1f}" if closed else "no")
        rows.append(
            f"| {task} | {req:.1f} | {first.status if first else 'none'} | "
            f"{'' if assigned is None else f'{assigned - req:.1f}'} | {sum(1 for a in answers if a.revision > 0)} | "
            f"{len(answers[-1].robots) if answers else 0} | {finished} | "
            f"{'' if done is None else f'{done - req:.1f}'} |")
    return rows


def _priorities(record: Record) -> List[str]:
    """Per priority level, highest first: tasks, how many were assigned and
    how fast, deadlines met (the assignment's arrival of the last member
    within the task's deadline) and tasks that lost robots to preemption."""
    rows = ["| priority | tasks | assigned | to assignment, median / max (s) | deadlines met | lost robots to "
            "preemption |", "| ---: | ---: | ---: | --- | --- | ---: |"]
    levels = sorted({record.priority.get(t, 0) for t in record.tasks()}, reverse=True)
    for level in levels:
        tasks = [t for t in record.tasks() if record.priority.get(t, 0) == level]
        waits, met, with_deadline, preempted = [], 0, 0, 0
        for task in tasks:
            assigned = record.assigned_at(task)
            if assigned is not None:
                waits.append(assigned - record.requested[task])
            answers = record.answers_for(task)
            deadline = record.deadline.get(task, 0.0)
            if deadline > 0:
                with_deadline += 1
                first = next((a for a in answers if a.status == "ASSIGNED"), None)
                met += int(first is not None and first.time <= deadline)
            preempted += int(any(a.revision > 0 and "taken by task" in a.reason for a in answers))
        speed = f"{median(waits):.1f} / {max(waits):.1f}" if waits else ""
        rows.append(f"| {level} | {len(tasks)} | {len(waits)} | {speed} | "
                    f"{f'{met} of {with_deadline}' if with_deadline else 'none set'} | {preempted} |")
    return rows


def _utilisation(record: Record) -> List[str]:
    total = max(record.end_time, 1e-9)
    busy = record.busy_seconds
    used = [v for v in busy.values() if v > 0]
    shares = [busy.get(f, 0.0) / total for f in busy] if busy else []
    fleet = sum(busy.values()) / (total * max(record.robot_count, 1))
    lines = [f"- robots that served a task: {len(used)} of {record.robot_count}",
             f"- fleet utilisation (busy robot-seconds / robot-seconds played): {100 * fleet:.1f} %"]
    if used:
        lines.append(f"- busy share of the robots that served: mean {100 * mean(shares):.1f} %, "
                     f"max {100 * max(shares):.1f} %")
    return lines


def _maps(out_dir: Path, record: Record) -> List[str]:
    snaps = record.snapshots
    if not snaps:
        return ["(no snapshot)"]
    chosen = [s for s in snaps if s.label.startswith(("repair", "replacement")) or " on the way to " in s.label]
    chosen = chosen[:MAX_MAPS - 2]
    others = [s for s in snaps if s not in chosen]
    room = MAX_MAPS - len(chosen)
    if len(others) > room:
        step = (len(others) - 1) / max(room - 1, 1)
        others = [others[round(i * step)] for i in range(room)]
    lines = []
    for k, s in enumerate(sorted(chosen + others, key=lambda s: s.t)):
        name = f"map_{k}.svg"
        (out_dir / name).write_text(render(s), encoding="utf-8")
        lines += [f"![t = {s.t:.0f} s: {s.label}]({name})", ""]
    lines.append("Blue: driving to a target, green: at the target, grey: idle, red: silent, purple: failed; "
                 "orange ring and path: a member that joined by a repair, and the way it drove.")
    return lines


def _timeline(record: Record) -> List[str]:
    events = record.timeline()
    rows = ["| t (s) | event | task | robots | detail |", "| ---: | --- | --- | --- | --- |"]
    for e in events[:MAX_ROWS]:
        robots = ", ".join(e.robots[:6]) + (f" (+{len(e.robots) - 6})" if len(e.robots) > 6 else "")
        rows.append(f"| {e.t:.1f} | {e.kind} | {e.task} | {robots} | {_cell(e.detail)} |")
    if len(events) > MAX_ROWS:
        rows.append(f"\n({len(events) - MAX_ROWS} more events in record.json)")
    return rows
