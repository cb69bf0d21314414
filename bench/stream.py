"""Dashboard streaming figures: frames per second and render-to-browser latency per camera.

Starts the service with the dashboard (uvicorn on loopback, SQLite in a temporary directory),
opens `/dashboard/` in headless Chromium (Debian's `/usr/bin/chromium`, driven by Playwright),
launches an oracle episode over REST and, in the page, records every camera image as it lands in
the DOM (a MutationObserver on the camera panels' `<img data-mm-camera data-seq data-tw>`).
Latency = the browser's clock when the image appears minus the worker's clock when it encoded
the rendered frame (same machine, same wall clock). Also printed: the frames the episode produced
per camera, so the browser's rate reads against the source rate. Images are 320x240 JPEG.

Run: `MUJOCO_GL=egl .venv/bin/python bench/stream.py [--seconds 20] [--latency-ms 100]`.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import uvicorn

from harness.events import FramePayload, parse_event, payloads
from server.app import create_app
from server.settings import Settings

TASK = "put_ketchup_in_basket"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]
OBSERVER = """() => {
  window.__mm = [];
  const seen = new Set();
  const grab = () => {
    for (const img of document.querySelectorAll('img[data-mm-camera]')) {
      const key = img.dataset.mmCamera + ':' + img.dataset.seq;
      if (seen.has(key)) continue;
      seen.add(key);
      const row = {camera: img.dataset.mmCamera, seq: +img.dataset.seq, tw: +img.dataset.tw,
                   at: Date.now() / 1000, w: img.naturalWidth, h: img.naturalHeight};
      img.addEventListener('load', () => { row.w = img.naturalWidth; row.h = img.naturalHeight; });
      window.__mm.push(row);
    }
  };
  new MutationObserver(grab).observe(document.body, {subtree: true, childList: true, attributes: true});
}"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * (len(xs) - 1) + 0.5))]


@contextmanager
def watched_service() -> Iterator[tuple[httpx.Client, Any]]:
    """The service with its dashboard on loopback (SQLite in a temporary directory) and the
    dashboard open in headless Chromium, recording the camera images as they land (`OBSERVER`):
    yields an authorised HTTP client and the page; stops both afterwards."""
    from playwright.sync_api import sync_playwright

    port = _free_port()
    settings = Settings(host="127.0.0.1", port=port, data_dir=Path(tempfile.mkdtemp()), dashboard=True,
                        dashboard_port=0, operator_token="bench-token")
    server = uvicorn.Server(uvicorn.Config(create_app(settings), host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.05)
    base = f"http://127.0.0.1:{port}"
    http = httpx.Client(base_url=base, headers={"Authorization": "Bearer bench-token"}, timeout=30)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(f"{base}/dashboard/?token=bench-token")
            page.wait_for_selector("[data-mm=status]", timeout=60_000)
            page.evaluate(OBSERVER)
            try:
                yield http, page
            finally:
                browser.close()
    finally:
        http.close()
        server.should_exit = True
        thread.join(30)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="how long to watch (the episode may end first)")
    parser.add_argument("--latency-ms", type=float, default=100.0, help="the oracle's simulated model latency")
    parser.add_argument("--clock", default="realtime", choices=("paused", "realtime"))
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    with watched_service() as (http, page):
        job = http.post("/jobs", json={"tasks": [TASK], "seeds": [0], "clock": args.clock, "backend": {
            "name": "oracle", "oracle_latency_ms": args.latency_ms}}).json()
        episode = job["episode_ids"][0]
        deadline = time.monotonic() + args.seconds
        while time.monotonic() < deadline:
            if http.get(f"/episodes/{episode}").json()["status"] not in ("queued", "running"):
                break
            time.sleep(0.25)
        time.sleep(1.0)
        seen: list[dict[str, Any]] = page.evaluate("window.__mm")
        events = [parse_event(e) for e in http.get(f"/episodes/{episode}/events", params={"limit": 5000}).json()["events"]]
    produced: dict[str, int] = {}
    for frame in payloads(events, FramePayload):
        produced[frame.camera] = produced.get(frame.camera, 0) + 1
    span = (events[-1].t_wall - events[0].t_wall) if events else 0.0
    print(f"episode {episode}: {len(events)} events over {span:.1f} s ({args.clock} clock, oracle latency "
          f"{args.latency_ms:.0f} ms)")
    print(f"{'camera':8} {'size':>8} {'produced/s':>11} {'browser fps':>12} {'latency p50 ms':>15} {'p95 ms':>8} "
          f"{'max ms':>8} {'shown':>6}")
    for camera in sorted({s["camera"] for s in seen} | set(produced)):
        rows = [s for s in seen if s["camera"] == camera and s["tw"] > 0]
        lat = [(s["at"] - s["tw"]) * 1000 for s in rows]
        t = [s["at"] for s in rows]
        fps = (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else 0.0
        size = f"{rows[0]['w']}x{rows[0]['h']}" if rows else "-"
        src = produced.get(camera, 0) / span if span else 0.0
        if lat:
            print(f"{camera:8} {size:>8} {src:11.2f} {fps:12.2f} {statistics.median(lat):15.1f} "
                  f"{_pct(lat, 0.95):8.1f} {max(lat):8.1f} {len(rows):6d}")
        else:
            print(f"{camera:8} {size:>8} {src:11.2f} {'-':>12} {'-':>15} {'-':>8} {'-':>8} {0:6d}")


if __name__ == "__main__":
    main()
