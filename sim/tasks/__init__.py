"""Tasks and suites: data plus success predicates over simulator state."""

# registration order: the base suite first
# isort: off
from sim.tasks import libero as _libero  # noqa: F401  (registers the 30 LIBERO-PRO base tasks)
from sim.tasks import pick_place as _pick_place  # noqa: F401  (registers the tasks)
from sim.tasks import adaptive as _adaptive  # noqa: F401  (registers the scene- and prompt-shift tasks)
from sim.tasks import dynamic as _dynamic  # noqa: F401  (registers the conveyor tasks)
from sim.tasks import dynamic_reasoning as _dynamic_reasoning  # noqa: F401  (registers the reference tasks)
# isort: on
from sim.tasks.layout import Placement
from sim.tasks.registry import TASKS, UnknownTask, get_task, list_tasks, register, suites
from sim.tasks.spec import TaskSpec

__all__ = ["TASKS", "Placement", "TaskSpec", "UnknownTask", "get_task", "list_tasks", "register", "suites"]
