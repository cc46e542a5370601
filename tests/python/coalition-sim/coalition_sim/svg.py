"""A map picture of one snapshot as SVG (no plotting library needed):
robots as dots coloured by state, task targets as squares, a line from each
member to its task's target, and the path driven by members that joined a
task by a repair (in orange)."""

from __future__ import annotations

from html import escape
from typing import List

from .record import Snapshot

COLOURS = {"idle": "#9e9e9e", "travel": "#1e88e5", "there": "#43a047", "silent": "#e53935",
           "failed": "#8e24aa", "stranded": "#6d4c41"}
TARGET_COLOURS = {"active": "#fb8c00", "completed": "#43a047", "requested": "#757575", "cancelled": "#757575",
                  "failed": "#e53935"}
SIZE = 640
MARGIN = 30


def render(snap: Snapshot) -> str:
    xs = [r[0] for r in snap.robots.values()] + [t[0] for t in snap.targets.values()]
    ys = [r[1] for r in snap.robots.values()] + [t[1] for t in snap.targets.values()]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    span = max(x1 - x0, y1 - y0, 1.0)
    scale = (SIZE - 2 * MARGIN) / span

    def px(x, y):  # map y grows up, SVG y grows down
        return MARGIN + (x - x0) * scale, SIZE - MARGIN - (y - y0) * scale

    out: List[str] = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{SIZE}" height="{SIZE + 40}" '
                      f'viewBox="0 0 {SIZE} {SIZE + 40}" font-family="sans-serif" font-size="12">',
                      f'<rect width="{SIZE}" height="{SIZE + 40}" fill="white"/>']
    for rid, (x, y, _state, task, _rep) in snap.robots.items():
        if task and task in snap.targets:
            ax, ay = px(x, y)
            bx, by = px(*snap.targets[task][:2])
            out.append(f'<line x1="{ax:.1f}" y1="{ay:.1f}" x2="{bx:.1f}" y2="{by:.1f}" stroke="#90caf9" '
                       f'stroke-width="0.6"/>')
    for rid, trail in snap.trails.items():
        pts = " ".join("%.1f,%.1f" % px(x, y) for x, y in trail + [snap.robots[rid][:2]])
        out.append(f'<polyline points="{pts}" fill="none" stroke="#ff6f00" stroke-width="2"/>')
    for rid, (x, y, state, _task, rep) in snap.robots.items():
        cx, cy = px(x, y)
        ring = ' stroke="#ff6f00" stroke-width="2"' if rep else ""
        out.append(f'<circle cx="{cx:.1f}" cy="{cy:.1f}" r="{4 if rep else 2.5}" '
                   f'fill="{COLOURS.get(state, "#000")}"{ring}><title>{escape(rid)} {state}</title></circle>')
    for tid, (x, y, status) in snap.targets.items():
        cx, cy = px(x, y)
        out.append(f'<rect x="{cx - 6:.1f}" y="{cy - 6:.1f}" width="12" height="12" fill="none" '
                   f'stroke="{TARGET_COLOURS.get(status, "#000")}" stroke-width="2.5"/>')
        if len(snap.targets) <= 12:
            out.append(f'<text x="{cx + 8:.1f}" y="{cy - 8:.1f}">{escape(tid)}</text>')
    legend = "  ".join(f"{k}" for k in COLOURS)
    out.append(f'<text x="{MARGIN}" y="{SIZE + 10}">t = {snap.t:.0f} s: {escape(snap.label)}</text>')
    out.append(f'<text x="{MARGIN}" y="{SIZE + 28}" fill="#555">dots: {legend} (colours: grey, blue, green, '
               f'red, purple, brown); orange ring/path: joined by a repair; squares: targets</text>')
    out.append("</svg>")
    return "\n".join(out)
