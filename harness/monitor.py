"""The concurrent Monitor: one background thread per subgoal attempt (paper section 3.4).

It checks whenever an action starts (Motion Supervisor, on the latest observation published
while that action runs, so it judges the motion in progress) and periodically (the Scene
Monitor, alternating with the Motion Supervisor while a long action runs); the synchronous
schedule checks inline instead: the scene before each cycle, the motion after each action. INFO alerts become evidence;
a STOP alert cancels the running batch, so the Controller stops at the next action boundary or
motion sub-step and the pending actions are dropped. It never proposes
motion. When the attempt ends the monitor is told to stop and is not waited for; an answer that
arrives after that belongs to an ended attempt and is discarded.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

from harness.caller import RoleCaller
from harness.errors import HarnessError
from harness.events import AlertPayload, EventLog
from harness.robot import CancelToken
from harness.roles.monitor import MOTION_SUPERVISOR, SCENE_MONITOR, MonitorSpec, monitor_request
from harness.roles.planner import Subgoal
from harness.snapshot import AlertState, MonitorState
from harness.state import Observation


@dataclass(frozen=True)
class Alert:
    role: str
    level: str
    category: str
    message: str
    attempt_key: str


class AttemptMonitor:
    """Watches one attempt. `sync=True` runs the checks inline (the synchronous schedule)."""

    def __init__(self, caller: RoleCaller, log: EventLog, observe: Callable[[], Observation], instruction: str,
                 subgoal: Subgoal, attempt_key: str, period_s: float = 1.0, sync: bool = False) -> None:
        self._caller, self._log, self._observe = caller, log, observe
        self._instruction, self._subgoal, self.key = instruction, subgoal, attempt_key
        self._period, self.sync = period_s, sync
        self._lock = threading.Lock()
        self._active = True
        self._wake = threading.Event()
        self._started: tuple[str, float] | None = None  # (action, sim time it started), not yet checked
        self._running: str | None = None
        self._last_was_motion = False
        self._recent: list[str] = []
        self._batch: CancelToken | None = None
        self.alerts: list[Alert] = []
        self.stop_alert: Alert | None = None
        self._thread: threading.Thread | None = None

    # ---- lifecycle ----------------------------------------------------------------------
    def start(self) -> None:
        if not self.sync:
            self._thread = threading.Thread(target=self._loop, name=f"monitor-{self.key}", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        """End this attempt's monitoring without waiting for an in-flight call."""
        with self._lock:
            self._active = False
        self._wake.set()

    @property
    def active(self) -> bool:
        with self._lock:
            return self._active

    # ---- inputs from the main loop --------------------------------------------------------
    def set_batch(self, token: CancelToken | None) -> None:
        with self._lock:
            self._batch = token
            stop = self.stop_alert
        if token is not None and stop is not None:
            token.cancel(f"monitor STOP: {stop.message}")

    def motion_started(self, description: str, t_sim: float) -> None:
        """Called as an action starts; wakes the thread for a Motion Supervisor check of it."""
        with self._lock:
            self._started, self._running = (description, t_sim), description
        if not self.sync:
            self._wake.set()

    def motion_step(self, description: str, measured: str) -> None:
        """Called after each executed action with its measured outcome line (what the monitors'
        "recent motions" show); the synchronous schedule checks the finished action here."""
        with self._lock:
            self._running = None
            self._recent.append(measured)
        if self.sync:
            self._check(MOTION_SUPERVISOR, description, finished=True)

    def scene_check(self) -> None:
        """Run one Scene Monitor check inline (the synchronous schedule's periodic check)."""
        self._check(SCENE_MONITOR, "")

    def evidence(self) -> list[str]:
        with self._lock:
            return [f"monitor {a.level.upper()} ({a.category}): {a.message}" for a in self.alerts if a.level != "none"]

    def state(self) -> MonitorState:
        """What a cycle snapshot keeps: the attempt's alerts so far and the motion lines seen."""
        with self._lock:
            return MonitorState(alerts=[AlertState(role=a.role, level=a.level, category=a.category, message=a.message,
                                                   attempt_key=a.attempt_key) for a in self.alerts],
                                recent=list(self._recent))

    def restore(self, state: MonitorState) -> None:
        """Continue a forked attempt's monitoring with its alerts and motion lines (before `start`)."""
        with self._lock:
            self.alerts = [Alert(a.role, a.level, a.category, a.message, a.attempt_key) for a in state.alerts]
            self._recent = list(state.recent)
            self.stop_alert = next((a for a in self.alerts if a.level == "stop"), None)

    # ---- the thread -------------------------------------------------------------------------
    def _loop(self) -> None:
        while self.active:
            woke = self._wake.wait(self._period)
            self._wake.clear()
            if not self.active:
                return
            with self._lock:
                started, self._started = self._started, None
                running = self._running
            if woke and started is not None and running == started[0]:
                self._check(MOTION_SUPERVISOR, running, since=started[1])
            elif running is not None and not self._last_was_motion:
                # A long motion: periodic checks alternate between the motion and the scene.
                self._last_was_motion = True
                self._check(MOTION_SUPERVISOR, running)
            else:
                self._last_was_motion = False
                self._check(SCENE_MONITOR, "")

    def _observe_since(self, t_sim: float | None) -> Observation:
        """The latest observation, waiting briefly (up to ~0.3 s) for one taken after `t_sim`."""
        obs = self._observe()
        for _ in range(6):
            if t_sim is None or obs.t_sim > t_sim or not self.active:
                break
            self._wake.wait(0.05)
            obs = self._observe()
        return obs

    def _check(self, spec: MonitorSpec, running: str, since: float | None = None, finished: bool = False) -> None:
        try:
            obs = self._observe_since(since)
            with self._lock:
                recent = list(self._recent)
            request = monitor_request(spec, self._instruction, self._subgoal, obs, running, recent, finished)
            report = self._caller.call(request).value
        except HarnessError as err:  # a failed model call or a closed embodiment: recorded, never raised
            if self.active:
                self._log.emit(AlertPayload(role=spec.name, level="info", category="other", attempt_key=self.key,
                                            message=f"monitor call failed: {err}", discarded=False))
            return
        if not self.active:
            if not self._log.closed:  # recorded as discarded, unless the episode itself has ended
                self._log.emit(AlertPayload(role=spec.name, level=report.level, category=report.category,
                                            attempt_key=self.key, message=report.message, discarded=True))
            return
        if report.level == "none":
            return
        alert = Alert(spec.name, report.level, report.category, report.message, self.key)
        with self._lock:
            self.alerts.append(alert)
            token = self._batch
            if report.level == "stop" and self.stop_alert is None:
                self.stop_alert = alert
        self._log.emit(AlertPayload(role=spec.name, level=report.level, category=report.category,
                                    attempt_key=self.key, message=report.message, discarded=False))
        if report.level == "stop" and token is not None:
            token.cancel(f"monitor STOP: {report.message}")
