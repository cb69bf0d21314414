"""`motormind run TASK`: one episode headless, a progress line per cycle, a summary at the end.

`--robot sim` (default) drives the SimRobot; `--robot xarm-sim` the xArm adapter on the fake SDK
moved by the same simulation (predicate and oracle still read it); `--robot xarm:CONFIG` the real
arm, which has no success predicate (the summary's success is null: an operator judges it)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from pydantic import ValidationError

from harness.config import ABLATIONS, EpisodeConfig
from harness.status import FAILURE_REASONS
from server.commands.errors import CLIError


def register(sub: Any) -> None:
    width = max(map(len, FAILURE_REASONS))
    reasons = "\n".join(f"  {name:<{width}}  {meaning}" for name, meaning in FAILURE_REASONS.items())
    p = sub.add_parser("run", help="run one episode headless and print a summary",
                       epilog=f"failure reasons in the summary:\n{reasons}",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    add_run_arguments(p)
    p.set_defaults(handler=cmd_run)


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("task", help="task id (see `motormind tasks`)")
    p.add_argument("--seed", type=int, default=0, help="layout seed (default 0)")
    p.add_argument("--robot", default="sim", metavar="ROBOT",
                   help="sim (default), xarm-sim (the xArm adapter on a fake controller moved by the simulation) "
                        "or xarm:CONFIG (the real arm of a hardware config file; no success predicate)")
    p.add_argument("--json", action="store_true", help="print one JSON summary object as the last line")
    p.add_argument("--quiet", action="store_true", help="no per-cycle progress lines")
    p.add_argument("--perturb", metavar="KIND[:N]", default=None,
                   help="a LIBERO-PRO condition (LIBERO tasks): base, lan, object, swap, task or environment, "
                        "N the 0-based variant (default 0); `motormind tasks --perturbations TASK` lists them")
    add_backend_arguments(p)
    h = p.add_argument_group("harness")
    h.add_argument("--ablate", action="append", default=[], choices=ABLATIONS, metavar="NAME",
                   help=f"switch a component off (repeatable): {', '.join(ABLATIONS)}")
    h.add_argument("--schedule", choices=("concurrent", "sync"), default="concurrent",
                   help="'sync' makes monitoring and memory block the main loop")
    h.add_argument("--clock", choices=("paused", "realtime"), default=None,
                   help="'paused': the world waits while models think; 'realtime': physics keeps running "
                        "(default: the task's, realtime for the online suites, paused for the base suites)")
    h.add_argument("--wall-budget", type=float, default=None, help="episode wall-clock budget in seconds (default 450)")


def add_backend_arguments(p: argparse.ArgumentParser) -> None:
    """The backend options `motormind run` and `motormind eval` share."""
    from server.backend_spec import backend_names

    b = p.add_argument_group("backend")
    b.add_argument("--backend", default="oracle", choices=backend_names(),
                   help="'oracle' reads privileged simulator state (test/demo, not a VLM); 'openai' any "
                        "OpenAI-compatible server; 'replay' a recorded episode")
    b.add_argument("--base-url", help="openai: server URL, e.g. http://127.0.0.1:8001/v1 (default $OPENAI_BASE_URL)")
    b.add_argument("--model", help="openai: model name (default $OPENAI_MODEL); the key comes from $OPENAI_API_KEY")
    b.add_argument("--role-model", action="append", default=[], metavar="ROLE=MODEL",
                   help="openai: a different model for one role, e.g. motion_supervisor=small-vlm (repeatable)")
    b.add_argument("--image-max-side", type=int, default=512, help="openai: longest image side sent, px")
    b.add_argument("--oracle-noise", default="", metavar="SPEC",
                   help="oracle: injected errors, e.g. wrong_target=0.2,premature_done=0.1,malformed=0.05,"
                        "ineffective_motion=0.1,locator_wrong_box=0.1,locator_miss=0.1,verifier_false_success=0.05,"
                        "verifier_false_failure=0.05")
    b.add_argument("--oracle-latency-ms", type=float, default=0.0, help="oracle: mean latency per call (jittered)")
    b.add_argument("--oracle-mode", choices=("perception", "privileged"), default="perception",
                   help="oracle: 'perception' (Locator boxes from renders, Executor on the triangulated estimate) "
                        "or 'privileged' (Executor reads true poses)")
    b.add_argument("--replay-from", metavar="FILE", help="replay: the recorded exchanges (JSON lines)")
    b.add_argument("--record", metavar="FILE", help="record every model exchange to FILE for --backend replay")


def backend_spec(args: argparse.Namespace) -> Any:
    """The `BackendSpec` the backend options describe (CLIError on a bad value)."""
    from server.backend_spec import BackendSpec
    from sim.oracle.noise import OracleNoise

    try:
        spec = BackendSpec(name=args.backend, base_url=args.base_url, model=args.model,
                           role_models=_role_models(args.role_model), image_max_side=args.image_max_side,
                           oracle_noise=args.oracle_noise, oracle_latency_ms=args.oracle_latency_ms,
                           oracle_mode=args.oracle_mode, replay_from=args.replay_from, record_to=args.record)
    except ValidationError as err:
        first = err.errors()[0]
        raise CLIError(f"{'.'.join(str(p) for p in first['loc'])}: {first['msg']}") from None
    OracleNoise.parse(spec.oracle_noise, spec.oracle_latency_ms)  # fail fast, before building a scene
    if args.backend == "replay" and not args.replay_from:
        raise CLIError("--backend replay needs --replay-from FILE")
    return spec


def _role_models(items: list[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        role, sep, model = item.partition("=")
        if not sep or not role.strip() or not model.strip():
            raise CLIError(f"--role-model expects ROLE=MODEL, got {item!r}")
        out[role.strip()] = model.strip()
    return out


def cmd_run(args: argparse.Namespace) -> int:
    from server.robots import parse_robot, sim_robot_factory
    from sim.env import TaskEnv
    from sim.tasks import get_task

    if args.seed < 0:
        raise CLIError("--seed must be a non-negative integer")
    robot = parse_robot(getattr(args, "robot", "sim"))
    if robot.config is not None:
        from hardware.config import load_config

        load_config(robot.config)  # the file's own error first, before anything is built
    task = get_task(args.task)
    if args.perturb:
        from sim.perturb import PerturbError
        from sim.tasks.perturbed import perturbed_task

        try:
            task = perturbed_task(task, args.perturb)
        except PerturbError as err:
            raise CLIError(f"--perturb {args.perturb}: {err}") from None
    spec = backend_spec(args)
    try:
        budgets = {} if args.wall_budget is None else {"wall_clock_s": args.wall_budget}
        config = EpisodeConfig.model_validate({"ablations": frozenset(args.ablate), "budgets": budgets,
                                               "schedule": args.schedule})
    except ValidationError as err:
        first = err.errors()[0]
        raise CLIError(f"{'.'.join(str(p) for p in first['loc'])}: {first['msg']}") from None
    out = sys.stderr if args.json else sys.stdout
    progress = None if args.quiet else (lambda line: print(line, file=out, flush=True))
    if progress:
        progress(f"task {task.id} seed {args.seed}: {task.instruction!r} with backend {spec.label()}")
        if task.perturbation is not None:
            progress(f"condition {task.perturbation['perturb']}: {task.perturbation['description']}")
    if not robot.simulated:
        summary = _run_real(robot.config or "", task, config, spec, progress)
    else:
        with TaskEnv(task, seed=args.seed, clock=args.clock or task.clock,
                     robot_factory=sim_robot_factory(robot)) as env:
            summary = env.run_episode(config, backend=spec.build(env), progress=progress)
    summary["backend_label"] = spec.label()
    summary["robot"] = args.robot
    if args.json:
        print(json.dumps(summary))
    elif summary["success"] is None:
        print(f"FINISHED ({summary['status']}; no success predicate on the real robot): {task.id} in "
              f"{summary['cycles']} cycles, {summary['vlm_calls']} calls to {spec.label()}; "
              f"wall {summary['wall_time_s']:.1f} s")
    else:
        verdict = "SUCCESS" if summary["success"] else f"FAILURE ({summary['failure']}: {summary['failure_detail']})"
        print(f"{verdict}: {task.id} seed {args.seed} in {summary['cycles']} cycles, {summary['vlm_calls']} calls "
              f"to {spec.label()}; wall {summary['wall_time_s']:.1f} s, sim {summary['sim_time_s']:.1f} s")
    return 0


def _run_real(config_path: str, task: Any, config: EpisodeConfig, spec: Any, progress: Any) -> dict[str, Any]:
    """One episode on the real arm: the task's instruction only (no scene, no predicate)."""
    from harness.controller import Controller
    from harness.episode import Episode
    from harness.manifest import harness_manifest
    from server.robots import open_xarm
    from server.runner.real_episode import REAL_PACKAGES

    if spec.name == "oracle":
        raise CLIError("--backend oracle reads the simulation: use --robot sim or xarm-sim, or a model backend "
                       "(--backend openai) with --robot xarm:CONFIG")
    robot = open_xarm(config_path)
    try:
        home_pos, home_rpy = robot.home_pose()
        controller = Controller(robot, robot.config.envelope, home_pos, home_rpy)
        manifest = harness_manifest(robot=robot.name, packages=REAL_PACKAGES, task=task.id)
        result = Episode(robot, spec.build(None), task.instruction, config, controller=controller,
                         progress=progress, manifest=manifest).run()
    finally:
        robot.close()
    return {"task": task.id, "instruction": task.instruction, "success": None,
            "predicate": "no success predicate on the real robot: an operator judges the outcome",
            "status": result.status, "failure": result.failure, "failure_detail": result.failure_detail,
            "wall_time_s": result.wall_time_s, "cycles": result.cycles, "vlm_calls": result.vlm_calls,
            "replans": result.replans, "backend": result.backend, "episode_id": result.episode_id}
