"""WebSocket messages, serialised once per message (not once per client).

Every message is a JSON object with a `type`:

* ``{"type": "event", "event": <Event>}`` - every non-frame record, in `seq` order, never dropped
  (`harness.events.Event` as JSON: `schema_version`, `episode_id`, `seq`, `t_wall`, `t_sim`,
  `kind`, and `payload`, an object whose fields the kind's payload model defines);
* ``{"type": "frame", "episode_id", "seq", "camera", "t_sim", "t_wall", "jpeg_b64"}`` - a camera
  image for the `frame` event `seq`; a slow client gets only the latest per camera;
* ``{"type": "status", "episode_id", "status", "success", "failure", "failure_detail"}`` - episode
  status changes; after a terminal status the server closes with code 1000.

Bus messages are dicts with `type`, `seq` (events), `camera` (frames), `status`, and `text`.
"""

from __future__ import annotations

import base64
import json
from typing import Any

from harness.events import Event
from harness.status import TERMINAL_STATUSES

TERMINAL = TERMINAL_STATUSES


def event_message(event: Event) -> dict[str, Any]:
    return {"type": "event", "seq": event.seq, "text": json.dumps({"type": "event", "event": event.record()})}


def frame_message(episode_id: str, frame: dict[str, Any]) -> dict[str, Any]:
    body = {"type": "frame", "episode_id": episode_id, "seq": frame["seq"], "camera": frame["camera"],
            "t_sim": frame["t_sim"], "t_wall": frame["t_wall"], "jpeg_b64": base64.b64encode(frame["jpeg"]).decode()}
    return {"type": "frame", "seq": frame["seq"], "camera": frame["camera"], "text": json.dumps(body)}


def status_message(episode_id: str, status: str, success: bool | None = None, failure: str | None = None,
                   failure_detail: str = "") -> dict[str, Any]:
    body = {"type": "status", "episode_id": episode_id, "status": status, "success": success, "failure": failure,
            "failure_detail": failure_detail}
    return {"type": "status", "status": status, "text": json.dumps(body)}
