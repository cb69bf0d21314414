"""A job's `perturb` field: validated against its tasks, stored, and run (over real HTTP)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.server.live import Live, live_server

TASK = "pick_up_the_ketchup_and_place_it_in_the_basket"


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    with live_server(tmp_path_factory.mktemp("perturb")) as srv:
        yield srv


def test_bad_conditions_are_refused_with_what_is_valid(live: Live) -> None:
    for body, words in (
        ({"tasks": [TASK], "perturb": "lan:9"}, ["lan:0..lan:2"]),
        ({"tasks": [TASK], "perturb": "colour"}, ["lan", "object", "swap", "task", "environment"]),
        ({"tasks": ["put_ketchup_in_basket"], "perturb": "lan"}, ["LIBERO suites"]),
    ):
        r = live.http.post("/jobs", json=body)
        assert r.status_code == 422, r.text
        for w in words:
            assert w in r.text, (w, r.text)


def test_a_perturbed_job_runs_the_condition(live: Live) -> None:
    job = live.submit({"tasks": [TASK], "seeds": [0], "perturb": "lan:0"})
    assert job["perturb"] == "lan:0"
    done = live.wait_job(job["id"], ("finished",), timeout=300)
    ep = live.episode(done["episode_ids"][0])
    base = live.http.get("/tasks", params={"suite": "libero_object"}).json()
    base_instruction = next(t["instruction"] for t in base if t["id"] == TASK)
    assert ep["instruction"] != base_instruction
    assert ep["metrics"]["perturbation"]["perturb"] == "lan:0"
    assert ep["metrics"]["perturbation"]["instruction"]["after"] == ep["instruction"]
