"""Field checks for the scenario file: every error names the field."""

from __future__ import annotations

import math
from typing import Any, Iterable, List, Optional


class ScenarioError(ValueError):
    """An invalid scenario file or API argument; the message names the field."""


def require_mapping(value: Any, where: str) -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}: expected a mapping, got {type(value).__name__}")
    return value


def check_keys(d: dict, where: str, allowed: Iterable[str], required: Iterable[str] = ()) -> None:
    allowed = set(allowed)
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise ScenarioError(f"{where}: unknown field(s) {unknown} (known: {sorted(allowed)})")
    missing = [k for k in required if k not in d]
    if missing:
        raise ScenarioError(f"{where}: missing field(s) {missing}")


def number(value: Any, where: str, minimum: Optional[float] = None, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ScenarioError(f"{where}: must be finite, got {value!r}")
    if positive and not v > 0:
        raise ScenarioError(f"{where}: must be > 0, got {value!r}")
    if minimum is not None and v < minimum:
        raise ScenarioError(f"{where}: must be >= {minimum}, got {value!r}")
    return v


def integer(value: Any, where: str, minimum: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f"{where}: expected an integer, got {value!r}")
    if value < minimum:
        raise ScenarioError(f"{where}: must be >= {minimum}, got {value!r}")
    return value


def vector(value: Any, where: str, length: Optional[int] = None, minimum: Optional[float] = 0.0) -> List[float]:
    if not isinstance(value, list):
        raise ScenarioError(f"{where}: expected a list of numbers, got {value!r}")
    out = [number(v, f"{where}[{i}]", minimum=minimum) for i, v in enumerate(value)]
    if length is not None and len(out) != length:
        raise ScenarioError(f"{where}: expected {length} numbers, got {len(out)}")
    return out


def text(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise ScenarioError(f"{where}: expected a non-empty string, got {value!r}")
    return value
