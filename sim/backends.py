"""sim's VLM backends in the harness registry: `oracle` (privileged simulator state, not a VLM).

Importing this module registers them (`server.catalog.load_backends()` does). The oracle's
factory takes the episode's `TaskEnv` (`env=`) besides its settings::

    registry.create("oracle", env=env, noise="wrong_target=0.2", latency_ms=250)
"""

from __future__ import annotations

from typing import Any

from harness.vlm import registry
from harness.vlm.protocol import VLM
from sim.errors import SimError
from sim.oracle.noise import OracleNoise

ORACLE_DESCRIPTION = "ORACLE: privileged simulator state, not a VLM (test and demo backend)"
MODES = ("perception", "privileged")


def _noise(noise: str = "", latency_ms: float = 0.0) -> OracleNoise:
    try:
        return OracleNoise.parse(noise, latency_ms)
    except SimError as err:
        raise ValueError(str(err)) from None


def _mode(mode: str) -> str:
    if mode not in MODES:
        raise ValueError(f"unknown oracle mode {mode!r}; valid: {', '.join(MODES)}")
    return mode


def make_oracle(env: Any, noise: str = "", latency_ms: float = 0.0, mode: str = "perception") -> VLM:
    """The oracle of `env` (a `sim.env.TaskEnv`), with injected errors and latency; `mode`
    "perception" (the default) or "privileged"."""
    if env is None:
        raise ValueError("the oracle needs the episode's simulator (env=)")
    if _mode(mode) == "perception":
        return env.oracle(_noise(noise, latency_ms))  # type: ignore[no-any-return]
    return env.oracle(_noise(noise, latency_ms), mode=mode)  # type: ignore[no-any-return]


def describe_oracle(noise: str = "", latency_ms: float = 0.0, mode: str = "perception") -> str:
    """Check the oracle's settings; returns e.g. 'wrong_target=0.2,latency=250ms' ('none' without noise)."""
    _mode(mode)
    return _noise(noise, latency_ms).describe()


registry.register("oracle", make_oracle, ORACLE_DESCRIPTION, is_oracle=True, check=describe_oracle)
