"""Old event records, upgraded: an event log written by an earlier schema loads as today's events.

Version 1 (no `schema_version` in the record; the store's column default) differs from 2 in:

* `alert`: the attempt key was `attempt` (a string "subgoal.attempt.replans"); now `attempt_key`;
* payloads were free-form, so fields that nothing defines (from earlier code) are dropped.

A change that old records no longer validate against (a renamed or removed payload field, or one
in a model a payload embeds: `EpisodeConfig`, `Proposal`, `EpisodeResult`) bumps
`EVENT_SCHEMA_VERSION` and adds the upgrade from the previous version to `UPGRADES`;
`tests/harness/data/events_v1.jsonl` (a schema-1 log) fails the events tests until it does.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from harness.event_payloads import PAYLOAD_MODELS

LEGACY_VERSION = 1


def _alert_v1(p: dict[str, Any]) -> dict[str, Any]:
    if "attempt" in p and "attempt_key" not in p:
        p["attempt_key"] = str(p.pop("attempt"))
    return p


_V1_RENAMES: dict[str, Callable[[dict[str, Any]], dict[str, Any]]] = {"alert": _alert_v1}


def upgrade_v1(kind: str, payload: Mapping[str, Any]) -> dict[str, Any]:
    """A version-1 payload of `kind` in version 2's shape (unknown kinds are left to fail validation)."""
    p = dict(payload)
    rename = _V1_RENAMES.get(kind)
    if rename is not None:
        p = rename(p)
    model = PAYLOAD_MODELS.get(kind)
    if model is None:
        return p
    return {k: v for k, v in p.items() if k in model.model_fields}


UPGRADES: dict[int, Callable[[str, Mapping[str, Any]], dict[str, Any]]] = {LEGACY_VERSION: upgrade_v1}
