"""Dashboard streaming figures: what a viewer gets, what it costs, and where the time goes.

Starts the service with the dashboard (uvicorn on loopback, SQLite in a temporary directory),
opens `/dashboard/` in headless Chromium (Debian's `/usr/bin/chromium`, driven by Playwright)
and runs four oracle episodes of one task and seed, each to its end:

1. realtime clock, watched: in the page, every camera image is recorded as it lands in the DOM
   (a MutationObserver on the panels' `<img data-mm-camera data-src data-key data-tw data-tr
   data-td>`), and the 3D mirror's transforms are sampled at every animation frame through
   three.js's devtools hook (the scene viser draws), so the pose rate is what the page shows;
2. realtime clock, nobody watching (the page on about:blank): the simulation's real-time factor
   without a viewer, to compare;
3. and 4. paused clock, unwatched then watched: what watching costs a batch episode's wall time
   (unwatched, the stream must render nothing).

Printed: per camera the frames the stream produced and the browser showed per second (over the
time the stream was watched) and their latency, p50/p95, from the state they show (`age`) and
from their render's start (`render->browser`); the mirror's pose rate in the page; the
real-time factor (1 - the clock's lag at the end / wall time) and the largest backlog, with and
without the viewer; the paused episode's wall time with and without; and per stage (waiting
for the stream's thread, render, JPEG, the worker's pipe, the service's bus, the view's redraw,
and viser + proxy + browser) the latency p50/p95 and, where it is work, its cost in ms per
second. Last, what bounds the frame rate: the stream's budget (`sim.live_stream`), the scene
standing still, the simulation running behind, or the stages after the render.

The machine's load is not controlled here: run it on a quiet machine, and say how loaded it was.
Run: `MUJOCO_GL=egl .venv/bin/python bench/stream.py [--task T] [--latency-ms 100] [--seconds 60]`.
"""

from __future__ import annotations

import argparse
import os
import socket
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import uvicorn

TASK = "put_ketchup_in_basket"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]
THREE_HOOK = """
window.__mmScenes = [];
window.__THREE_DEVTOOLS__ = new EventTarget();
window.__THREE_DEVTOOLS__.addEventListener('observe', (e) => { if (e.detail && e.detail.isScene) window.__mmScenes.push(e.detail); });
"""
OBSERVER = """() => {
  window.__mm = []; window.__mmPoses = []; window.__mmFrames = 0;
  const seen = new Set();
  const grab = () => {
    for (const img of document.querySelectorAll('img[data-mm-camera]')) {
      const key = img.dataset.mmCamera + ':' + img.dataset.key;
      if (seen.has(key)) continue;
      seen.add(key);
      window.__mm.push({camera: img.dataset.mmCamera, src: img.dataset.src, key: img.dataset.key,
                        tw: +img.dataset.tw, tr: +img.dataset.tr, td: +img.dataset.td, at: Date.now() / 1000});
    }
  };
  new MutationObserver(grab).observe(document.body, {subtree: true, childList: true, attributes: true});
  let last = null;
  const sample = () => {
    let sig = 0;
    for (const scene of window.__mmScenes) scene.traverse((o) => {
      sig += o.position.x * 1.31 + o.position.y * 2.71 + o.position.z * 3.14 + o.quaternion.x * 5.3 + o.quaternion.y * 7.1 + o.quaternion.z * 11.7;
    });
    if (last !== null && sig !== last) window.__mmPoses.push(Date.now() / 1000);
    last = sig;
    window.__mmFrames += 1;
    requestAnimationFrame(sample);
  };
  requestAnimationFrame(sample);
}"""
POSE_GAP_S = 0.5  # pose changes further apart than this are pauses of the scene, not its rate
VISER_SAMPLE_HTML_KB = 13


def cpu_seconds() -> dict[str, float]:
    """CPU seconds used so far by this process (the service: API, bus, dashboard, viser, proxy,
    and this script), by its worker processes (the episode: simulation, stream, oracle) and by
    Chromium, read from /proc."""
    me, tick = os.getpid(), os.sysconf("SC_CLK_TCK")
    procs: dict[int, tuple[str, int, float]] = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        procs[int(pid)] = (stat[stat.index("(") + 1:stat.rindex(")")], int(fields[1]),
                           (int(fields[11]) + int(fields[12])) / tick)
    with open(f"/proc/{me}/stat") as f:
        own = f.read()
    reaped = sum(int(v) for v in own[own.rindex(")") + 2:].split()[13:15]) / tick  # ended workers (cutime, cstime)
    out = {"service": procs.get(me, ("", 0, 0.0))[2], "worker": reaped, "page": 0.0, "browser GL": 0.0,
           "browser other": 0.0}
    for pid, (name, _, cpu) in procs.items():
        up = pid
        while up in procs and up not in (me, 1):
            up = procs[up][1]
        if up != me or pid == me:
            continue
        if name.startswith("node"):  # Playwright's driver
            out["browser other"] += cpu
            continue
        if "chrom" not in name and "headless" not in name:
            out["worker"] += cpu
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmdline = f.read()
        except OSError:
            cmdline = b""
        kind = "page" if b"--type=renderer" in cmdline else "browser GL" if b"--type=gpu-process" in cmdline else \
            "browser other"
        out[kind] += cpu
    return out


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * (len(xs) - 1) + 0.5))] if xs else float("nan")


@dataclass
class Service:
    http: httpx.Client
    page: Any
    app: Any
    base: str

    def run(self, task: str, clock: str, latency_ms: float, timeout_s: float) -> dict[str, Any]:
        """One episode to its end (stopped at `timeout_s`); returns its stored summary, with the
        wall seconds it ran (`run_s`)."""
        job = self.http.post("/jobs", json={"tasks": [task], "seeds": [0], "clock": clock, "backend": {
            "name": "oracle", "oracle_latency_ms": latency_ms}}).json()
        episode = job["episode_ids"][0]
        t0 = time.monotonic()
        while self.http.get(f"/episodes/{episode}").json()["status"] in ("queued", "running"):
            if time.monotonic() - t0 > timeout_s:
                self.http.post(f"/episodes/{episode}/stop")
            time.sleep(0.2)
        runner = self.app.state.service.runner
        while runner.running_workers():  # until the worker process is reaped (its CPU time is then ours)
            time.sleep(0.05)
        row = self.app.state.service.store.get_episode(episode)
        return {**(row.summary or {}), "episode": episode, "status": row.status, "run_s": time.monotonic() - t0}


@contextmanager
def watched_service(viewport: tuple[int, int] = (1280, 800)) -> Iterator[Service]:
    """The service with its dashboard on loopback and the dashboard open in headless Chromium."""
    from playwright.sync_api import sync_playwright

    from server.app import create_app
    from server.settings import Settings

    port = _free_port()
    settings = Settings(host="127.0.0.1", port=port, data_dir=Path(tempfile.mkdtemp()), dashboard=True,
                        dashboard_port=0, operator_token="bench-token")
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.05)
    base = f"http://127.0.0.1:{port}"
    http = httpx.Client(base_url=base, headers={"Authorization": "Bearer bench-token"}, timeout=30)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
            page.add_init_script(THREE_HOOK)
            try:
                yield Service(http, page, app, base)
            finally:
                browser.close()
    finally:
        http.close()
        server.should_exit = True
        thread.join(30)


def open_dashboard(svc: Service) -> None:
    svc.page.goto(f"{svc.base}/dashboard/?token=bench-token")
    svc.page.wait_for_selector("[data-mm=status]", timeout=60_000)
    svc.page.evaluate(OBSERVER)


@dataclass
class Watched:
    summary: dict[str, Any]
    rows: list[dict[str, Any]]
    poses: list[float]
    stats: dict[str, Any]
    proxy: dict[str, float]
    cpu: dict[str, float] = field(default_factory=dict)  # CPU seconds per second of the run, per process group
    page_fps: float = 0.0  # the page's animation frames per second during the run


def watch(svc: Service, task: str, clock: str, latency_ms: float, timeout_s: float) -> Watched:
    from server.dashboard import proxy

    open_dashboard(svc)
    dash = svc.app.state.dashboard
    proxy0, cpu0, frames0 = proxy.STATS.snapshot(), cpu_seconds(), svc.page.evaluate("window.__mmFrames")
    summary = svc.run(task, clock, latency_ms, timeout_s)
    cpu1, frames1 = cpu_seconds(), svc.page.evaluate("window.__mmFrames")
    time.sleep(1.0)
    rows: list[dict[str, Any]] = svc.page.evaluate("window.__mm")
    poses: list[float] = svc.page.evaluate("window.__mmPoses")
    after = proxy.STATS.snapshot()
    stats = dash.stream_stats.snapshot()
    svc.page.goto("about:blank")  # nobody watches the next runs
    time.sleep(1.0)
    run_s = summary["run_s"]
    return Watched(summary, rows, poses, stats, {k: after[k] - proxy0[k] for k in after},
                   {k: (cpu1[k] - cpu0[k]) / run_s for k in cpu1}, (frames1 - frames0) / run_s)


def run_unwatched(svc: Service, task: str, clock: str, latency_ms: float, timeout_s: float) -> dict[str, Any]:
    cpu0 = cpu_seconds()
    summary = svc.run(task, clock, latency_ms, timeout_s)
    cpu1 = cpu_seconds()
    return {**summary, "cpu": {k: (cpu1[k] - cpu0[k]) / summary["run_s"] for k in cpu1}}


def viser_cost_ms() -> float:
    """What viser's serialisation costs per camera update: a GuiUpdateMessage carrying a panel's
    HTML of a typical stream frame's size, packed as viser packs it (msgpack)."""
    import msgspec
    from viser._messages import GuiUpdateMessage

    msg = GuiUpdateMessage(uuid="x" * 16, updates={"content": "<img src='data:image/jpeg;base64," +
                                                   "A" * VISER_SAMPLE_HTML_KB * 1024 + "'/>"})
    t0, n = time.perf_counter(), 200
    for _ in range(n):
        msgspec.msgpack.encode(msg.as_serializable_dict())
    return (time.perf_counter() - t0) / n * 1000


def moving_rate(times: list[float]) -> float:
    """Events per second while the scene moves: over the gaps between consecutive `times` shorter
    than POSE_GAP_S (the stream sends nothing while the scene stands still; those pauses are left out)."""
    times = sorted(times)
    gaps = [b - a for a, b in zip(times, times[1:], strict=False) if 0 < b - a < POSE_GAP_S]
    return len(gaps) / sum(gaps) if gaps else 0.0


def _row(*cells: Any) -> str:
    return " ".join(f"{c:>{w}.1f}" if isinstance(c, float) else f"{c!s:>{w}}" for c, w in zip(cells, WIDTHS, strict=False))


WIDTHS = (8, 8, 9, 9, 9, 9, 8, 6, 8, 6, 6)


def report_cameras(seen: Watched, watched_s: float) -> None:
    from sim.live_stream import StreamSettings

    live = seen.summary.get("live_stream") or {}
    settings = StreamSettings()
    print("\nper camera: frames per second over the watched time (all) and while the scene moves (moving);")
    print("latency in ms from the state a frame shows (age) and from its render's start (render->browser)")
    print(_row("camera", "size", "produced", "produced", "shown", "shown", "age", "", "r->b", "", "shown"))
    print(_row("", "", "all", "moving", "all", "moving", "p50", "p95", "p50", "p95", "total"))
    rows = [r for r in seen.rows if r["src"] == "live" and r["tw"] > 0]
    for camera in sorted(set(live.get("per_camera", {})) | {r["camera"] for r in rows}):
        mine = [r for r in rows if r["camera"] == camera]
        age = [(r["at"] - r["tw"]) * 1000 for r in mine]
        r2b = [(r["at"] - r["tr"]) * 1000 for r in mine]
        produced = live.get("per_camera", {}).get(camera, 0)
        print(_row(camera, f"{settings.width}x{settings.height}", produced / watched_s,
                   moving_rate(seen.stats["received_t_state"].get(camera, [])), len(mine) / watched_s,
                   moving_rate([r["tw"] for r in mine]), _pct(age, 0.5), _pct(age, 0.95), _pct(r2b, 0.5),
                   _pct(r2b, 0.95), len(mine)))
    print(f"(the page also showed {len([r for r in seen.rows if r['src'] == 'event'])} images of frame events, the "
          "model's own, where they were newer)")


def report_mirror(seen: Watched, watched_s: float) -> None:
    live = seen.summary.get("live_stream") or {}
    print(f"\n3D mirror in the page: {len(seen.poses)} pose changes, {moving_rate(seen.poses):.1f} Hz while the "
          f"scene moves; the page drew {seen.page_fps:.0f} animation frames/s. The stream sent "
          f"{live.get('poses', 0) / watched_s:.1f} pose sets/s over the watched time (only when something moved), "
          f"the dashboard applied {seen.stats['poses_drawn']}")


def report_clocks(seen: Watched, unwatched: dict[str, Any], paused: tuple[dict[str, Any], Watched | None]) -> None:
    print("\nclock      viewer   wall s   real-time factor   max backlog s   stream images   CPU cores busy")
    cold, warm = paused
    runs = [("realtime", "yes", seen.summary, seen.cpu)]
    if unwatched:
        runs.append(("realtime", "no", unwatched, unwatched["cpu"]))
    if warm is not None:
        runs += [("paused", "no", cold, cold["cpu"]), ("paused", "yes", warm.summary, warm.cpu)]
    for clock, viewer, run, cpu in runs:
        wall, lag = float(run.get("wall_time_s") or 0), float(run.get("clock_lag_s") or 0)
        rtf = f"{1 - lag / wall:.3f}" if clock == "realtime" and wall else "-"
        backlog = f"{run.get('max_backlog_s') or 0:.3f}" if clock == "realtime" else "-"
        print(f"{clock:10} {viewer:6} {wall:8.1f} {rtf:>18} {backlog:>15} "
              f"{(run.get('live_stream') or {}).get('images', 0):15d}   "
              + " ".join(f"{k} {v:.2f}" for k, v in cpu.items()))
    if warm is not None and cold.get("wall_time_s"):
        own = warm.summary.get("live_stream") or {}
        stream_s = float(own.get("render_s") or 0) + float(own.get("encode_s") or 0)
        print(f"watching costs the paused episode {(warm.summary['wall_time_s'] / cold['wall_time_s'] - 1) * 100:+.0f}% "
              f"of its wall time (same task and seed), of which the stream's renders and JPEGs are {stream_s:.2f} s "
              f"({stream_s / cold['wall_time_s'] * 100:.0f}%), the rest the viewer itself (its page, its WebGL); "
              f"unwatched, the stream rendered {(cold.get('live_stream') or {}).get('images', 0)} images")


def report_stages(seen: Watched, watched_s: float) -> None:
    from sim.live_stream import StreamSettings

    live = seen.summary.get("live_stream") or {}
    stages = seen.stats["stages"]
    cost = {"render": float(live.get("render_s") or 0) / watched_s * 1000,
            "encode": float(live.get("encode_s") or 0) / watched_s * 1000}
    print(f"\n{'stage (per frame)':30} {'p50 ms':>7} {'p95 ms':>7} {'cost ms/s':>10}")
    for key, label in STAGE_LABELS.items():
        xs = [v * 1000 for v in stages.get(key, [])]
        print(f"{label:30} {_pct(xs, 0.5):7.1f} {_pct(xs, 0.95):7.1f} "
              + (f"{cost[key]:10.1f}" if key in cost else f"{'':>10}"))
    xs = [(r["at"] - r["td"]) * 1000 for r in seen.rows if r["src"] == "live" and r["td"] > 0]
    print(f"{'viser + proxy + browser':30} {_pct(xs, 0.5):7.1f} {_pct(xs, 0.95):7.1f}")
    run_s = max(1.0, float(seen.summary["run_s"]))
    print(f"  viser's serialisation: {viser_cost_ms():.3f} ms per camera update (msgpack of a {VISER_SAMPLE_HTML_KB} KB "
          f"panel); the proxy: {seen.proxy['messages'] / run_s:.1f} messages/s, {seen.proxy['bytes'] / run_s / 1e3:.0f} "
          f"kB/s, {seen.proxy['send_s'] * 1000 / run_s:.1f} ms/s in sends; the browser: "
          + " / ".join(f"{k} {v:.2f}" for k, v in seen.cpu.items() if k in ("page", "browser GL")) + " cores")
    settings = StreamSettings()
    sets = max(1, int(live.get("frame_sets") or 0))
    per_set = (float(live.get("render_s") or 0) + float(live.get("encode_s") or 0)) / sets
    cap = settings.budget / per_set if per_set else float("nan")
    dropped = sum(seen.stats["received"].values()) - sum(seen.stats["drawn"].values())
    print(f"\nbounds: a frame set ({int(live.get('images') or 0) // sets} cameras) costs {per_set * 1000:.0f} ms of "
          f"render+encode, so the stream's budget ({settings.budget} of a core) allows {cap:.1f} sets/s (asked: "
          f"{settings.frame_hz:g}); sets skipped: {live.get('skipped_unmoved', 0)} with the scene standing still, "
          f"{live.get('skipped_behind', 0)} with the simulation behind (the sim comes first); "
          f"{live.get('replaced_before_sending', 0)} frames replaced in the worker before sending, {dropped} between "
          f"two redraws of the view; the page draws {seen.page_fps:.0f} frames/s, and no more frames or poses than "
          "that can show (in this headless Chromium WebGL runs on the CPU: 'browser GL')")


STAGE_LABELS = {"wait": "wait for the stream's thread", "render": "render (the stream's Renderer)",
                "encode": "JPEG encode", "pipe": "worker queue + pipe", "bus": "service bus -> view",
                "draw": "view redraw"}


def report(task: str, latency_ms: float, viewport: str, seen: Watched, unwatched: dict[str, Any],
           paused: tuple[dict[str, Any], Watched | None], load_start: float) -> None:
    s = seen.summary
    watched_s = float((s.get("live_stream") or {}).get("watched_s") or 0.0) or float("nan")
    print(f"task {task}, oracle latency {latency_ms:.0f} ms, browser window {viewport}; watched episode "
          f"{s['episode']}: {s['status']}, stream watched {watched_s:.1f} s; {os.cpu_count()} CPUs, load average "
          f"{load_start:.2f} at the start, {os.getloadavg()[0]:.2f} at the end (this script's own load included)")
    report_cameras(seen, watched_s)
    report_mirror(seen, watched_s)
    report_clocks(seen, unwatched, paused)
    report_stages(seen, watched_s)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default=TASK)
    parser.add_argument("--latency-ms", type=float, default=100.0, help="the oracle's simulated model latency")
    parser.add_argument("--seconds", type=float, default=90.0, help="the longest an episode may run (then it is stopped)")
    parser.add_argument("--viewport", default="1280x800", help="the browser window, WxH (the 3D view fills most of it)")
    parser.add_argument("--watched-only", action="store_true", help="only the watched realtime episode")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    from sim.cameras import parse_size

    load_start = os.getloadavg()[0]
    with watched_service(parse_size(args.viewport)) as svc:
        seen = watch(svc, args.task, "realtime", args.latency_ms, args.seconds)
        if args.watched_only:
            unwatched = cold = {}
            warm = None
        else:
            unwatched = run_unwatched(svc, args.task, "realtime", args.latency_ms, args.seconds)
            cold = run_unwatched(svc, args.task, "paused", args.latency_ms, args.seconds)
            warm = watch(svc, args.task, "paused", args.latency_ms, args.seconds)
    report(args.task, args.latency_ms, args.viewport, seen, unwatched, (cold, warm), load_start)


if __name__ == "__main__":
    main()
