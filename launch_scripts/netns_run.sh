#!/usr/bin/env bash
# Run a command inside a fresh network namespace that has only loopback, so
# that no DDS packet (discovery multicast included) can leave the machine.
#
#   launch_scripts/netns_run.sh COMMAND [ARGS...]
#
# The namespace is made with `unshare --net` (util-linux): it is anonymous and
# vanishes when its last process exits, so nothing is left behind. Inside it,
# `lo` is brought up with multicast on and 224.0.0.0/4 routed to it (DDS
# discovery uses 239.255.0.1). The command gets this environment:
#   ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
#   ROS_DOMAIN_ID                   (kept if set, else a random value in 1..100)
#   FASTRTPS_DEFAULT_PROFILES_FILE  (kept if set, else tests/python/fastdds_profile.xml)
#   PATH, AMENT_PREFIX_PATH          (.venv first: its ros2 and packages)
# ROS_LOCALHOST_ONLY is not exported: Jazzy's rcl warns that it is deprecated
# whenever it is set, and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST does the same.
# The script exits with the command's exit code. Needs root (or, as another
# user, unprivileged user namespaces, which are then used as well).
set -euo pipefail

if [ "$#" -lt 1 ]; then
    echo "usage: $0 COMMAND [ARGS...]" >&2
    exit 2
fi

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
SELF="$ROOT/launch_scripts/$(basename "$0")"

if [ "${COALITION_NETNS_INSIDE:-}" != "1" ]; then
    # ---------------------------------------------------------- outside: make the namespace
    command -v unshare >/dev/null 2>&1 || {
        echo "netns_run.sh: unshare (util-linux) not found" >&2
        exit 1
    }
    if ! command -v ip >/dev/null 2>&1; then
        echo "netns_run.sh: installing iproute2" >&2
        DEBIAN_FRONTEND=noninteractive apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends iproute2 >/dev/null
    fi
    if [ "$(id -u)" = 0 ]; then
        UNSHARE=(unshare --net)
    else
        UNSHARE=(unshare --user --map-root-user --net)
    fi
    # exec: the command's exit code becomes ours, and the namespace dies with it.
    COALITION_NETNS_INSIDE=1 exec "${UNSHARE[@]}" -- bash "$SELF" "$@"
fi

# -------------------------------------------------------------- inside the new namespace
unset COALITION_NETNS_INSIDE
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo

# Refuse to run if anything but loopback is up (should never happen).
if ip -o link show up | grep -v -E '^[0-9]+: lo:' | grep -q .; then
    echo "netns_run.sh: an interface other than lo is up in the namespace" >&2
    ip -o link show up >&2
    exit 1
fi

export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
unset ROS_LOCALHOST_ONLY
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 1 ))}"
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$ROOT/tests/python/fastdds_profile.xml}"
# The venv's ros2 command line and its packages (coalition, coalition_msgs),
# ahead of a sourced ROS 2 installation's.
export PATH="$ROOT/.venv/bin:$PATH"
export AMENT_PREFIX_PATH="$ROOT/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"

exec "$@"
