#!/usr/bin/env bash
# The main job (the README's run command): coalition_node with
# params/coalition_node.yaml, a simulated fleet of 1,000 robots (generated,
# seeded; battery and pose at 1 Hz) and a stream of 12 task requests (most
# feasible, one infeasible, one invalid, a TaskEvent COMPLETED midway), each
# answer printed as it arrives, then the fleet status. About 25 s; Ctrl-C
# stops it early (the node gets SIGINT and exits with code 0).
#
#   launch_scripts/run.sh [--robots N] [--requests K] [--seed S] [--interval SECONDS]
#
# (or DEMO_ROBOTS, DEMO_REQUESTS, DEMO_SEED, DEMO_INTERVAL in the environment).
# Steps: launch_scripts/setup.sh (idempotent: venv, rclpy wheels,
# coalition_msgs, release build), then tests/python/demo.py inside
# launch_scripts/netns_run.sh (a loopback-only network namespace: no DDS packet
# leaves the machine). The node's log goes to target/demo/coalition_node.log.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"

bash launch_scripts/setup.sh
exec bash launch_scripts/netns_run.sh "$ROOT/.venv/bin/python" "$ROOT/tests/python/demo.py" "$@"
