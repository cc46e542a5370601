"""Several hosts on one machine: one network namespace per host, joined only to
each other through a Linux bridge in a namespace of its own.

    with Hosts(["a", "b", "fleet"]) as hosts:
        proc = hosts.start("a", ["target/release/coalition_node"], env=hosts.env())
        hosts.cut("a")     # the cable of host a is pulled ...
        hosts.heal("a")    # ... and plugged back in

Each host namespace (`coal<pid>-<host>`, or `coal<pid>-<tag>-<host>`) has `lo`
and `eth0` only: `eth0` is one end of a veth pair, 10.231.0.N/24, MTU 1500, multicast on, with the route
224.0.0.0/4 (DDS discovery) and no default route; the other end (`v-<host>`) is
a port of the bridge `br0` in the namespace `coal<pid>-br`. Nothing else is
connected, so no packet leaves the machine. `cut()` sets the bridge end of the
host's pair down (the host sees its carrier go, its own configuration stays as it
is, as when a cable is pulled); `heal()` sets it up again.

`close()` kills every process left in the namespaces and deletes them, also
after a failure; creating a `Hosts` first deletes the namespaces of earlier runs
whose process (the pid in the name) is gone. Needs root (`ip netns add`).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from .node_proc import REPO_ROOT, _die_with_parent

PREFIX = "coal"
SUBNET = "10.231.0"
MTU = 1500
MULTICAST_ROUTE = "224.0.0.0/4"
UDP_PROFILE = REPO_ROOT / "tests" / "python" / "fastdds_udp_profile.xml"
_NAME = re.compile(rf"^{PREFIX}(\d+)-")
_HOST = re.compile(r"^[a-z][a-z0-9]{0,9}$")


class HostsError(RuntimeError):
    """A namespace could not be made, checked or deleted (names the host)."""


def _ip(*args: str, check: bool = True) -> str:
    """Run `ip ARGS` and return its stdout; a failure raises HostsError with
    the command and its stderr."""
    done = subprocess.run(["ip", *args], capture_output=True, text=True)
    if check and done.returncode != 0:
        raise HostsError(f"ip {' '.join(args)}: {done.stderr.strip() or f'exit {done.returncode}'}")
    return done.stdout


def _netns_list() -> List[str]:
    return [line.split()[0] for line in _ip("netns", "list").splitlines() if line.strip()]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _delete_netns(ns: str) -> None:
    """Kill every process in namespace `ns` (SIGKILL), then delete it."""
    for pid in _ip("netns", "pids", ns, check=False).split():
        try:
            os.kill(int(pid), signal.SIGKILL)
        except (ProcessLookupError, ValueError):
            pass
    _ip("netns", "delete", ns, check=False)


def sweep_dead_runs() -> List[str]:
    """Delete the namespaces left by runs whose process is gone; returns their names."""
    swept = []
    for ns in _netns_list():
        m = _NAME.match(ns)
        if m and int(m.group(1)) != os.getpid() and not _pid_alive(int(m.group(1))):
            _delete_netns(ns)
            swept.append(ns)
    return swept


class Hosts:
    """One network namespace per host name, bridged together (see the module doc)."""

    def __init__(self, hosts: Sequence[str], tag: str = ""):
        """`hosts`: short lower-case names (at most 10 characters); `tag` (a few
        characters) tells apart two `Hosts` of one process."""
        if len(set(hosts)) != len(hosts) or not hosts:
            raise HostsError(f"hosts: need distinct names, got {list(hosts)}")
        for h in hosts:
            if not _HOST.match(h) or h == "br":
                raise HostsError(f"host name {h!r}: want [a-z][a-z0-9]{{0,9}}, not 'br'")
        sweep_dead_runs()
        if tag and not re.match(r"^[a-z0-9]{1,8}$", tag):
            raise HostsError(f"tag {tag!r}: want [a-z0-9]{{1,8}}")
        base = f"{PREFIX}{os.getpid()}-{tag}" if tag else f"{PREFIX}{os.getpid()}"
        self.bridge_ns = f"{base}-br"
        self.namespaces: Dict[str, str] = {h: f"{base}-{h}" for h in hosts}
        self.addresses: Dict[str, str] = {h: f"{SUBNET}.{i + 1}" for i, h in enumerate(hosts)}
        self.procs: List[subprocess.Popen] = []
        self._made: List[str] = []
        try:
            self._make()
        except BaseException:
            self.close()
            raise

    # -- set-up ---------------------------------------------------------------------
    def _add_ns(self, ns: str) -> None:
        if ns in _netns_list():
            _delete_netns(ns)
        _ip("netns", "add", ns)
        self._made.append(ns)
        _ip("-n", ns, "link", "set", "lo", "up")

    def _make(self) -> None:
        br = self.bridge_ns
        self._add_ns(br)
        _ip("-n", br, "link", "add", "br0", "type", "bridge", "mcast_snooping", "0", "stp_state", "0")
        _ip("-n", br, "link", "set", "br0", "mtu", str(MTU), "up")
        for host, ns in self.namespaces.items():
            self._add_ns(ns)
            port = f"v-{host}"
            _ip("-n", br, "link", "add", port, "mtu", str(MTU), "type", "veth",
                "peer", "name", "eth0", "netns", ns)
            _ip("-n", br, "link", "set", port, "master", "br0", "up")
            _ip("-n", ns, "addr", "add", f"{self.addresses[host]}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "mtu", str(MTU), "multicast", "on", "up")
            _ip("-n", ns, "route", "add", MULTICAST_ROUTE, "dev", "eth0")
        self.check()

    # -- checks ---------------------------------------------------------------------
    def links(self, host: str) -> Dict[str, dict]:
        """Interface name -> {"mtu", "flags", "addresses"} in `host`'s namespace."""
        ns = self.namespaces[host]
        out: Dict[str, dict] = {}
        for line in _ip("-n", ns, "-o", "link", "show").splitlines():
            m = re.match(r"^\d+:\s+([^:@]+)(?:@\S+)?:\s+<([^>]*)>.*\bmtu (\d+)", line)
            if m:
                out[m.group(1)] = {"flags": set(m.group(2).split(",")), "mtu": int(m.group(3)), "addresses": []}
        for line in _ip("-n", ns, "-o", "-4", "addr", "show").splitlines():
            parts = line.split()
            if len(parts) > 3 and parts[1] in out:
                out[parts[1]]["addresses"].append(parts[3])
        return out

    def routes(self, host: str) -> List[str]:
        """`ip route show table all` lines of `host` (IPv4: main, local, multicast)."""
        return [line.strip() for line in _ip("-n", self.namespaces[host], "-4", "route", "show", "table", "all")
                .splitlines() if line.strip()]

    def check(self) -> None:
        """Raise HostsError unless each host has exactly lo and eth0 (eth0 with
        its address, MTU 1500, multicast), the multicast route and no default route."""
        for host in self.namespaces:
            links = self.links(host)
            if set(links) != {"lo", "eth0"}:
                raise HostsError(f"host {host}: interfaces {sorted(links)}, want lo and eth0 only")
            eth0 = links["eth0"]
            want = f"{self.addresses[host]}/24"
            if eth0["mtu"] != MTU or "MULTICAST" not in eth0["flags"] or eth0["addresses"] != [want]:
                raise HostsError(f"host {host}: eth0 {eth0}, want mtu {MTU}, MULTICAST, {want}")
            routes = self.routes(host)
            if any(r.startswith("default") for r in routes):
                raise HostsError(f"host {host}: has a default route: {routes}")
            if not any(r.startswith(f"multicast {MULTICAST_ROUTE} dev eth0") or
                       r.startswith(f"{MULTICAST_ROUTE} dev eth0") for r in routes):
                raise HostsError(f"host {host}: no route {MULTICAST_ROUTE} dev eth0: {routes}")

    # -- processes -----------------------------------------------------------------
    def env(self, domain_id: int, rclpy: bool = False, extra: Optional[dict] = None) -> dict:
        """This process's environment for a process in a host: discovery range
        SUBNET, `domain_id`, and for an rclpy process the UDP-only Fast DDS
        profile (Fast DDS would otherwise pass data over shared memory, across
        namespaces)."""
        env = dict(os.environ)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
        env.pop("ROS_LOCALHOST_ONLY", None)
        env["ROS_DOMAIN_ID"] = str(domain_id)
        if rclpy:
            env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(UDP_PROFILE)
            env["PYTHONPATH"] = os.pathsep.join(
                p for p in (str(REPO_ROOT / "tests" / "python"), env.get("PYTHONPATH")) if p)
        env.update(extra or {})
        return env

    def prefix(self, host: str) -> List[str]:
        """The command prefix that runs a command in `host`."""
        if host not in self.namespaces:
            raise HostsError(f"host {host!r}: not one of {sorted(self.namespaces)}")
        return ["ip", "netns", "exec", self.namespaces[host]]

    def run(self, host: str, argv: Sequence[str], timeout: float = 30.0) -> subprocess.CompletedProcess:
        """Run `argv` in `host` to its end (stdout and stderr captured, text)."""
        return subprocess.run([*self.prefix(host), *map(str, argv)], capture_output=True, text=True,
                              timeout=timeout)

    def start(self, host: str, argv: Sequence[str], env: dict, log_path: Optional[Path] = None,
              stdin=subprocess.DEVNULL, stdout=None, stderr=None) -> subprocess.Popen:
        """Start `argv` in `host` (its pid is the command's: `ip netns exec`
        execs it). With `log_path`, stdout and stderr go to that file."""
        log = None
        if log_path is not None:
            Path(log_path).parent.mkdir(parents=True, exist_ok=True)
            log = open(log_path, "wb")
            stdout, stderr = log, subprocess.STDOUT
        try:
            proc = subprocess.Popen([*self.prefix(host), *map(str, argv)], env=env, stdin=stdin, stdout=stdout,
                                    stderr=stderr, cwd=REPO_ROOT, preexec_fn=_die_with_parent)
        finally:
            if log is not None:
                log.close()  # the child has its own copy
        self.procs.append(proc)
        return proc

    # -- links -----------------------------------------------------------------------
    def cut(self, host: str) -> None:
        """Pull `host`'s cable: its bridge port goes down (no frame in or out)."""
        self.prefix(host)
        _ip("-n", self.bridge_ns, "link", "set", f"v-{host}", "down")

    def heal(self, host: str) -> None:
        """Plug `host`'s cable back in."""
        self.prefix(host)
        _ip("-n", self.bridge_ns, "link", "set", f"v-{host}", "up")

    # -- tear-down -----------------------------------------------------------------
    def close(self) -> None:
        """Kill the started processes and everything else in the namespaces,
        then delete the namespaces (idempotent)."""
        for proc in self.procs:
            if proc.poll() is None:
                proc.kill()
        for proc in self.procs:
            try:
                proc.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                pass
        for ns in reversed(self._made):
            _delete_netns(ns)
        self._made = []

    def __enter__(self) -> "Hosts":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
