"""The real coalition_node as a subprocess for the demo and the benchmarks
(additive to harness.node_proc, which the scenario tests use).

Differences from harness.node_proc.NodeProcess:
- the node runs in a process group of its own, so a Ctrl-C in the terminal
  reaches only the Python process, which then sends the node exactly one
  SIGINT (a second SIGINT makes the node exit at once with code 1);
- it can read the node's peak RSS (VmHWM) and CPU time from /proc;
- it leaves RUST_LOG alone (the node's own default filter applies).
It still gets SIGKILL if the Python process dies (PR_SET_PDEATHSIG).
"""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path
from typing import Optional, Sequence

from harness.node_proc import REPO_ROOT, _die_with_parent, node_binary

CLK_TCK = os.sysconf("SC_CLK_TCK")


class NodeRunner:
    """`coalition_node ARGS` in DDS domain `domain_id`, output to `log_path`."""

    def __init__(self, args: Sequence[str], domain_id: int, log_path: Path,
                 env: Optional[dict] = None, binary: Optional[Path] = None):
        self.binary = Path(binary) if binary else node_binary()
        if not self.binary.is_file():
            raise SystemExit(f"node binary {self.binary} not found: run launch_scripts/setup.sh")
        full_env = dict(os.environ)
        # No RUST_LOG of our own: the node's default filter ("info" for the
        # node, warnings for rustdds). RUST_LOG=info (what harness.node_proc
        # sets) also turns on rustdds's info logs, which under a telemetry
        # flood write ~100,000 lines a second and cost the node CPU.
        full_env["ROS_DOMAIN_ID"] = str(domain_id)
        full_env.update(env or {})
        self.log_path = Path(log_path)
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(self.log_path, "wb")
        self.command = [str(self.binary), *[str(a) for a in args]]
        self.proc = subprocess.Popen(self.command, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=full_env, cwd=REPO_ROOT,
                                     preexec_fn=_die_with_parent, process_group=0)
        self.pid = self.proc.pid

    @property
    def running(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout: float = 10.0) -> Optional[int]:
        """One SIGINT, then wait; SIGKILL after `timeout`. The exit code
        (None if it had to be killed)."""
        if self.running:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                self._close_log()
                return None
        self._close_log()
        return self.proc.returncode

    def kill(self) -> None:
        if self.running:
            self.proc.kill()
            self.proc.wait()
        self._close_log()

    def _close_log(self) -> None:
        if not self._log.closed:
            self._log.close()

    def log_tail(self, lines: int = 30) -> str:
        if not self._log.closed:
            self._log.flush()
        try:
            text = self.log_path.read_text(encoding="utf-8", errors="replace")
        except FileNotFoundError:
            return ""
        return "\n".join(text.splitlines()[-lines:])

    # -- /proc -------------------------------------------------------------------
    def status_kb(self, field: str) -> Optional[int]:
        """A `kB` field of /proc/PID/status (VmHWM, VmRSS), or None."""
        try:
            with open(f"/proc/{self.pid}/status", encoding="ascii") as f:
                for line in f:
                    if line.startswith(field + ":"):
                        return int(line.split()[1])
        except (OSError, ValueError):
            return None
        return None

    def cpu_seconds(self) -> Optional[float]:
        """User + system CPU time of the node so far (all its threads)."""
        try:
            with open(f"/proc/{self.pid}/stat", encoding="ascii") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            return (int(fields[11]) + int(fields[12])) / CLK_TCK
        except (OSError, ValueError, IndexError):
            return None

    def thread_cpu(self) -> dict:
        """thread name -> CPU seconds so far, summed over threads of one name."""
        out: dict = {}
        base = f"/proc/{self.pid}/task"
        try:
            tids = os.listdir(base)
        except OSError:
            return out
        for tid in tids:
            try:
                with open(f"{base}/{tid}/stat", encoding="ascii", errors="replace") as f:
                    text = f.read()
                name = text[text.index("(") + 1:text.rindex(")")]
                fields = text.rsplit(")", 1)[1].split()
                out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / CLK_TCK
            except (OSError, ValueError, IndexError):
                continue
        return out

    def udp_drops(self) -> Optional[int]:
        """Datagrams dropped by the kernel on the node's UDP sockets so far
        (receive buffer full): the `drops` column of /proc/net/udp for the
        sockets the node holds. None if unreadable."""
        try:
            inodes = set()
            for fd in os.listdir(f"/proc/{self.pid}/fd"):
                try:
                    target = os.readlink(f"/proc/{self.pid}/fd/{fd}")
                except OSError:
                    continue
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
            total = 0
            for table in ("/proc/net/udp", "/proc/net/udp6"):
                try:
                    with open(table, encoding="ascii") as f:
                        next(f)
                        for line in f:
                            cols = line.split()
                            if len(cols) >= 13 and cols[9] in inodes:
                                total += int(cols[12])
                except FileNotFoundError:
                    continue
            return total
        except (OSError, ValueError):
            return None

    def udp_rcvbuf(self) -> Optional[int]:
        """The kernel's default UDP receive buffer (net.core.rmem_default),
        for the report."""
        try:
            with open("/proc/sys/net/core/rmem_default", encoding="ascii") as f:
                return int(f.read())
        except (OSError, ValueError):
            return None
