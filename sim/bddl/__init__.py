"""A reader for LIBERO's BDDL task files and their mapping into the xArm6's workspace.

`load_bddl(path)` / `parse_bddl(text)` give a typed `BddlProblem` (sim.bddl.model);
`map_problem(problem)` (sim.bddl.mapping) turns it into a `MappedTask`: model names, placement
regions in the robot base frame (reach-checked) and the goal as predicate specifications.
Everything the reader cannot parse or map raises `BddlError`.
"""

from sim.bddl.errors import BddlError
from sim.bddl.model import BddlProblem
from sim.bddl.parser import load_bddl, parse_bddl, parse_goal, with_goal

__all__ = ["BddlError", "BddlProblem", "load_bddl", "parse_bddl", "parse_goal", "with_goal"]
