"""Real-time factor of a conveyor episode on the realtime clock, with a dashboard client watching,
and where the stepping thread's time goes.

Starts the service with the dashboard (uvicorn on loopback, SQLite in a temporary directory),
opens `/dashboard/` in headless Chromium (Debian's `/usr/bin/chromium`, driven by Playwright) so
that one client receives the streamed frames, launches a Dynamic Manipulation episode over REST
(the oracle backend with a simulated model latency, the three observed cameras: front, side,
wrist) and reads its summary when it ends:

- real-time factor = sim time / wall time over the episode (sim time: the 50 ms control periods
  it ran). The realtime clock paces physics to
  wall time, so it cannot exceed 1.0; below 1.0 the simulation fell behind, and
  `max_backlog_s` says by how much at worst (the clock then runs the missed steps, never drops
  them).
- the margin: the stepping thread's busy time (physics + control hooks + camera renders, from the
  summary's `sim_profile`) per second of sim time; its inverse is how many times faster than real
  time the thread could run. The goal is a real-time factor of at least 1.0 with a margin: busy
  well under 1 s per sim second.

Everything runs on this machine's cores beside the browser, so the figures are the machine's;
compare them between runs here, not across machines.

Run: `MUJOCO_GL=egl .venv/bin/python bench/realtime.py [--task conveyor_red_mug_basket]
[--latency-ms 300] [--seed 0]`.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from stream import watched_service  # noqa: E402  (bench/stream.py: the service and a dashboard client)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="conveyor_red_mug_basket", help="a conveyor task (default %(default)s)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--latency-ms", type=float, default=300.0, help="the oracle's simulated model latency")
    parser.add_argument("--timeout", type=float, default=600.0, help="give up after this many seconds")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    t0 = time.monotonic()
    with watched_service() as (http, page):
        job = http.post("/jobs", json={"tasks": [args.task], "seeds": [args.seed], "clock": "realtime", "backend": {
            "name": "oracle", "oracle_latency_ms": args.latency_ms}}).json()
        episode_id = job["episode_ids"][0]
        print(f"episode {episode_id}: {args.task} seed {args.seed}, realtime clock, oracle latency "
              f"{args.latency_ms:.0f} ms, one dashboard client", file=sys.stderr, flush=True)
        episode: dict[str, Any] = {}
        while time.monotonic() - t0 < args.timeout:
            episode = http.get(f"/episodes/{episode_id}").json()
            if episode["status"] not in ("queued", "running"):
                break
            time.sleep(1.0)
            print(f"  {time.monotonic() - t0:5.0f} s: {episode['status']}", file=sys.stderr, flush=True)
        seen: list[dict[str, Any]] = page.evaluate("window.__mm")
    m = episode.get("metrics", {})
    if "sim_profile" not in m:
        raise SystemExit(f"the episode ended without a summary ({episode.get('status')}: {episode.get('failure_detail')})")
    prof, wall_s = m["sim_profile"], float(m["wall_time_s"])
    sim_s = prof["physics_n"] * 0.05  # the control periods the episode ran (the summary's sim_time_s adds the settling)
    busy = prof["physics_s"] + prof["hooks_s"] + prof["render_s"]
    print(f"{args.task} seed {args.seed}: success {episode['success']}, {len(seen)} frames reached the browser")
    print(f"sim time {sim_s:.1f} s, episode wall time {wall_s:.1f} s: real-time factor {sim_s / wall_s:.2f} "
          f"(the clock paces it to at most 1.0); lag at the end {m['clock_lag_s']} s, largest backlog "
          f"{m['max_backlog_s']} s")
    print(f"stepping thread, per second of sim time: physics {prof['physics_s'] / sim_s * 1000:.0f} ms "
          f"({prof['physics_n']} control periods), control hooks {prof['hooks_s'] / sim_s * 1000:.0f} ms, camera renders "
          f"{prof['render_s'] / sim_s * 1000:.0f} ms ({prof['render_n']} observations of every camera, "
          f"{prof['render_s'] / max(1, prof['render_n']) * 1000:.0f} ms each)")
    print(f"busy {busy / sim_s * 1000:.0f} ms per sim second: it could run {sim_s / busy:.1f}x faster than real time "
          f"(the margin over 1.0)")


if __name__ == "__main__":
    main()
