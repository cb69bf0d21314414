"""The background Memory writer (paper section 3.4).

After each assessment the loop asks for a new note; the writer runs on its own thread, readers
take the latest finished note and never wait, and requests that pile up while a call is in
flight are consolidated: the next call covers every log line since the last accepted note.
"""

from __future__ import annotations

import threading

from harness.caller import RoleCaller
from harness.errors import HarnessError
from harness.events import EventLog, MemoryNotePayload
from harness.roles.memory import memory_request
from harness.snapshot import MemoryState


class MemoryWriter:
    def __init__(self, caller: RoleCaller, log: EventLog, instruction: str, sync: bool = False) -> None:
        self._caller, self._log, self.sync = caller, log, sync
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._instruction = instruction
        self._plan: list[str] = []
        self._lines: list[str] = []
        self._covered = 0  # log lines already folded into the accepted note
        self._requested = 0  # log length at the newest request
        self._note = ""
        self._closed = False
        self.writes = 0
        self.requests = 0
        self._thread: threading.Thread | None = None
        if not sync:
            self._thread = threading.Thread(target=self._loop, name="memory-writer", daemon=True)
            self._thread.start()

    def latest(self) -> str:
        """The latest finished note; never waits for a write in progress."""
        with self._lock:
            return self._note

    def request(self, new_lines: list[str], plan: list[str], instruction: str) -> None:
        with self._lock:
            self._lines.extend(new_lines)
            self._plan, self._instruction = list(plan), instruction
            self._requested = len(self._lines)
            self.requests += 1
            self._wake.notify()
        if self.sync:
            self._write_once()

    def state(self) -> MemoryState:
        """What a cycle snapshot keeps: the accepted note, the log and the pending request."""
        with self._lock:
            return MemoryState(note=self._note, plan=list(self._plan), instruction=self._instruction,
                               lines=list(self._lines), covered=self._covered, requested=self._requested)

    def restore(self, state: MemoryState) -> None:
        """Continue from a snapshot's memory (a fork); a request that was pending is made again."""
        with self._lock:
            self._note, self._plan, self._instruction = state.note, list(state.plan), state.instruction
            self._lines, self._covered, self._requested = list(state.lines), state.covered, state.requested
            self._wake.notify()
        if self.sync and self._requested > self._covered:
            self._write_once()

    def close(self) -> None:
        with self._lock:
            self._closed = True
            self._wake.notify()

    def _loop(self) -> None:
        while True:
            with self._lock:
                while not self._closed and self._requested <= self._covered:
                    self._wake.wait()
                if self._closed:
                    return
            self._write_once()

    def _write_once(self) -> None:
        with self._lock:
            upto = self._requested
            lines = self._lines[self._covered:upto]
            last, plan, instruction = self._note, list(self._plan), self._instruction
        if not lines:
            return
        try:
            note = self._caller.call(memory_request(instruction, plan, last, lines)).value
        except HarnessError as err:  # recorded as data; the next request retries
            self._log.emit(MemoryNotePayload(ok=False, error=str(err), covered=upto))
            with self._lock:
                self._covered = upto  # do not spin on a failing backend; the next request retries
            return
        with self._lock:
            if self._closed:
                return  # the episode has ended: a note finished after that is not part of it
            self._note, self._covered = note.note, upto
            self.writes += 1
        self._log.emit(MemoryNotePayload(ok=True, note=note.note, facts=list(note.facts), covered=upto,
                                         lines=len(lines)))
