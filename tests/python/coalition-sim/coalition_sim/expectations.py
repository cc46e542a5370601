"""Expectations of a scenario, checked against the `Record` of a play.

Each has a name (given, or made from its kind and arguments) that the runner
prints with PASS/FAIL and a detail. `task` is a task id or a shell-style
pattern (`flood-*`) that must match at least one requested task; the
expectation holds when it holds for every matching task. Times are simulated
seconds: `assigned_within` from the task's request to its first ASSIGNED
answer (the runner holds the simulated clock at that deadline until the
answer arrives, so it means "assigned before the world moved that long on",
never a wall-clock bound: see `clock.SimClock.hold`), `completed_by` from the
start of the play.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Tuple

from .record import Record
from .spec import ScenarioError, check_keys, number, require_mapping, text

STATUSES = ("ASSIGNED", "INFEASIBLE", "REJECTED")


@dataclass
class Result:
    name: str
    ok: bool
    detail: str


@dataclass
class Expectation:
    kind: str
    name: str
    task: str = "*"
    seconds: float = 0.0
    status: str = ""

    def check(self, record: Record) -> Result:
        ok, detail = CHECKS[self.kind](self, record)
        return Result(self.name, ok, detail)

    def tasks(self, record: Record) -> List[str]:
        return [t for t in record.tasks() if fnmatch.fnmatchcase(t, self.task)]


def _per_task(check: Callable[[Expectation, Record, str], Optional[str]]):
    """An expectation over every matching task: `check` returns None when it
    holds for one, else what is wrong."""
    def run(e: Expectation, record: Record) -> Tuple[bool, str]:
        tasks = e.tasks(record)
        if not tasks:
            return False, f"no requested task matches {e.task!r}"
        wrong = [w for w in (check(e, record, t) for t in tasks) if w]
        if wrong:
            more = f" (and {len(wrong) - 3} more)" if len(wrong) > 3 else ""
            return False, f"{len(wrong)} of {len(tasks)} task(s): " + "; ".join(wrong[:3]) + more
        return True, f"holds for {len(tasks)} task(s)"
    return run


def _assigned_within(e: Expectation, record: Record, task: str) -> Optional[str]:
    a = record.first_answer(task)
    if a is None:
        return f"{task}: no answer"
    if a.status != "ASSIGNED":
        return f"{task}: {a.status} ({a.reason})"
    took = a.t - record.requested[task]
    return None if took <= e.seconds + 1e-6 else f"{task}: assigned after {took:.1f} s > {e.seconds:g} s"


def _status(e: Expectation, record: Record, task: str) -> Optional[str]:
    a = record.first_answer(task)
    if a is None:
        return f"{task}: no answer"
    return None if a.status == e.status else f"{task}: {a.status}, expected {e.status}"


def _staffed(e: Expectation, record: Record, task: str) -> Optional[str]:
    """Every sub-task has members in every ASSIGNED answer and revision."""
    return _subtasks_where(record, task, lambda ids, covered: bool(ids), "without members")


def _covered(e: Expectation, record: Record, task: str) -> Optional[str]:
    """Every sub-task is `covered` by its own team in every ASSIGNED answer
    and revision (always so in the `subtasks` coverage mode)."""
    return _subtasks_where(record, task, lambda ids, covered: covered, "not covered by their team")


def _subtasks_where(record: Record, task: str, good, what: str) -> Optional[str]:
    assigned = [a for a in record.answers_for(task) if a.status == "ASSIGNED"]
    if not assigned:
        return f"{task}: never ASSIGNED"
    for a in assigned:
        bad = [name for name, ids, covered in a.subtasks if not good(ids, covered)]
        if bad:
            return f"{task}: revision {a.revision} leaves sub-task(s) {bad} {what}"
    return None


def _repaired(e: Expectation, record: Record, task: str) -> Optional[str]:
    revs = [a for a in record.answers_for(task) if a.revision > 0]
    if not revs:
        return f"{task}: no revision"
    if not any(a.status == "ASSIGNED" for a in revs):
        return f"{task}: revisions {[(a.revision, a.status) for a in revs]}, none ASSIGNED"
    return None


def _replacement_arrived(e: Expectation, record: Record, task: str) -> Optional[str]:
    return None if record.replacement_arrivals.get(task) else f"{task}: no replacement member reached the target"


def _completed_by(e: Expectation, record: Record, task: str) -> Optional[str]:
    t = record.completed.get(task)
    if t is None:
        closed = record.closed.get(task)
        return f"{task}: not completed" + (f" ({closed[1]} at {closed[0]:.0f} s)" if closed else "")
    return None if t <= e.seconds else f"{task}: completed at {t:.1f} s > {e.seconds:g} s"


def _exclusive(e: Expectation, record: Record) -> Tuple[bool, str]:
    if record.violations:
        return False, "; ".join(record.violations[:3])
    return True, f"no robot in two coalitions over {len(record.answers)} answers"


CHECKS: Dict[str, Callable] = {
    "assigned_within": _per_task(_assigned_within),
    "status": _per_task(_status),
    "subtasks_staffed": _per_task(_staffed),
    "subtasks_covered": _per_task(_covered),
    "repaired": _per_task(_repaired),
    "replacement_arrived": _per_task(_replacement_arrived),
    "completed_by": _per_task(_completed_by),
    "exclusive_members": _exclusive,
}
_ARGS = {"assigned_within": ("task", "seconds"), "status": ("task", "is"), "subtasks_staffed": ("task",),
         "subtasks_covered": ("task",),
         "repaired": ("task",), "replacement_arrived": ("task",), "completed_by": ("task", "seconds")}


def parse(entry: dict, where: str) -> Expectation:
    """One `expect:` entry: {KIND: ARGS, name: optional}."""
    require_mapping(entry, where)
    kinds = [k for k in entry if k != "name"]
    if len(kinds) != 1 or kinds[0] not in CHECKS:
        raise ScenarioError(f"{where}: expected one of {sorted(CHECKS)} (and optionally `name`), "
                            f"got {sorted(entry)}")
    kind = kinds[0]
    args = entry[kind]
    if kind == "exclusive_members":
        if args is not True:
            raise ScenarioError(f"{where}.exclusive_members: expected `true`")
        return Expectation(kind, str(entry.get("name", "no robot in two coalitions")))
    w = f"{where}.{kind}"
    require_mapping(args, w)
    check_keys(args, w, _ARGS[kind], required=_ARGS[kind])
    e = Expectation(kind, "", task=text(args["task"], f"{w}.task"))
    if "seconds" in args:
        e.seconds = number(args["seconds"], f"{w}.seconds", minimum=0.0)
    if "is" in args:
        if args["is"] not in STATUSES:
            raise ScenarioError(f"{w}.is: expected one of {list(STATUSES)}, got {args['is']!r}")
        e.status = args["is"]
    extra = f" {e.status}" if e.status else (f" {e.seconds:g} s" if "seconds" in args else "")
    e.name = str(entry.get("name", f"{kind} {e.task}{extra}"))
    return e


def answer_deadlines(expectations: List[Expectation]) -> Dict[str, float]:
    """Task id pattern -> the simulated seconds its `assigned_within`
    expectations allow (the shortest), for `Simulation(answer_within=...)`."""
    out: Dict[str, float] = {}
    for e in expectations:
        if e.kind == "assigned_within":
            out[e.task] = min(e.seconds, out.get(e.task, e.seconds))
    return out


def check_all(expectations: List[Expectation], record: Record) -> List[Result]:
    results = [e.check(record) for e in expectations]
    if record.play_errors:
        results.append(Result("timeline played", False, "; ".join(record.play_errors)))
    return results
