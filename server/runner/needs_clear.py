"""The real arm's "needs operator clear" flag: a file in the data directory.

Written when a real-robot episode ends by an emergency stop, a robot fault or the death of its
worker (or of the service, seen by the worker as its command pipe closing); while it exists, the
service refuses to launch another real-robot episode (409) and a worker refuses to move the arm.
Only the operator removes it, with `motormind hw enable CONFIG` (which also clears the controller's
errors and verifies the arm again) after looking at the arm. It survives restarts on purpose.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

FILE_NAME = "arm-needs-clear.json"


class ArmNeedsClear(RuntimeError):
    """The arm was stopped by an e-stop, a fault or a dead worker and the operator has not cleared it."""


class NeedsClear:
    """The flag file of one data directory (`data_dir/arm-needs-clear.json`)."""

    def __init__(self, data_dir: str | Path) -> None:
        self.path = Path(data_dir) / FILE_NAME

    def mark(self, reason: str, episode_id: str | None = None) -> None:
        """Set the flag (the first reason is kept until the operator clears it)."""
        if self.path.exists():
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"reason": reason, "episode_id": episode_id, "at": time.time()}) + "\n")
        os.replace(tmp, self.path)

    def read(self) -> dict[str, Any] | None:
        """The flag's record, or None when the arm is clear (an unreadable file still counts as set)."""
        try:
            data = json.loads(self.path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError):
            return {"reason": f"unreadable flag file {self.path}", "episode_id": None}
        return data if isinstance(data, dict) else {"reason": str(data), "episode_id": None}

    def clear(self) -> bool:
        """Remove the flag; True when there was one."""
        try:
            self.path.unlink()
        except FileNotFoundError:
            return False
        return True

    def message(self, config: str = "CONFIG") -> str | None:
        """Why the arm may not move, and how to clear it; None when it may."""
        held = self.read()
        if held is None:
            return None
        episode = f" (episode {held['episode_id']})" if held.get("episode_id") else ""
        return (f"the arm needs an operator clear: {held.get('reason')}{episode}. Check the arm and the workspace, "
                f"then run `motormind hw enable {config} --data-dir {self.path.parent}`")
