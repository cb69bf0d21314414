"""The dashboard in headless Chromium, through the service: tokens, launch, live frames and plan,
a prompt change that replans, Stop, and replay of the finished episode. Screenshots go to
artifacts/dashboard/."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.e2e.dashlive import dashboard_server
from tests.server.live import Live

os.environ.setdefault("MUJOCO_GL", "egl")
OPERATOR, VIEWER = "op-secret-token", "viewer-secret-token"
SHOTS = Path(__file__).resolve().parents[2] / "artifacts" / "dashboard"
ORACLE_LATENCY_MS = 2000  # a slow model keeps the episode running through the prompt change and Stop


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    with dashboard_server(tmp_path_factory.mktemp("dash"), operator_token=OPERATOR, viewer_token=VIEWER) as srv:
        yield srv


@pytest.fixture
def page(browser: Any, live: Live, request: pytest.FixtureRequest) -> Iterator[Any]:
    context = browser.new_context(viewport={"width": 1500, "height": 1000})
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda err: errors.append(str(err)))
    try:
        yield pg
    finally:
        SHOTS.mkdir(parents=True, exist_ok=True)
        pg.screenshot(path=str(SHOTS / f"{request.node.name}-last.png"))
        context.close()
    assert not errors, errors


def shot(pg: Any, name: str) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    pg.screenshot(path=str(SHOTS / f"{name}.png"))


def wait_until(what: str, fn: Callable[[], Any], timeout: float = 90.0) -> Any:
    """Poll `fn` until it is truthy. The generous default is for slow, loaded test machines: a
    wait returns as soon as its condition holds, so it costs nothing when things are quick."""
    deadline = time.monotonic() + timeout
    while True:
        value = fn()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def attr(pg: Any, selector: str, name: str) -> str | None:
    loc = pg.locator(selector)
    return loc.first.get_attribute(name) if loc.count() else None


def field(pg: Any, label: str) -> Any:
    """The input of a viser GUI row by its label (viser's text rows do not link label and input)."""
    return pg.locator("label", has_text=label).first.locator("xpath=../../..").locator("input, textarea").first


def open_dashboard(pg: Any, live: Live, token: str) -> None:
    pg.goto(f"{live.base}/dashboard/?token={token}")
    assert "token" not in pg.url  # the token went into a cookie, not the address bar
    pg.wait_for_selector("[data-mm=status]", timeout=30_000)


def test_operator_launches_sees_frames_and_plan_changes_prompt_and_stops(page: Any, live: Live) -> None:
    open_dashboard(page, live, OPERATOR)
    page.get_by_role("tab", name="Launch").click()
    field(page, "Oracle latency (ms)").fill(str(ORACLE_LATENCY_MS))
    field(page, "Oracle latency (ms)").press("Enter")
    page.get_by_role("button", name="Launch", exact=True).click()
    episode = wait_until("the launched episode", lambda: (attr(page, "[data-mm=status]", "data-episode") or None))
    wait_until("the plan", lambda: int(attr(page, "[data-mm=plan]", "data-subgoals") or 0) > 0)
    seqs = {attr(page, "img[data-mm-camera=front]", "data-key") or ""}
    # The prompt goes in as soon as the plan is up: on a slow machine, waiting for frames and
    # screenshots first can outlast the whole episode, and a prompt to an ended episode is refused.
    page.get_by_role("tab", name="Live").click()
    field(page, "New prompt").fill("put the bbq sauce in the basket")
    page.get_by_role("button", name="Send prompt").click()
    wait_until("the replan", lambda: int(attr(page, "[data-mm=plan]", "data-replans") or 0) >= 1)
    assert "bbq sauce" in page.locator("[data-mm=status]").inner_text()

    def front_image_changed() -> bool:
        seqs.add(attr(page, "img[data-mm-camera=front]", "data-key") or "")
        return len(seqs - {""}) >= 2

    wait_until("the front camera image to change", front_image_changed)
    assert attr(page, "[data-mm=status]", "data-status") == "running"
    assert page.locator("img[data-mm-camera]").count() >= 2
    shot(page, "1-live-replanned-with-frames")

    page.get_by_role("button", name="Stop", exact=True).click()
    wait_until("the episode to end as stopped", lambda: attr(page, "[data-mm=status]", "data-status") == "stopped")
    shot(page, "3-stopped")
    assert live.episode(episode)["status"] == "stopped"


def test_replay_of_a_finished_episode_follows_the_timeline(page: Any, live: Live) -> None:
    job = live.submit({"tasks": ["put_ketchup_in_basket"], "seeds": [1], "backend": {"name": "oracle"}})
    episode = job["episode_ids"][0]
    live.wait_episode(episode, lambda e: e["status"] == "finished", timeout=90)
    open_dashboard(page, live, OPERATOR)
    page.get_by_role("tab", name="Replay").click()
    picker = field(page, "Stored episode")
    wait_until("the episode in the replay list", lambda: (picker.click(), page.get_by_role("option", name=episode).count())[1]
               if True else None)
    page.get_by_role("option", name=episode).first.click()
    page.get_by_role("button", name="Open replay").click()
    wait_until("replay mode", lambda: attr(page, "[data-mm=status]", "data-mode") == "replay")
    assert attr(page, "[data-mm=status]", "data-episode") == episode
    wait_until("the replay to play to the end", lambda: attr(page, "[data-mm=replay]", "data-playing") == "0"
               and float(attr(page, "[data-mm=replay]", "data-t") or 0) > 0)
    assert attr(page, "[data-mm=status]", "data-status") == "finished"
    assert int(attr(page, "[data-mm=plan]", "data-subgoals") or 0) == 2
    assert page.locator("img[data-mm-camera]").count() >= 1
    shot(page, "4-replay-end")
    # scrub back to the start: the role outputs follow the timeline
    page.get_by_role("button", name="Play / pause").click()  # replays from the start
    wait_until("the cursor back near the start", lambda: float(attr(page, "[data-mm=replay]", "data-t") or 99) < 1.0)
    shot(page, "5-replay-restarted")


def test_a_viewer_sees_everything_but_cannot_launch_or_prompt(page: Any, live: Live) -> None:
    open_dashboard(page, live, VIEWER)
    assert page.get_by_role("button", name="Stop", exact=True).count() == 1
    assert page.get_by_role("button", name="Send prompt").count() == 0
    page.get_by_role("tab", name="Launch").click()
    assert page.get_by_text("Launching needs the operator token").count() == 1
    assert page.get_by_role("button", name="Launch", exact=True).count() == 0
    shot(page, "6-viewer")
