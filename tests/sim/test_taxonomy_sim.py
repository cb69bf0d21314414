"""The failure taxonomy on a real oracle episode: an Executor that always claims done too early.

With premature_done=1.0 every Executor answer is a done claim with its command dropped, so the
robot never moves; each attempt's measured verdict ("not holding") refutes the claim, and by the
rules (docs/taxonomy.md, attempt rule 5) each failed attempt is a false_done mark, none recovered.
"""

from __future__ import annotations

from harness.config import Budgets, EpisodeConfig
from harness.events import Event, ProposalPayload, VerdictPayload
from harness.taxonomy import diagnose
from sim.env import TaskEnv
from sim.oracle.noise import OracleNoise
from sim.tasks import get_task


def test_a_premature_done_episode_is_false_done() -> None:
    events: list[Event] = []
    config = EpisodeConfig(budgets=Budgets(attempts_per_subgoal=2, replans=0))
    with TaskEnv(get_task("pick_up_the_ketchup_and_place_it_in_the_basket"), seed=1) as env:
        summary = env.run_episode(config, backend=env.oracle(OracleNoise.parse("premature_done=1.0")),
                                  sinks=[events.append])
    assert summary["success"] is False and summary["failure"] == "replans_exhausted"  # no replan allowed

    failed = [e for e in events if isinstance(e.payload, VerdictPayload) and not e.payload.success]
    assert failed and all(isinstance(e.payload, VerdictPayload) and e.payload.source == "measured"
                          and e.payload.attempt_end == "done" for e in failed)
    proposals = [e.payload for e in events if isinstance(e.payload, ProposalPayload)]
    assert proposals and all(p.proposal.done and p.proposal.command is None for p in proposals)

    d = diagnose(events, summary["success"])
    assert d.outcome == "failed" and d.category == "false_done"
    assert [(m.category, m.seq, m.recovered) for m in d.marks] == [("false_done", e.seq, False) for e in failed]
    assert not d.verifier_disagrees and d.claim is None and d.assisted == ()
