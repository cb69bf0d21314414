"""ControlHooks: the functions SimRobot's stepping thread runs after every control period.

Hooks run in registration order; one that raises is removed (so it cannot fail every tick) and
its failure is recorded and returned, for SimRobot to end the running step as a "fault".
`add`, `remove` and `errors` may be called from any thread; `run` belongs to the stepping thread.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from sim.armsim import ArmSim, ControlHookError

ControlHook = Callable[[ArmSim], None]


class ControlHooks:
    """The control hooks of one SimRobot (named `owner` in failure messages)."""

    def __init__(self, owner: str) -> None:
        self.owner = owner
        self._lock = threading.Lock()
        self._hooks: tuple[ControlHook, ...] = ()
        self._errors: list[ControlHookError] = []

    def add(self, fn: ControlHook) -> None:
        with self._lock:
            self._hooks = (*self._hooks, fn)

    def remove(self, fn: ControlHook) -> None:
        with self._lock:
            self._hooks = tuple(h for h in self._hooks if h is not fn)

    def errors(self) -> list[ControlHookError]:
        """Every hook failure so far."""
        with self._lock:
            return list(self._errors)

    def run(self, sim: ArmSim) -> ControlHookError | None:
        """Run every hook on `sim`; the first that raises is removed and its failure returned
        (the hooks after it do not run this period). Their wall time goes to `sim.profile`."""
        t0 = time.perf_counter()
        try:
            return self._run(sim)
        finally:
            sim.profile.add("hooks", time.perf_counter() - t0)

    def _run(self, sim: ArmSim) -> ControlHookError | None:
        for hook in self._hooks:
            try:
                hook(sim)
            except Exception as exc:  # noqa: BLE001 - recorded, then reported to the step's caller
                name = getattr(hook, "__qualname__", None) or repr(hook)
                failure = ControlHookError(
                    f"{self.owner}: control hook {name} failed at t_sim={float(sim.data.time):.2f} s "
                    f"({type(exc).__name__}: {exc}); the hook was removed")
                failure.__cause__ = exc
                self.remove(hook)
                with self._lock:
                    self._errors.append(failure)
                return failure
        return None
