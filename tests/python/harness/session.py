"""An rclpy session of the test process: its own context (and so its own DDS
domain), one node, and an executor spinning in a background thread.

Waiting never sleeps for a fixed time: `RosSession.wait_until()` re-checks a
condition whenever a subscription delivers a message (collectors notify the
session's condition variable) and at least every `POLL_S` seconds for
conditions that no message announces (graph changes, futures).
"""

from __future__ import annotations

import itertools
import os
import threading
import time
from typing import Any, Callable, Generic, List, Optional, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions

# Longest time between two checks of a waited-for condition.
POLL_S = 0.05

T = TypeVar("T")

_domain_counter = itertools.count()


def next_domain_id() -> int:
    """A DDS domain id for a new session, different for each session of this
    test process (up to 200 of them), so that the endpoints of one test's node
    (which DDS may keep announcing for a while after it stopped) are never
    seen by the next test. Starts from $ROS_DOMAIN_ID (set by netns_run.sh)."""
    base = int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    return (base + next(_domain_counter)) % 200 + 1


class WaitTimeout(AssertionError):
    """A waited-for condition did not hold in time (an assertion failure)."""


class RosSession:
    """One rclpy context + node + background executor."""

    def __init__(self, name: str = "coalition_test", domain_id: Optional[int] = None):
        self.domain_id = next_domain_id() if domain_id is None else domain_id
        self.context = Context()
        rclpy.init(
            context=self.context,
            domain_id=self.domain_id,
            signal_handler_options=SignalHandlerOptions.NO,
        )
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        # Notified on every delivered message; waits re-check their condition.
        self.cond = threading.Condition()
        self._events = 0  # messages delivered so far (under cond)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=f"spin-{name}", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.1)

    def notify(self) -> None:
        """Wake every waiter (called from subscription callbacks; holds the
        lock only to count, so delivery never waits for a waiter's check)."""
        with self.cond:
            self._events += 1
            self.cond.notify_all()

    def wait_until(self, predicate: Callable[[], Any], timeout: float, what: str) -> Any:
        """Return the first truthy value of `predicate()`, re-evaluated after
        every delivered message and at least every POLL_S; raise WaitTimeout
        after `timeout`. The predicate runs without the lock held."""
        deadline = time.monotonic() + timeout
        while True:
            with self.cond:
                seen = self._events
            value = predicate()
            if value:
                return value
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise WaitTimeout(f"timed out after {timeout:.1f}s waiting for {what}")
            with self.cond:
                if self._events == seen:  # nothing new since the check
                    self.cond.wait(min(POLL_S, remaining))

    def wait_future(self, future, timeout: float, what: str):
        """Wait for an rclpy future (completed by the background executor)."""
        self.wait_until(future.done, timeout, what)
        return future.result()

    def subscribe(self, msg_type, topic_name: str, qos: QoSProfile) -> "Collector":
        """A subscription that keeps every message it receives."""
        return Collector(self, msg_type, topic_name, qos)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

    def __enter__(self) -> "RosSession":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Collector(Generic[T]):
    """Keeps the messages of one subscription, in arrival order, with their
    arrival time (time.monotonic())."""

    def __init__(self, session: RosSession, msg_type, topic_name: str, qos: QoSProfile):
        self.session = session
        self.topic = topic_name
        self._lock = threading.Lock()
        self._items: List[tuple] = []
        self.subscription = session.node.create_subscription(msg_type, topic_name, self._on_message, qos)

    def _on_message(self, msg) -> None:
        with self._lock:
            self._items.append((time.monotonic(), msg))
        self.session.notify()

    # -- reading ----------------------------------------------------------------
    def messages(self, since: int = 0) -> List[T]:
        """Messages received so far (from index `since` on)."""
        with self._lock:
            return [m for _, m in self._items[since:]]

    def items(self, since: int = 0) -> List[tuple]:
        """(arrival time.monotonic(), message) pairs from index `since` on."""
        with self._lock:
            return list(self._items[since:])

    def mark(self) -> int:
        """Index of the next message to arrive (for `since=`)."""
        with self._lock:
            return len(self._items)

    def __len__(self) -> int:
        return self.mark()

    # -- waiting ----------------------------------------------------------------
    def wait_for(self, predicate: Callable[[T], bool], timeout: float, what: str, since: int = 0) -> T:
        """The first message (from index `since` on) for which `predicate` holds."""
        return self.wait_count(predicate, 1, timeout, what, since)[0]

    def wait_count(self, predicate: Callable[[T], bool], count: int, timeout: float, what: str,
                   since: int = 0) -> List[T]:
        """The first `count` messages (from index `since` on) for which
        `predicate` holds. Each message is checked once (incremental scan)."""
        found: List[T] = []
        cursor = [since]

        def find():
            new = self.messages(cursor[0])
            cursor[0] += len(new)
            found.extend(m for m in new if predicate(m))
            return (found[:count],) if len(found) >= count else None

        what = what if count == 1 else f"{count} x {what}"
        return self.session.wait_until(find, timeout, f"{what} on {self.topic}")[0]

    def wait_publishers(self, count: int = 1, timeout: float = 15.0) -> None:
        """Wait until at least `count` publishers are matched."""
        self.session.wait_until(lambda: self.subscription.get_publisher_count() >= count,
                                timeout, f"{count} publisher(s) matched on {self.topic}")


def wait_subscribers(session: RosSession, publisher, count: int = 1, timeout: float = 15.0) -> None:
    """Wait until `publisher` has at least `count` matched subscriptions."""
    session.wait_until(lambda: publisher.get_subscription_count() >= count, timeout,
                       f"{count} subscriber(s) matched on {publisher.topic_name}")
