"""The BDDL reader's one exception class."""

from __future__ import annotations

from sim.errors import SimError


class BddlError(SimError, ValueError):
    """A BDDL file the reader cannot parse or map. The message names the file, the form (with its
    line) and, where there is a choice, the valid options."""
