"""The diagnostic benchmark of paper section 2 (appendix B): action selection, progress
assessment and subgoal completion as image-conditioned questions about a local subgoal.

This package holds the question format, the prompts (`prompts/*.txt`), the strict answer
schemas, the request builder, reference answerers and scoring; it imports nothing of the
simulator (`sim.diagnostics` builds datasets from oracle rollouts).
"""

from harness.diagnostics.questions import CAPABILITIES, Capability, Dataset, Manifest, Provenance, Question
from harness.diagnostics.schemas import ActionAnswer, LabelAnswer

__all__ = ["CAPABILITIES", "ActionAnswer", "Capability", "Dataset", "LabelAnswer", "Manifest", "Provenance",
           "Question"]
