"""The oracle backend: privileged simulator state, answered in the model's own JSON."""

from sim.oracle.backend import ORACLE_MODEL, Goal, OracleVLM
from sim.oracle.view import ObjectView, OracleScene

__all__ = ["ORACLE_MODEL", "Goal", "ObjectView", "OracleScene", "OracleVLM"]
