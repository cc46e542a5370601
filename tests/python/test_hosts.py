"""The multi-host rig (harness/hosts.py): one network namespace per host, joined
only through a bridge, and that DDS really crosses it (and nothing else).

- the topology is what it claims: lo and eth0 only, MTU 1500, multicast on with a
  224.0.0.0/4 route, no default route; unicast and multicast cross the bridge,
  and not while a host's link is cut;
- rclpy in three hosts with the UDP-only Fast DDS profile: a listener hears
  talkers in two other hosts, and nothing a cut host publishes during the cut
  (so no data goes over shared memory);
- the real coalition_node in one host answers a request from the fleet host
  (RustDDS across the veth pairs, discovery range SUBNET).
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from harness import make_request
from harness.hosts import MTU, Hosts, HostsError
from harness.node_proc import NodeProcess
from harness.remote import RemoteFleet

pytestmark = pytest.mark.timeout(240)

DOMAIN_ID = 17
PORT = 7411  # not a DDS port of domain 17

# A UDP echo server (unicast, and multicast on 239.255.0.1), then prints "ready".
ECHO = r"""
import socket, struct, sys
u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
u.bind((sys.argv[1], int(sys.argv[2])))
m = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
m.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
m.bind(("239.255.0.1", int(sys.argv[2])))
m.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, struct.pack("4s4s", socket.inet_aton("239.255.0.1"),
             socket.inet_aton(sys.argv[1])))
print("ready", flush=True)
import select
while True:
    for s in select.select([u, m], [], [])[0]:
        data, peer = s.recvfrom(2048)
        u.sendto((b"multicast:" if s is m else b"unicast:") + data, peer)
"""

# Sends one datagram to (address, port) and waits up to 1 s for the echo;
# prints the echo or "timeout". Exit 0 either way.
PROBE = r"""
import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
s.settimeout(1.0)
try:
    s.sendto(b"hello", (sys.argv[1], int(sys.argv[2])))
    print(s.recvfrom(2048)[0].decode(), flush=True)
except (socket.timeout, OSError) as e:
    print("timeout", type(e).__name__, flush=True)
"""

# rclpy talker: publishes "HOST SEQ MONOTONIC" on /chatter every 20 ms.
TALKER = r"""
import sys, time, rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("talker_" + sys.argv[1])
pub = node.create_publisher(String, "/chatter", 10)
seq = 0
while rclpy.ok():
    msg = String()
    msg.data = f"{sys.argv[1]} {seq} {time.monotonic()}"
    pub.publish(msg)
    seq += 1
    time.sleep(0.02)
"""

# rclpy listener: prints every message of /chatter as a line.
LISTENER = r"""
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("listener")
node.create_subscription(String, "/chatter", lambda m: print(m.data, flush=True), 100)
rclpy.spin(node)
"""


@pytest.fixture
def hosts():
    with Hosts(["a", "b", "fleet"]) as h:
        yield h


def _probe(hosts: Hosts, src: str, dst_address: str) -> str:
    done = hosts.run(src, [sys.executable, "-c", PROBE, dst_address, PORT])
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


class Lines:
    """The stdout lines of a process, read in a thread."""

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc
        self.cond = threading.Condition()
        self.lines: list = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for raw in self.proc.stdout:
            with self.cond:
                self.lines.append(raw.decode().strip())
                self.cond.notify_all()

    def wait(self, predicate, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        with self.cond:
            while not (value := predicate(list(self.lines))):
                left = deadline - time.monotonic()
                assert left > 0, f"timed out after {timeout:.0f}s waiting for {what}; last lines {self.lines[-5:]}"
                self.cond.wait(min(0.1, left))
            return value


def test_topology(hosts):
    for host, address in hosts.addresses.items():
        links = hosts.links(host)
        assert set(links) == {"lo", "eth0"}, (host, links)
        assert links["eth0"]["mtu"] == MTU and "MULTICAST" in links["eth0"]["flags"], links
        assert links["eth0"]["addresses"] == [f"{address}/24"], links
        assert "UP" in links["lo"]["flags"], links
        routes = hosts.routes(host)
        assert not [r for r in routes if r.startswith("default")], routes
        main = [r for r in routes if "table" not in r and not r.startswith(("local", "broadcast", "multicast"))]
        assert sorted(main) == sorted([f"{address.rsplit('.', 1)[0]}.0/24 dev eth0 proto kernel scope link src "
                                       f"{address}", "224.0.0.0/4 dev eth0 scope link"]), routes
    bridge = subprocess.run(["ip", "-n", hosts.bridge_ns, "-o", "link", "show"], capture_output=True, text=True,
                            check=True).stdout
    ports = sorted(line.split(":")[1].strip().split("@")[0] for line in bridge.splitlines())
    assert ports == sorted(["lo", "br0", *(f"v-{h}" for h in hosts.addresses)]), bridge
    addrs = subprocess.run(["ip", "-n", hosts.bridge_ns, "-4", "-o", "addr", "show"], capture_output=True,
                           text=True, check=True).stdout
    assert [line.split()[1] for line in addrs.splitlines()] == ["lo"], addrs
    hosts.check()

    fleet = hosts.addresses["fleet"]
    echo = hosts.start("fleet", [sys.executable, "-c", ECHO, fleet, PORT], hosts.env(DOMAIN_ID),
                       stdout=subprocess.PIPE)
    Lines(echo).wait(lambda lines: "ready" in lines, 30, "the echo server")
    for src in ("a", "b"):
        assert _probe(hosts, src, fleet) == "unicast:hello", src
        assert _probe(hosts, src, "239.255.0.1") == "multicast:hello", src
    hosts.cut("a")
    assert _probe(hosts, "a", fleet).startswith("timeout")
    assert _probe(hosts, "b", fleet) == "unicast:hello"
    hosts.heal("a")
    hosts.check()  # the cut left the host's own configuration as it was
    for _ in range(20):  # the port comes back up within a few probes
        if _probe(hosts, "a", fleet) == "unicast:hello":
            break
    else:
        pytest.fail("host a unreachable after heal")


def test_bad_host_names():
    with pytest.raises(HostsError, match="distinct"):
        Hosts(["a", "a"])
    with pytest.raises(HostsError, match="host name 'Bad-1'"):
        Hosts(["Bad-1"])


def _dead_pid() -> int:
    pid = 4_000_000
    while Path(f"/proc/{pid}").exists():
        pid += 1
    return pid


def test_close_deletes_namespaces_and_processes():
    # A namespace of a run that died: the next Hosts deletes it.
    stale = f"coal{_dead_pid()}-a"
    subprocess.run(["ip", "netns", "add", stale], check=True)
    h = Hosts(["a", "b"], tag="c")
    assert stale not in subprocess.run(["ip", "netns", "list"], capture_output=True, text=True,
                                       check=True).stdout.split()
    proc = h.start("a", ["sleep", "600"], h.env(DOMAIN_ID))
    names = [h.bridge_ns, *h.namespaces.values()]
    h.close()
    assert proc.poll() is not None
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=True).stdout
    assert not [n for n in names if n in listed.split()], listed


def _chatter(lines, host: str, after: float = 0.0):
    """(seq, stamp) of the messages from `host` published after `after`."""
    out = []
    for line in lines:
        parts = line.split()
        if len(parts) == 3 and parts[0] == host and float(parts[2]) > after:
            out.append((int(parts[1]), float(parts[2])))
    return out


def _shared_memory(pid: int) -> list:
    """Fast DDS shared-memory segments mapped by process `pid`."""
    with open(f"/proc/{pid}/maps", encoding="utf-8") as f:
        return sorted({line.split()[-1] for line in f if "/dev/shm/fastrtps" in line})


def test_rclpy_crosses_only_the_bridge(hosts):
    env = hosts.env(DOMAIN_ID, rclpy=True)
    listener = Lines(hosts.start("fleet", [sys.executable, "-c", LISTENER], env, stdout=subprocess.PIPE))
    talkers = [hosts.start(host, [sys.executable, "-c", TALKER, host], env) for host in ("a", "b")]
    listener.wait(lambda ls: len(_chatter(ls, "a")) >= 10 and len(_chatter(ls, "b")) >= 10, 60,
                  "10 messages from each talker")
    # The UDP-only profile is in force: no process maps Fast DDS's shared memory
    # (with the built-in transports every one of them would).
    for proc in (listener.proc, *talkers):
        assert _shared_memory(proc.pid) == [], proc.args
    hosts.cut("a")
    cut_at = time.monotonic()  # a message stamped later was published after the cut
    listener.wait(lambda ls: len(_chatter(ls, "b", cut_at)) >= 20, 60, "20 messages from b after the cut")
    assert _chatter(listener.lines, "a", cut_at) == [], "a message published by a cut host arrived"
    hosts.heal("a")
    healed_at = time.monotonic()
    listener.wait(lambda ls: len(_chatter(ls, "a", healed_at)) >= 5, 60, "messages from a after the heal")


def test_node_answers_across_hosts(hosts, tmp_path):
    fleet = RemoteFleet(hosts, "fleet", DOMAIN_ID, tmp_path / "remote.log")
    try:
        fleet.call("watch")
        node = NodeProcess(["--ros-args", "-p", "status_period_s:=0.2", "-p", "seed:=1"], DOMAIN_ID,
                           tmp_path / "node.log", env=hosts.env(DOMAIN_ID), prefix=hosts.prefix("a"))
        fleet.call("fleet", n=20, seed=3)
        fleet.call("ready", timeout=60)
        fleet.call("send", requests=[dict(task_id="t1", subtasks=[("s", [1, 0, 0], [0, 1, 0])])])
        _, answer = fleet.wait(lambda: next((a for a in fleet.received("assignment") if a[1]["task_id"] == "t1"),
                                            None), 60, "the answer to t1")
        assert answer["status"] == 0 and answer["robot_ids"], answer
        node.stop()
    finally:
        fleet.close()
