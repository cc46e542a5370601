"""results/reliability.md: the measurements the reliability and soak tests
report, one `## section` per measurement, rewritten by each run."""

from __future__ import annotations

from .node_proc import REPO_ROOT

RESULTS = REPO_ROOT / "results" / "reliability.md"

HEAD = ("# Reliability\n\n"
        "Written by `tests/python/test_reliability.py` and `tests/python/test_soak.py` (run by\n"
        "`launch_scripts/test.sh`); each section is replaced by the next run of its test.\n")


def write_result(section: str, text: str) -> None:
    """Replace (or add) `## section` in results/reliability.md."""
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    old = RESULTS.read_text(encoding="utf-8") if RESULTS.exists() else HEAD
    parts = old.split("\n## ")
    sections = {p.split("\n", 1)[0]: p.rstrip() for p in parts[1:]}
    sections[section] = f"{section}\n\n{text.strip()}"
    body = "\n\n".join("## " + sections[k] for k in sorted(sections))
    RESULTS.write_text(HEAD.rstrip() + "\n\n" + body + "\n", encoding="utf-8")
