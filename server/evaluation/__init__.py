"""Evaluation: `motormind eval` and the REST evaluation job share one specification (`spec`),
one record per episode (`records`) and one summary (`summary`); episodes run in a local worker
pool (`local`) or on Ray (`ray_pool`); `report`, `plots` and `compare` are made from the files.
`ablation` keeps the older seeded ablation sweep that `bench/ablations.py` prints."""

from server.evaluation.ablation import ABLATION_CONFIGS, ablation_table, run_seeded
from server.evaluation.spec import Configuration, EpisodeJob, EvalSpec, parse_seeds
from server.evaluation.summary import summarize

__all__ = ["ABLATION_CONFIGS", "Configuration", "EpisodeJob", "EvalSpec", "ablation_table", "parse_seeds",
           "run_seeded", "summarize"]
