#!/usr/bin/env bash
# Plays a scenario file (docs/scenarios.md) against a fresh coalition_node and
# a living simulated fleet, checks its expectations and writes a report:
#
#   launch_scripts/scenario.sh FILE [--speed K] [--out DIR]
#
#   FILE      a YAML scenario (examples: tests/scenarios/*.yaml)
#   --speed   time factor: 1 wall second = K simulated seconds (default: the
#             file's sim.speed); the node's staleness is scaled with it, and
#             the world waits at an assigned_within deadline for the answer
#   --out     report folder (default target/scenarios/NAME): report.md (timeline,
#             per-task times, utilisation, map pictures map_N.svg), record.json
#             and the node's log
#
# Exit code: 0 when every expectation holds, 1 when one fails (each failing
# expectation is printed with its name), 2 for an invalid file or a node that
# did not start. Steps: launch_scripts/setup.sh (idempotent), then
# `python -m coalition_sim` inside launch_scripts/netns_run.sh (a loopback-only
# network namespace: no DDS packet leaves the machine).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"

if [ "$#" -lt 1 ] || [ "$1" = "-h" ] || [ "$1" = "--help" ]; then
    sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'
    [ "$#" -ge 1 ] && exit 0 || exit 2
fi

# Paths given relative to the caller's folder stay valid after the cd.
FILE="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
shift
ARGS=()
while [ "$#" -gt 0 ]; do
    case "$1" in
        --out)
            [ "$#" -ge 2 ] || { echo "scenario.sh: --out needs a folder" >&2; exit 2; }
            mkdir -p "$2"
            ARGS+=(--out "$(cd "$2" && pwd)")
            shift 2
            ;;
        *)
            ARGS+=("$1")
            shift
            ;;
    esac
done

cd "$ROOT"
bash launch_scripts/setup.sh >&2
exec bash launch_scripts/netns_run.sh "$ROOT/.venv/bin/python" -m coalition_sim "$FILE" "${ARGS[@]}"
