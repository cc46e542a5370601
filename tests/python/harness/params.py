"""Talking to the node's parameter services (what `ros2 param` does).

A service request sent right after the service was discovered is sometimes
lost with ros2-client (shared/ros2-client-interop.md), so every call is
retried a few times, each attempt with its own timeout.
"""

from __future__ import annotations

from typing import Dict, List, Sequence

from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from .session import RosSession, WaitTimeout


class ParamClient:
    """Parameter client of the node `/ns/name` (fully qualified name)."""

    def __init__(self, session: RosSession, fully_qualified_name: str,
                 attempt_timeout: float = 3.0, attempts: int = 4):
        self.session = session
        self.name = fully_qualified_name
        self.client = AsyncParameterClient(session.node, fully_qualified_name)
        self.attempt_timeout = attempt_timeout
        self.attempts = attempts

    def wait_ready(self, timeout: float = 15.0) -> None:
        """Wait until all six parameter services are discovered."""
        self.session.wait_until(self.client.services_are_ready, timeout,
                                f"parameter services of {self.name}")

    def _call(self, make_future, what: str):
        last = None
        for _ in range(self.attempts):
            future = make_future()
            try:
                return self.session.wait_future(future, self.attempt_timeout, what)
            except WaitTimeout as e:  # lost request: send it again
                future.cancel()
                last = e
        raise AssertionError(f"{what}: no answer in {self.attempts} attempts ({last})")

    def list(self) -> List[str]:
        result = self._call(lambda: self.client.list_parameters(), f"list_parameters of {self.name}")
        return list(result.result.names)

    def get(self, names: Sequence[str]) -> Dict[str, object]:
        """name -> Python value (None for a parameter that is not set)."""
        result = self._call(lambda: self.client.get_parameters(list(names)),
                            f"get_parameters {list(names)} of {self.name}")
        return {n: (None if v.type == ParameterType.PARAMETER_NOT_SET else parameter_value_to_python(v))
                for n, v in zip(names, result.values)}

    def set(self, **values) -> Dict[str, tuple]:
        """Set parameters one request; name -> (successful, reason)."""
        params = [Parameter(n, value=v) for n, v in values.items()]
        result = self._call(lambda: self.client.set_parameters(params),
                            f"set_parameters {values} of {self.name}")
        return {p.name: (r.successful, r.reason) for p, r in zip(params, result.results)}
