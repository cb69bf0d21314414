"""Service figures: job-submission latency, and an episode's slowdown with 20 WebSocket clients.

Starts a real server (uvicorn on loopback, SQLite in a temporary data directory, oracle
backend), then:

1. submits `--submissions` one-episode jobs over REST with the runner paused and reports the
   POST /jobs latency (p50, p95, max);
2. runs the same oracle episode `--episodes` times with no WebSocket client and as often with
   `--clients` clients attached before it starts (in another process, each reading everything),
   alternating, and
   reports the episode's own wall time for both and the ratio (with / without).

Run: `MUJOCO_GL=egl .venv/bin/python bench/api.py`.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import socket
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import uvicorn
from websockets.sync.client import connect

from server.app import create_app
from server.settings import Settings

TASK = "put_ketchup_in_basket"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _clients(url: str, n: int, ready: Any, out: Any) -> None:
    """In its own process (like real viewers elsewhere): n readers; reports the fewest messages any got."""
    counts: list[int] = []
    barrier = threading.Barrier(n + 1)
    threads = [threading.Thread(target=_reader, args=(url, counts, barrier), daemon=True) for _ in range(n)]
    for t in threads:
        t.start()
    barrier.wait(60)
    ready.set()
    for t in threads:
        t.join(300)
    out.put(min(counts) if counts else 0)


def _reader(url: str, counts: list[int], ready: threading.Barrier) -> None:
    n = 0
    with connect(url, max_size=None, open_timeout=30) as ws:
        ready.wait()
        try:
            while True:
                msg = json.loads(ws.recv(timeout=120))
                n += 1
                if msg["type"] == "status" and msg["status"] not in ("queued", "running"):
                    break
        except Exception:
            pass
    counts.append(n)


def _episode(http: httpx.Client, app: Any, ws_base: str, clients: int, seed: int) -> tuple[float, int]:
    runner = app.state.service.runner
    runner.max_concurrency = 0
    job = http.post("/jobs", json={"tasks": [TASK], "seeds": [seed], "backend": {"name": "oracle"}}).json()
    eid = job["episode_ids"][0]
    ctx = mp.get_context("spawn")
    ready, out = ctx.Event(), ctx.Queue()
    proc = None
    if clients:
        proc = ctx.Process(target=_clients, args=(f"{ws_base}/ws/episodes/{eid}", clients, ready, out), daemon=True)
        proc.start()
        if not ready.wait(60):
            raise SystemExit("the WebSocket clients did not connect")
    runner.max_concurrency = 1
    runner.wake()
    deadline = time.monotonic() + 300
    while True:
        ep = http.get(f"/episodes/{eid}").json()
        if ep["status"] not in ("queued", "running"):
            break
        if time.monotonic() > deadline:
            raise SystemExit(f"episode {eid} did not finish")
        time.sleep(0.05)
    got = 0
    if proc is not None:
        got = out.get(timeout=120)
        proc.join(30)
    if ep["status"] != "finished":
        raise SystemExit(f"episode ended {ep['status']}: {ep['failure']} {ep['failure_detail']}")
    return float(ep["metrics"]["wall_time_s"]), got


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--submissions", type=int, default=50)
    ap.add_argument("--episodes", type=int, default=3, help="episodes per condition")
    ap.add_argument("--clients", type=int, default=20)
    args = ap.parse_args()

    port = _free_port()
    settings = Settings(port=port, data_dir=Path(tempfile.mkdtemp(prefix="motormind-bench-")), max_concurrency=0)
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning",
                                           ws_per_message_deflate=settings.ws_compression))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.02)
    http = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=60)
    try:
        lat = []
        for i in range(args.submissions):
            t0 = time.perf_counter()
            r = http.post("/jobs", json={"tasks": [TASK], "seeds": [i]})
            lat.append((time.perf_counter() - t0) * 1000)
            assert r.status_code == 201, r.text
            http.post(f"/jobs/{r.json()['id']}/cancel")
        lat.sort()
        print(f"job submission (POST /jobs, SQLite): p50 {statistics.median(lat):.1f} ms, "
              f"p95 {lat[int(0.95 * (len(lat) - 1))]:.1f} ms, max {lat[-1]:.1f} ms over {len(lat)} jobs")

        ws_base = f"ws://127.0.0.1:{port}"
        _episode(http, app, ws_base, 0, 0)  # warm-up (imports, caches)
        alone, watched, received = [], [], []
        for _ in range(args.episodes):
            alone.append(_episode(http, app, ws_base, 0, 0)[0])
            wall, n = _episode(http, app, ws_base, args.clients, 0)
            watched.append(wall)
            received.append(n)
        a, w = statistics.mean(alone), statistics.mean(watched)
        print(f"episode wall time, no WebSocket client: {a:.2f} s (runs {', '.join(f'{x:.2f}' for x in alone)})")
        print(f"episode wall time, {args.clients} WebSocket clients: {w:.2f} s "
              f"(runs {', '.join(f'{x:.2f}' for x in watched)}; each client got >= {min(received)} messages)")
        print(f"slowdown with {args.clients} clients vs none: {w / a:.3f}x")
    finally:
        http.close()
        server.should_exit = True
        thread.join(30)


if __name__ == "__main__":
    main()
