"""The worker's end of the dashboard stream: latest-wins slots in front of its one outgoing
queue, and the relay from the service's `stream` commands to the simulator's `LiveStream`.

Why slots: everything leaves the worker through one FIFO (events, keyframes, acks), and a
frame that waits there behind a burst of events is stale when it gets out. The stream's
messages go into one slot per key ("frame:<camera>", "poses") instead; the FIFO only carries a
marker for a slot that was empty, and the sender takes the slot's content when it reaches the
marker. So a newer frame replaces an unsent one (counted in `replaced`) and a slow pipe costs
frames, never a backlog.

Why a relay: the service's first `stream` command can arrive before the episode's robot exists
(the worker is still building the scene); the relay keeps the latest request and applies it
when the stream is attached. It parses a request only once a stream exists: the command thread
must not import the simulator while the main thread may be importing it (a concurrent import of
a package half initialised elsewhere fails with a KeyError on the package's name).
"""

from __future__ import annotations

import logging
import queue
import threading
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the simulator is imported only where a stream exists (a real-arm worker has none)
    from sim.live_stream import LiveStream

log = logging.getLogger("motormind.worker")
STREAM_OFF = "off"


@dataclass(frozen=True)
class LiveMarker:
    """In the worker's FIFO: "send the latest message of slot `key` now"."""

    key: str


class LiveLink:
    """Latest-wins slots feeding `fifo` (see the module docstring), and the stream relay."""

    def __init__(self, fifo: queue.Queue[Any]) -> None:
        self._fifo = fifo
        self._lock = threading.Lock()
        self._slots: dict[str, dict[str, Any]] = {}
        self._stream: LiveStream | None = None
        self._request: str | None = None  # the latest `stream` command's argument
        self.replaced = 0  # messages a newer one replaced before they were sent

    # ---- the stream's messages ---------------------------------------------------------------
    def put(self, key: str, message: dict[str, Any]) -> None:
        """From the stream (any thread): keep `message` as slot `key`'s latest."""
        with self._lock:
            waiting = key in self._slots
            self._slots[key] = message
            if waiting:
                self.replaced += 1
        if not waiting:
            self._fifo.put(LiveMarker(key))

    def take(self, marker: LiveMarker) -> tuple[str, dict[str, Any]] | None:
        """From the sender, at a marker: the worker message to send for it (None: nothing left)."""
        with self._lock:
            message = self._slots.pop(marker.key, None)
        return None if message is None else ("live", message)

    # ---- the service's requests --------------------------------------------------------------
    def request(self, arg: str) -> None:
        """A `stream` command: "off", or `StreamSettings` JSON ("" for the defaults) to watch for a lease.
        Raises StreamSettingsError for bad settings (the command is acknowledged as refused)."""
        with self._lock:
            self._request, stream = arg, self._stream
        if stream is not None:
            self._apply(stream, arg)

    @staticmethod
    def _apply(stream: LiveStream, arg: str) -> None:
        from sim.live_stream import StreamSettings  # imported already: the stream exists

        if arg.strip() == STREAM_OFF:
            stream.unwatch()
        else:
            stream.watch(StreamSettings.from_json(arg))

    def attach(self, stream: LiveStream) -> None:
        """The episode's stream exists now: apply the latest request, if it is still wanted."""
        from sim.live_stream import StreamSettingsError

        with self._lock:
            self._stream, arg = stream, self._request
        if arg is not None:
            try:
                self._apply(stream, arg)
            except StreamSettingsError as err:  # e.g. a camera this robot lacks: the stream stays off
                log.warning("live stream request refused: %s", err)

    def detach(self) -> dict[str, Any]:
        """The episode is over: stop the stream; returns its statistics (for the episode summary)."""
        with self._lock:
            stream, self._stream = self._stream, None
        if stream is None:
            return {}
        stream.unwatch()
        return {**asdict(stream.stats()), "replaced_before_sending": self.replaced}
