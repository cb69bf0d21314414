"""Operator takeover in headless Chromium, through the service: pause the harness from the dashboard,
jog the arm up 20 mm by button and 20 mm by key (each an action through the episode's controller,
recorded with its measured outcome), have a jog beyond the workspace refused with the safety
envelope's reason on screen, hand back, and see the episode continue to its end, counted as
assisted. One oracle episode. Screenshots go to artifacts/dashboard/."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import pytest

from harness.events import ActionEndPayload, Event, ScenePosesPayload, TakeoverPayload, parse_event
from server.evaluation.records import counted, make_record
from server.evaluation.spec import EpisodeJob
from tests.e2e.dashlive import dashboard_server
from tests.e2e.test_dashboard import attr, field, open_dashboard, shot, wait_until
from tests.server.live import Live

os.environ.setdefault("MUJOCO_GL", "egl")
OPERATOR = "op-secret-token"
TASK = "put_ketchup_in_basket"
ENVELOPE_Z_MM = (5.0, 550.0)  # harness.safety.SafetyEnvelope's default z range


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    with dashboard_server(tmp_path_factory.mktemp("takeover"), operator_token=OPERATOR) as srv:
        yield srv


@pytest.fixture
def page(browser: Any, live: Live) -> Iterator[Any]:
    context = browser.new_context(viewport={"width": 1500, "height": 1100})
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda err: errors.append(str(err)))
    try:
        yield pg
    finally:
        shot(pg, "takeover-last")
        context.close()
    assert not errors, errors


def events(live: Live, episode: str) -> list[Event]:
    out: list[Event] = []
    since = 0
    while True:
        page = live.http.get(f"/episodes/{episode}/events", params={"since": since, "limit": 5000}).json()
        out += [parse_event(r) for r in page["events"]]
        if not page["more"]:
            return out
        since = page["next_since"]


def jog_ends(evs: list[Event]) -> list[ActionEndPayload]:
    """The operator's jogs: action_end events of cycle 0."""
    return [e.payload for e in evs if isinstance(e.payload, ActionEndPayload) and e.payload.cycle == 0]


def takeovers(evs: list[Event], phase: str) -> list[tuple[int, TakeoverPayload]]:
    return [(e.seq, e.payload) for e in evs if isinstance(e.payload, TakeoverPayload) and e.payload.phase == phase]


def test_take_over_jog_by_button_and_key_refuse_outside_the_envelope_and_hand_back(page: Any, live: Live) -> None:
    job = live.submit({"tasks": [TASK], "seeds": [0], "backend": {"name": "oracle", "oracle_latency_ms": 1000}})
    episode = job["episode_ids"][0]
    open_dashboard(page, live, OPERATOR)
    wait_until("the dashboard following the episode", lambda: attr(page, "[data-mm=status]", "data-episode") == episode)
    wait_until("the plan", lambda: int(attr(page, "[data-mm=plan]", "data-subgoals") or 0) > 0)

    page.get_by_role("button", name="Take over", exact=True).click()
    wait_until("the harness to pause", lambda: takeovers(events(live, episode), "start"))
    shot(page, "takeover-1-paused")

    page.get_by_role("button", name="up", exact=True).click()  # Move: up, by the default 20 mm step
    wait_until("the button's jog to run", lambda: len(jog_ends(events(live, episode))) == 1)
    page.locator("[data-mm=status]").click()  # the focus off any input: viser's hotkeys skip text fields
    page.keyboard.press("u")  # the same jog by key
    wait_until("the key's jog to run", lambda: len(jog_ends(events(live, episode))) == 2)
    for jog in jog_ends(events(live, episode)):
        assert jog.action == "move up 20 mm" and jog.status == "completed", jog
        assert jog.moved_mm[2] == pytest.approx(20.0, abs=2.0), jog

    poses = [e.payload for e in events(live, episode) if isinstance(e.payload, ScenePosesPayload)
             and "tcp" in e.payload.bodies]
    z = poses[-1].bodies["tcp"].pos_mm[2]
    outward = "up" if z + 300 > ENVELOPE_Z_MM[1] else "down"  # 300 mm either way leaves the box from here
    step = field(page, "Jog step (mm)")
    step.fill("300")
    step.press("Enter")
    page.get_by_role("button", name=outward, exact=True).click()
    wait_until("the refusal on screen", lambda: "leaves the workspace" in page.locator("[data-mm=notice]").inner_text())
    assert "Jog refused" in page.locator("[data-mm=notice]").inner_text()
    refused = wait_until("the refusal recorded", lambda: [p for _, p in takeovers(events(live, episode), "jog")
                                                          if p.accepted is False])
    assert "leaves the workspace" in refused[0].message
    assert len(jog_ends(events(live, episode))) == 2, "a refused jog never moves the arm"
    shot(page, "takeover-2-refused")

    page.get_by_role("button", name="Hand back", exact=True).click()
    end_seq, end = wait_until("the hand-back", lambda: takeovers(events(live, episode), "end"))[0]
    assert end.jogs == 2 and end.moved_mm is not None and end.moved_mm[2] == pytest.approx(40.0, abs=4.0), end
    # the same channel over REST: a jog after the hand-back is refused, an invalid action never reaches it
    up = {"type": "move", "direction": "up", "distance_mm": 20}
    r = live.http.post(f"/episodes/{episode}/jog", json={"action": up})
    assert r.status_code == 202 and not r.json()["delivered"] and "take over first" in r.json()["error"], r.text
    assert live.http.post(f"/episodes/{episode}/jog", json={"action": {**up, "direction": "sideways"}}).status_code == 422
    row = live.wait_episode(episode, lambda e: e["status"] not in ("queued", "running"), timeout=240)
    assert row["status"] == "finished", row
    evs = events(live, episode)
    harness_after = [e for e in evs if isinstance(e.payload, ActionEndPayload) and e.seq > end_seq and e.payload.cycle > 0]
    assert harness_after, "the harness moved the arm again after the hand-back"
    record = make_record(EpisodeJob("full", "base", TASK, "pick_place", 0),
                         {"success": row["success"], "status": row["status"], "episode_id": episode}, evs)
    assert "takeover" in record["assisted"] and not counted(record, include_assisted=False)
    shot(page, "takeover-3-handed-back")
