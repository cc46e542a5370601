"""The scenario file (YAML; docs/scenarios.md describes every field): the
fleet, the simulation settings, the node's parameters, a timeline of
requests, faults and operator events, and the expectations."""

from __future__ import annotations

import fnmatch
import random
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Union

import yaml

from harness.fleet import Robot, generate_robots, load_scenario

from . import expectations
from .model import BatteryModel
from .spec import ScenarioError, check_keys, integer, number, require_mapping, text, vector
from .taskspec import TaskSpec

TOP_FIELDS = ("name", "description", "seed", "sim", "node", "fleet", "timeline", "expect", "report")
SIM_FIELDS = ("speed", "duration", "stale_after_s", "battery")
ACTIONS = ("request", "silence", "fail", "resume", "cancel", "complete", "set_param", "snapshot")
ENTRY_FIELDS = ("at", "after", "label") + ACTIONS + ("count", "spread", "area")


@dataclass
class Selector:
    """Which robots a fault hits: `robot` ids, `member_of` a task (its
    `count` members farthest from the target, still driving if `travelling`),
    or the robots an earlier fault `label` hit."""
    robots: List[str] = field(default_factory=list)
    member_of: str = ""
    count: int = 1
    travelling: bool = True
    fault: str = ""


@dataclass
class Entry:
    where: str  # "timeline[3]", for messages
    action: str
    at: Optional[float] = None
    after_task: str = ""  # fire `delay` after this task's first ASSIGNED answer
    delay: float = 0.0
    label: str = ""
    task: Optional[TaskSpec] = None
    selector: Optional[Selector] = None
    argument: Union[str, Dict, None] = None  # task id (cancel, complete), params, snapshot label


@dataclass
class Scenario:
    name: str
    description: str
    seed: int
    robots: List[Robot]
    speed: float
    duration: float
    stale_after_s: float
    battery: BatteryModel
    node_params: Dict[str, object]
    timeline: List[Entry]
    expect: List[expectations.Expectation]
    snapshots: List[float]

    @staticmethod
    def load(path) -> "Scenario":
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as e:
            raise ScenarioError(f"{path}: {e}") from None
        return Scenario.parse(data, path.parent, default_name=path.stem)

    @staticmethod
    def parse(data: dict, base_dir: Path = Path("."), default_name: str = "scenario") -> "Scenario":
        require_mapping(data, "scenario")
        check_keys(data, "scenario", TOP_FIELDS, required=("fleet", "timeline"))
        seed = integer(data.get("seed", 1), "seed")
        sim = require_mapping(data.get("sim", {}) or {}, "sim")
        check_keys(sim, "sim", SIM_FIELDS)
        node = require_mapping(data.get("node", {}) or {}, "node")
        check_keys(node, "node", ("params",))
        params = require_mapping(node.get("params", {}) or {}, "node.params")
        report = require_mapping(data.get("report", {}) or {}, "report")
        check_keys(report, "report", ("snapshots",))
        duration = number(sim.get("duration", 600.0), "sim.duration", positive=True)
        entries = data["timeline"]
        if not isinstance(entries, list) or not entries:
            raise ScenarioError("timeline: expected a non-empty list")
        rng = random.Random(f"{seed}-timeline")
        timeline: List[Entry] = []
        for i, e in enumerate(entries):
            timeline.extend(_entry(e, f"timeline[{i}]", rng))
        _check_labels(timeline)
        requested = _check_task_refs(timeline)
        expect = data.get("expect", []) or []
        if not isinstance(expect, list):
            raise ScenarioError("expect: expected a list")
        parsed = [expectations.parse(x, f"expect[{k}]") for k, x in enumerate(expect)]
        for k, e in enumerate(parsed):
            if e.kind != "exclusive_members" and not any(fnmatch.fnmatchcase(t, e.task) for t in requested):
                raise ScenarioError(f"expect[{k}].{e.kind}.task: {e.task!r} matches no requested task")
        return Scenario(
            name=str(data.get("name", default_name)), description=str(data.get("description", "")), seed=seed,
            robots=_fleet(data["fleet"], base_dir),
            speed=number(sim.get("speed", 1.0), "sim.speed", positive=True), duration=duration,
            stale_after_s=number(sim.get("stale_after_s", 30.0), "sim.stale_after_s", positive=True),
            battery=_battery(sim.get("battery", {}) or {}),
            node_params=dict(params), timeline=timeline,
            expect=parsed,
            snapshots=[number(t, f"report.snapshots[{k}]", minimum=0.0)
                       for k, t in enumerate(report.get("snapshots", []) or [])],
        )


def _battery(d) -> BatteryModel:
    try:
        return BatteryModel.from_dict(require_mapping(d, "sim.battery"))
    except ValueError as e:
        raise ScenarioError(str(e)) from None


# -- fleet -----------------------------------------------------------------------------------
def _fleet(d, base_dir: Path) -> List[Robot]:
    require_mapping(d, "fleet")
    check_keys(d, "fleet", ("generate", "file", "robots"))
    robots: List[Robot] = []
    if "file" in d:
        try:
            robots += load_scenario(base_dir / text(d["file"], "fleet.file"))[0]
        except (OSError, ValueError, KeyError) as e:
            raise ScenarioError(f"fleet.file: {e}") from None
    for k, r in enumerate(d.get("robots", []) or []):
        try:
            robots.append(Robot.from_json(require_mapping(r, f"fleet.robots[{k}]")))
        except (KeyError, ValueError, TypeError) as e:
            raise ScenarioError(f"fleet.robots[{k}]: {e!r}") from None
    groups = d.get("generate", [])
    for k, g in enumerate(groups if isinstance(groups, list) else [groups]):
        robots += _generate(g, f"fleet.generate[{k}]")
    if not robots:
        raise ScenarioError("fleet: no robots (give generate, file or robots)")
    ids = [r.id for r in robots]
    if len(set(ids)) != len(ids):
        raise ScenarioError("fleet: robot ids must be unique (give each generated group its own prefix)")
    kinds = {(len(r.sensing), len(r.actuating)) for r in robots}
    if len(kinds) != 1:
        raise ScenarioError(f"fleet: robots have different vector lengths {sorted(kinds)}")
    return robots


def _generate(g, where: str) -> List[Robot]:
    """A group from problem.md's generator; `area` and `battery` re-draw
    positions and battery levels uniformly in the given ranges."""
    require_mapping(g, where)
    check_keys(g, where, ("count", "seed", "prefix", "area", "battery"), required=("count",))
    count = integer(g["count"], f"{where}.count", minimum=1)
    seed = integer(g.get("seed", 1), f"{where}.seed")
    robots = generate_robots(count, seed, id_prefix=str(g.get("prefix", "r")))
    rng = random.Random(f"{seed}-layout")
    if "area" in g:
        x0, y0, x1, y1 = vector(g["area"], f"{where}.area", length=4, minimum=None)
        for r in robots:
            r.position = [rng.uniform(x0, x1), rng.uniform(y0, y1), 0.0]
    if "battery" in g:
        lo, hi = vector(g["battery"], f"{where}.battery", length=2)
        if not 0.0 <= lo <= hi <= 1.0:
            raise ScenarioError(f"{where}.battery: expected 0 <= low <= high <= 1, got {[lo, hi]}")
        for r in robots:
            r.battery = rng.uniform(lo, hi)
    return robots


# -- timeline --------------------------------------------------------------------------------
def _entry(e, where: str, rng: random.Random) -> List[Entry]:
    require_mapping(e, where)
    check_keys(e, where, ENTRY_FIELDS)
    actions = [a for a in ACTIONS if a in e]
    if len(actions) != 1:
        raise ScenarioError(f"{where}: expected exactly one action of {list(ACTIONS)}, got {actions}")
    action = actions[0]
    base = Entry(where, action, label=str(e.get("label", "")))
    if ("at" in e) == ("after" in e):
        raise ScenarioError(f"{where}: give exactly one of `at` (seconds) and `after` ({{assigned: TASK, delay: s}})")
    if "at" in e:
        base.at = number(e["at"], f"{where}.at", minimum=0.0)
    else:
        after = require_mapping(e["after"], f"{where}.after")
        check_keys(after, f"{where}.after", ("assigned", "delay"), required=("assigned",))
        base.after_task = text(after["assigned"], f"{where}.after.assigned")
        base.delay = number(after.get("delay", 0.0), f"{where}.after.delay", minimum=0.0)
    if action != "request" and any(k in e for k in ("count", "spread", "area")):
        raise ScenarioError(f"{where}: count, spread and area belong to a request")
    if action == "request":
        return _requests(e, where, base, rng)
    value = e[action]
    if action in ("silence", "fail", "resume"):
        base.selector = _selector(value, f"{where}.{action}")
    elif action in ("cancel", "complete"):
        base.argument = text(value, f"{where}.{action}")
    elif action == "set_param":
        base.argument = dict(require_mapping(value, f"{where}.set_param"))
    else:
        base.argument = str(value)
    return [base]


def _requests(e: dict, where: str, base: Entry, rng: random.Random) -> List[Entry]:
    """One request, or `count` of them `spread` seconds apart (ids from the
    `{i}` in the id; targets uniform in `area` when given)."""
    count = integer(e.get("count", 1), f"{where}.count", minimum=1)
    spread = number(e.get("spread", 0.0), f"{where}.spread", minimum=0.0)
    task = require_mapping(e["request"], f"{where}.request")
    tid = text(task.get("id"), f"{where}.request.id")
    if count > 1 and "{i}" not in tid:
        raise ScenarioError(f"{where}.request.id: a request with count > 1 needs `{{i}}` in its id")
    area = vector(e["area"], f"{where}.area", length=4, minimum=None) if "area" in e else None
    out = []
    for i in range(count):
        target = None
        if area is not None:
            target = [round(rng.uniform(area[0], area[2]), 1), round(rng.uniform(area[1], area[3]), 1), 0.0]
        entry = Entry(**{**base.__dict__})
        entry.task = TaskSpec.parse(task, f"{where}.request", task_id=tid.replace("{i}", str(i)), target=target)
        if entry.at is not None:
            entry.at += i * spread
        else:
            entry.delay += i * spread
        out.append(entry)
    return out


def _selector(v, where: str) -> Selector:
    if isinstance(v, str):
        return Selector(robots=[v])
    if isinstance(v, list):
        return Selector(robots=[text(x, f"{where}[{k}]") for k, x in enumerate(v)])
    require_mapping(v, where)
    check_keys(v, where, ("member_of", "count", "travelling", "fault"))
    if ("member_of" in v) == ("fault" in v):
        raise ScenarioError(f"{where}: give a robot id, a list of ids, {{member_of: TASK}} or {{fault: LABEL}}")
    if "fault" in v:
        return Selector(fault=text(v["fault"], f"{where}.fault"))
    travelling = v.get("travelling", True)
    if not isinstance(travelling, bool):
        raise ScenarioError(f"{where}.travelling: expected true or false")
    return Selector(member_of=text(v["member_of"], f"{where}.member_of"),
                    count=integer(v.get("count", 1), f"{where}.count", minimum=1), travelling=travelling)


def _check_labels(timeline: List[Entry]) -> None:
    labels = set()
    for e in timeline:
        if e.selector is not None and e.selector.fault and e.selector.fault not in labels:
            raise ScenarioError(f"{e.where}: no earlier entry has label {e.selector.fault!r}")
        if e.label:
            labels.add(e.label)


def _check_task_refs(timeline: List[Entry]) -> set:
    """Task ids are requested once, and every entry that names a task names
    a requested one. Returns the requested ids."""
    requested = set()
    for e in timeline:
        if e.task is not None:
            if e.task.id in requested:
                raise ScenarioError(f"{e.where}.request.id: task id {e.task.id!r} is requested twice")
            requested.add(e.task.id)
    for e in timeline:
        refs = [("after.assigned", e.after_task)]
        if e.selector is not None:
            refs.append((f"{e.action}.member_of", e.selector.member_of))
        if e.action in ("cancel", "complete"):
            refs.append((e.action, e.argument))
        for where, tid in refs:
            if tid and tid not in requested:
                raise ScenarioError(f"{e.where}.{where}: task {tid!r} is not requested in the timeline")
    return requested
