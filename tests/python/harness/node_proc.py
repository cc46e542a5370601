"""The real node binary as a subprocess of the tests."""

from __future__ import annotations

import atexit
import ctypes
import os
import signal
import subprocess
import time
from pathlib import Path
from typing import List, Optional, Sequence

REPO_ROOT = Path(__file__).resolve().parents[3]

# Every node process started (and not yet reported), for the log sections that
# conftest.py adds to a failing test's report.
STARTED: List["NodeProcess"] = []


_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In the child before exec: get SIGKILL when the test process dies, so
    that a killed test run (timeout, Ctrl-C twice) leaves no node behind."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except OSError:
        pass


@atexit.register
def _kill_leftovers() -> None:
    for proc in STARTED:
        if proc.proc.poll() is None:
            proc.proc.kill()


def node_binary() -> Path:
    """$COALITION_NODE_BIN, else target/release/coalition_node."""
    return Path(os.environ.get("COALITION_NODE_BIN", REPO_ROOT / "target" / "release" / "coalition_node"))


class NodeProcess:
    """`coalition_node` started with `args` (e.g. ["--ros-args", "-p",
    "population:=50"]) in DDS domain `domain_id`, with RUST_LOG=info,rustdds=warn and its
    stdout and stderr in `log_path`. `prefix` goes before the binary (e.g.
    `ip netns exec NS`, which execs it: the pid is still the node's)."""

    def __init__(self, args: Sequence[str], domain_id: int, log_path: Path,
                 env: Optional[dict] = None, prefix: Sequence[str] = ()):
        self.args = [str(a) for a in args]
        self.domain_id = domain_id
        self.log_path = Path(log_path)
        binary = node_binary()
        if not binary.is_file():
            raise AssertionError(f"node binary {binary} not found: run launch_scripts/setup.sh "
                                 f"(or set COALITION_NODE_BIN)")
        full_env = dict(os.environ)
        full_env.setdefault("RUST_LOG", "info,rustdds=warn")
        full_env["ROS_DOMAIN_ID"] = str(domain_id)
        full_env.update(env or {})
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(self.log_path, "wb")
        self.command = [*prefix, str(binary), *self.args]
        self.proc = subprocess.Popen(self.command, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=full_env, cwd=REPO_ROOT,
                                     preexec_fn=_die_with_parent)
        STARTED.append(self)

    @property
    def running(self) -> bool:
        return self.proc.poll() is None

    def wait_exit(self, timeout: float) -> Optional[int]:
        """The exit code, or None if still running after `timeout`."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def log_text(self, tail_lines: Optional[int] = None) -> str:
        if not self._log.closed:
            self._log.flush()
        try:
            text = self.log_path.read_text(encoding="utf-8", errors="replace")
        except FileNotFoundError:
            return ""
        if tail_lines is not None:
            text = "\n".join(text.splitlines()[-tail_lines:])
        return text

    def stop(self, timeout: float = 5.0, expect_running: bool = True) -> Optional[int]:
        """SIGINT; assert that the node exits cleanly (code 0) within `timeout`.
        With `expect_running`, a node that had already exited is a failure too."""
        if self.running:
            self.proc.send_signal(signal.SIGINT)
            start = time.monotonic()
            code = self.wait_exit(timeout)
            if code is None:
                self.proc.kill()
                self.proc.wait()
                self._log.close()
                raise AssertionError(
                    f"coalition_node did not exit within {timeout:.0f}s of SIGINT; log tail:\n"
                    f"{self.log_text(60)}")
            elapsed = time.monotonic() - start
            self._log.close()
            if code != 0:
                raise AssertionError(
                    f"coalition_node exited with code {code} after SIGINT ({elapsed:.1f}s); "
                    f"log tail:\n{self.log_text(60)}")
            return code
        self._log.close()
        if expect_running:
            raise AssertionError(
                f"coalition_node had exited on its own with code {self.proc.returncode}; "
                f"log tail:\n{self.log_text(60)}")
        return self.proc.returncode

    def crash(self, timeout: float = 5.0) -> int:
        """kill -9 (SIGKILL: no clean-up, no flush), as a power cut or an OOM
        kill would stop the node; returns the exit code (-9)."""
        self.proc.send_signal(signal.SIGKILL)
        code = self.proc.wait(timeout=timeout)
        if not self._log.closed:
            self._log.close()
        return code

    def kill(self) -> None:
        """Kill without checks (clean-up after a failure)."""
        if self.running:
            self.proc.kill()
            self.proc.wait()
        if not self._log.closed:
            self._log.close()
