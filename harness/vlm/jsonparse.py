"""Tolerant JSON extraction for model text: code fences, leading prose, trailing chatter."""

from __future__ import annotations

import json
import re
from typing import Any

_FENCE = re.compile(r"```(?:json|JSON)?\s*(.*?)```", re.DOTALL)


class JSONExtractionError(ValueError):
    """No JSON object could be found in the text."""


def extract_json_object(text: str) -> dict[str, Any]:
    """Return the first JSON object in `text`, looking inside code fences first."""
    candidates = [m.group(1) for m in _FENCE.finditer(text)] + [text]
    for chunk in candidates:
        chunk = chunk.strip()
        try:
            value = json.loads(chunk)
            if isinstance(value, dict):
                return value
        except json.JSONDecodeError:
            pass
        decoder = json.JSONDecoder()
        for start in (i for i, ch in enumerate(chunk) if ch == "{"):
            try:
                value, _ = decoder.raw_decode(chunk, start)
            except json.JSONDecodeError:
                continue
            if isinstance(value, dict):
                return value
    snippet = text.strip().replace("\n", " ")[:120]
    raise JSONExtractionError(f"no JSON object found in model output: {snippet!r}")
