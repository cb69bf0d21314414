"""Fixtures for the harness tests: a real loopback HTTP server playing scripted VLM answers."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

try:  # tests/harness may or may not be a package, depending on who adds an __init__.py
    from tests.harness.vlm_server import ScriptedVLMServer
except ModuleNotFoundError:  # pragma: no cover - rootless test directory
    from vlm_server import ScriptedVLMServer  # type: ignore[no-redef]


@pytest.fixture
def vlm_server() -> Iterator[ScriptedVLMServer]:
    """A fresh `ScriptedVLMServer` on 127.0.0.1 (free port); push `Reply`s to script it."""
    with ScriptedVLMServer() as server:
        yield server
