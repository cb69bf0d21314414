"""The perturbation package's one exception class."""

from __future__ import annotations

from sim.errors import SimError


class PerturbError(SimError, ValueError):
    """A perturbation that cannot be parsed or applied: an unknown kind or task, an index out of
    range, or a variant that would change nothing. The message lists what is valid."""
