"""The dashboard's text panels: HTML built from an `EpisodeState`, one string per panel.

Every panel carries a `data-mm` marker with the facts a browser test (or a curious operator's
devtools) can read without parsing prose. Everything that came from a model is escaped.
"""

from __future__ import annotations

from html import escape
from typing import Any

from web.state import EpisodeState

ICONS = {"pending": "○", "active": "◐", "done": "●", "failed": "✕"}
COLOURS = {"pending": "#888", "active": "#1c7ed6", "done": "#2b8a3e", "failed": "#c92a2a"}
STATUS_COLOURS = {"running": "#1c7ed6", "finished": "#2b8a3e", "stopped": "#e67700", "failed": "#c92a2a",
                  "interrupted": "#c92a2a", "queued": "#888", "waiting": "#888"}
BOX = "font-size:0.8em;line-height:1.35;margin:0 0 4px 0;"


def _attrs(**data: Any) -> str:
    return " ".join(f'data-{k.replace("_", "-")}="{escape(str(v))}"' for k, v in data.items())


def status_panel(s: EpisodeState, mode: str, task: str = "") -> str:
    colour = STATUS_COLOURS.get(s.status, "#888")
    failure = f" — {escape(s.failure)}: {escape(s.failure_detail)[:200]}" if s.failure else ""
    oracle = ' <span style="color:#e67700">[oracle]</span>' if s.oracle else ""
    episode = escape(s.episode_id) or "none"
    return (f'<div data-mm="status" {_attrs(episode=s.episode_id, status=s.status, mode=mode, cycles=s.cycles, seq=s.last_seq)}'
            f' style="{BOX}"><b>{escape(mode)}</b> · episode <code>{episode}</code> {escape(task)}<br>'
            f'<span style="color:{colour};font-weight:bold">{escape(s.status)}</span>{failure}<br>'
            f'elapsed {s.t_wall:.1f} s · sim {s.t_sim:.1f} s · cycles {s.cycles} · replans {s.replans} · '
            f'backend {escape(s.backend)}{oracle}<br><i>{escape(s.instruction)}</i></div>')


def plan_panel(s: EpisodeState) -> str:
    items = "".join(
        f'<li data-status="{sg.status}" style="color:{COLOURS[sg.status]}">{ICONS[sg.status]} {escape(sg.description)}'
        + (f" <small>(attempt {sg.attempts})</small>" if sg.attempts > 1 else "")
        + (f'<br><small style="color:#666">{escape(sg.reason)}</small>' if sg.reason and sg.status == "failed" else "")
        + "</li>" for sg in s.plan)
    reason = f'<br><small>replanned: {escape(s.plan_reason)}</small>' if s.replans else ""
    empty = "" if s.plan else "<i>no plan yet</i>"
    return (f'<div data-mm="plan" {_attrs(subgoals=len(s.plan), replans=s.replans)} style="{BOX}">'
            f'<ol style="margin:0;padding-left:1.2em">{items}</ol>{empty}{reason}</div>')


def proposal_panel(s: EpisodeState) -> str:
    rows = []
    for prop in reversed(list(s.proposals)[-4:]):
        actions = ", ".join(escape(a) for a in prop.actions) or ("<b>done</b>" if prop.done else "—")
        rows.append(f'<div><b>cycle {prop.cycle}</b>: {escape(prop.assessment)}'
                    f'<br><span style="color:#1c7ed6">→ {actions}</span></div>')
    recent = "<br>".join(escape(a) for a in list(s.actions)[-4:])
    return (f'<div data-mm="proposal" {_attrs(count=len(s.proposals), cycles=s.cycles)} style="{BOX}">'
            f'{"".join(rows) or "<i>no proposal yet</i>"}<div style="color:#666">{recent}</div></div>')


def alerts_panel(s: EpisodeState) -> str:
    rows = []
    for a in reversed(list(s.alerts)[-6:]):
        stop = a.level == "stop"
        style = "background:#ffe3e3;color:#c92a2a;font-weight:bold" if stop else "background:#fff3bf;color:#7a5b00"
        dropped = " (late, discarded)" if a.discarded else ""
        rows.append(f'<div style="{style};padding:1px 4px;border-radius:3px;margin:1px 0">'
                    f'{escape(a.level.upper())} {escape(a.role)} · '
                    f'{escape(a.category)}: {escape(a.message)}{dropped}</div>')
    stops = sum(1 for a in s.alerts if a.level == "stop")
    return (f'<div data-mm="alerts" {_attrs(count=len(s.alerts), stops=stops)} style="{BOX}">'
            f'{"".join(rows) or "<i>no alerts</i>"}</div>')


def verdicts_panel(s: EpisodeState) -> str:
    rows = []
    for v in reversed(list(s.verdicts)[-5:]):
        mark = '<span style="color:#2b8a3e">✔</span>' if v.success else '<span style="color:#c92a2a">✘</span>'
        where = f" {v.index + 1}" if v.index is not None else ""
        rows.append(f'<div>{mark} {escape(v.scope)}{where} <small>[{escape(v.source)}]</small>: '
                    f'{escape(v.reason)}</div>')
    memory = escape(s.memory_note) or "<i>none yet</i>"
    return (f'<div data-mm="verdicts" {_attrs(count=len(s.verdicts))} style="{BOX}">'
            f'{"".join(rows) or "<i>no verdicts yet</i>"}<div style="margin-top:3px"><b>memory:</b> {memory}</div></div>')


def latency_panel(s: EpisodeState) -> str:
    rows = "".join(
        f'<tr><td>{escape(role)}</td><td align="right">{int(st[0])}</td><td align="right">{st[2] * 1000:.0f}</td>'
        f'<td align="right">{st[1] / st[0] * 1000 if st[0] else 0:.0f}</td>'
        f'<td align="right">{int(st[3]) or ""}</td></tr>' for role, st in sorted(s.latency.items()))
    log = "<br>".join(escape(x) for x in list(s.operator_log)[-3:])
    return (f'<div data-mm="latency" {_attrs(roles=len(s.latency))} style="{BOX}">'
            f'<table style="width:100%;font-size:0.95em"><tr><th align="left">role</th><th>calls</th>'
            f'<th>last ms</th><th>mean ms</th><th>fail</th></tr>{rows}</table>'
            f'<div style="color:#666">{log}</div></div>')


def camera_panel(camera: str, uri: str | None, *, source: str = "event", key: int = -1, t_shown: float = 0.0,
                 t_render: float = 0.0, t_drawn: float = 0.0) -> str:
    """A camera image as an inline JPEG (`uri`: its data URI; no decode or re-encode on the way to
    the browser). The marker says where it came from (`source` "live": the dashboard's stream,
    `key` its frame number; "event": an episode frame event, `key` its seq) and its wall-clock
    times: `tw` the moment it shows (the copied state; an event frame's encoding), `tr` its render,
    `td` when this panel was drawn (bench/stream.py times the stages after it in the browser)."""
    marker = _attrs(mm_camera=camera, src=source, key=f"{source}:{key}", seq=key, tw=f"{t_shown:.6f}",
                    tr=f"{t_render:.6f}", td=f"{t_drawn:.6f}")
    if uri is None:
        return f'<div {marker} style="{BOX}"><b>{escape(camera)}</b>: <i>no image</i></div>'
    label = "live" if source == "live" else f"#{key}"
    return (f'<div style="{BOX}"><b>{escape(camera)}</b> <small>{label}</small><br>'
            f'<img {marker} src="{uri}" style="width:100%;image-rendering:auto"/></div>')
