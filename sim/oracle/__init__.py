"""The oracle backend: simulator state (perception or privileged mode), answered in the model's own JSON."""

from sim.oracle.backend import ORACLE_MODEL, ORACLE_MODES, Goal, OracleMode, OracleVLM
from sim.oracle.view import ObjectView, OracleScene

__all__ = ["ORACLE_MODEL", "ORACLE_MODES", "Goal", "OracleMode", "ObjectView", "OracleScene", "OracleVLM"]
