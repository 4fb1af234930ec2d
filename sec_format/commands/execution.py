"""``sec demonstrate``, ``sec anchors``, ``sec plan`` and ``sec simulate``: from a model SEC to a checked robot plan."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from ..core.terminal import escape
from ._common import (EXIT_INVALID, EXIT_UNREADABLE, deprecated_option, echo_diagnostics, error_line, epilog, fail, format_option,
                      handle_errors, read_sec, warn)


def read_observation(path: str) -> Any:
    """A SEC with the poses at its key events: MCAP logs through their pose streams, other files as read."""
    if path.lower().endswith(".mcap"):
        from ..converters.pose_log import read_observation as from_log
        from ..core.errors import SecError

        try:
            return from_log(path)
        except SecError as exc:
            raise exc.with_file(path) from None
    return read_sec(path)


def add_anchors(model: Any, files: tuple[str, ...] | list[str], instantiation: str | None = None,
                read: list[Any] | None = None) -> Any:
    """The model with ``meta["spatial_anchors"]`` computed from the observation files.

    ``read`` are the SECs already read from ``files`` (e.g. denoised); they are
    used where they carry poses, MCAP logs are read again with their pose streams.
    """
    from ..execution.anchors import ANCHOR_KEY, spatial_anchors

    observations = [read[i] if read is not None and not f.lower().endswith(".mcap") else read_observation(f)
                    for i, f in enumerate(files)]
    anchors = spatial_anchors(model, observations, instantiation)
    ids = [o.id or f"observation {i}" for i, o in enumerate(observations)]  # as spatial_anchors names them
    for s in anchors["observations"]["skipped"]:
        file = files[ids.index(s["observation"])] if s["observation"] in ids else None
        warn(f"observation {s['observation']} not used for the anchors: {s['reason']}", file=file,
             code="anchors-skipped")
    return model.replace(meta={**model.meta, ANCHOR_KEY: anchors})


def print_anchors(model: Any) -> None:
    from ..execution.anchors import ANCHOR_KEY, describe

    for line in describe(model.meta[ANCHOR_KEY]):  # ids and labels come from the files
        click.echo(escape(line))


_ACTIONS = ["push", "push-together", "put-on-top", "take-down", "put-over", "uncover", "push-down", "push-from-x-to-y", "put-inside",
            "cut", "chop", "stir", "hold-and-cut"]


@click.command(epilog=epilog("sec scene put-over --seed 7 -o scene.json",
                             "sec scene push-together --seed 3 --distractors 2 -o scene.json"))
@click.argument("action", type=click.Choice(_ACTIONS))
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the random positions and orientations.")
@click.option("--distractors", type=click.IntRange(0, 8), default=0, show_default=True,
              help="Bystander objects placed clear of the action's path.")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="Where to write the scene (JSON).")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on success.")
@handle_errors
def scene(action: str, seed: int, distractors: int, output: str, quiet: bool) -> None:
    """Write a valid random scene for ACTION (schemas/scene.schema.json), for `sec plan --scene`.

    The objects the action needs stand as its model's first key event says
    (the cube on the base for take-down, the token under the cup for uncover),
    inside the arm's workspace (0.35-0.75 m from its base; a seed is drawn
    again until they are); distractors are boxes and cylinders away from where
    the action moves things. Masses and frictions are random too: each
    object's mass its volume times a density (400-2000 kg/m^3, tools
    1000-7800), within 0.05-0.5 kg; each object's and the table's friction
    0.4-1.0. The same seed gives the same scene.
    """
    from ..core.document import atomic_write
    from ..execution.demonstrations import make_scene

    s = make_scene(action, seed, distractors)
    atomic_write(output, json.dumps(s.to_dict(), indent=1) + "\n")
    if not quiet:
        click.echo(f"{output}: {action} scene {s.id}, objects " + ", ".join(
            f"{o.id} ({o.label}, {o.shape})" for o in s.objects))


@click.command(epilog=epilog("sec demonstrate push-together -n 10 --seed 0 -o demos",
                             "sec demonstrate put-on-top -n 10 --hand arm -o demos",
                             "sec demonstrate take-down --count 3 -o demos -q"))
@click.argument("action", type=click.Choice(_ACTIONS))
@click.option("-n", "--count", "count", type=click.IntRange(1, 1000), default=10, show_default=True,
              help="How many demonstrations.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the first scene (then seed+1, ...).")
@click.option("--hand", type=click.Choice(["arm", "floating"]),
              help="Record with the Franka Panda arm under its own via-point motion generator, or the floating palm "
                   "(quick checks). Default: the arm for the actions it does (pushes, picks and places), the floating "
                   "palm for tool use and two hands (with a warning).")
@click.option("-o", "--output", required=True, type=click.Path(file_okay=False), help="Folder for the MCAP logs.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on success.")
@handle_errors
def demonstrate(action: str, count: int, seed: int, hand: str, output: str, quiet: bool) -> None:
    """Record scripted demonstrations of ACTION in MuJoCo (random seeded scenes) as MCAP logs.

    Each log has the contacts, the poses of every body per step, the scene and
    the key events: the observations `sec learn --anchors` learns a model from.
    The arm (the default for the actions it does: pushes, picks and places,
    and stir, cut and chop with the tool between its fingers; hold-and-cut
    with two arms) does them along random via points, speeds and grasp heights:
    not the planner's motions; --hand floating runs the scripted floating palm instead.
    """
    from ..core.atomic import output_folder
    from ..execution.arm_demonstrations import ARM_ACTIONS
    from ..execution.teaching import default_hand, record_demonstration

    if hand == "arm" and action not in ARM_ACTIONS:
        raise click.BadParameter(f"the arm demonstrates {', '.join(ARM_ACTIONS)}, not {action}: use --hand floating",
                                 param_hint="ACTION")
    if hand is None and action not in ARM_ACTIONS:
        warn(f"the arm does not demonstrate {action} yet: recorded with the floating palm (--hand floating)",
             code="hand-fallback")
    hand = default_hand(action, hand)
    out = output_folder(output)
    for s in range(seed, seed + count):
        path = out / f"{action}-{s:03d}.mcap"
        run = record_demonstration(action, s, path, hand)
        if not quiet:
            inf = run.sec.informative()
            click.echo(f"{escape(path)}: {hand} hand, {inf.shape[0]} informative rows x {inf.n_events} key events, "
                       f"{run.sim_time:.1f} s simulated in {run.wall_time:.2f} s")


@click.command(epilog=epilog("sec anchors model.json",
                             "sec anchors model.json demos/*.mcap -o model-anchors.json",
                             "sec anchors model.json --format json"))
@click.argument("model_file", metavar="MODEL", type=click.Path(dir_okay=False))
@click.argument("observations", nargs=-1, type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="Write the model with its anchors here (with OBSERVATIONS; default: show only).")
@click.option("--instantiation", help="Ontology instantiation whose requirements to report (default: the model's claim).")
@format_option("text", "json", help="Print the anchors as text lines or as JSON.")
@deprecated_option("--json", "--format", "out_format", "json")
@handle_errors
def anchors(model_file: str, observations: tuple[str, ...], output: str | None, instantiation: str | None,
            out_format: str) -> None:
    """Show the spatial anchors of MODEL, or compute them from OBSERVATIONS (step 6B).

    The anchors are poses at the model's key events in its object-centred
    frame (O at the first touched object, x towards the second), the start and
    end points of each motion segment, and what the ontology's requirements
    ask for, with their spread over the observations.
    """
    from ..execution.anchors import ANCHOR_KEY
    from ..converters.registry import write
    from ..recognition.model_file import check_model_file

    model = check_model_file(read_sec(model_file), model_file)
    if observations:
        model = add_anchors(model, observations, instantiation)
        if output:
            write(model, output)
    elif ANCHOR_KEY not in model.meta:
        fail("the model has no spatial anchors; give the observations it was learned from", EXIT_INVALID,
             file=model_file, diag_code="no-anchors")
    if out_format == "json":
        click.echo(json.dumps(model.meta[ANCHOR_KEY], indent=2))
    else:
        print_anchors(model)


def _bindings(values: tuple[str, ...]) -> dict[str, str]:
    out = {}
    for v in values:
        role, sep, obj = v.partition("=")
        if not sep or not role or not obj:
            raise click.BadParameter(f"{v!r} is not ROLE=OBJECT", param_hint="--bind")
        out[role] = obj
    return out


@click.command(epilog=epilog("sec plan model.json --scene tests/data/execution/scene-put-on-top.json -o plan.json",
                             "sec plan model.json --scene scene.json -o plan.json --mcap plan.mcap --bind tool=spoon"))
@click.argument("model_file", metavar="MODEL", type=click.Path(dir_okay=False))
@click.option("--scene", "scene_file", required=True, type=click.Path(dir_okay=False), help="The scene (JSON, schemas/scene.schema.json).")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Where to write the plan: .json (schemas/plan.schema.json) or .mcap (Foxglove playback).")
@click.option("--mcap", "mcap_file", type=click.Path(dir_okay=False), help="Also write the plan as MCAP here.")
@click.option("--bind", "binds", multiple=True, metavar="ROLE=OBJECT", help="Bind a model node to a scene object.")
@click.option("--hand", type=click.Choice(["arm", "floating"]),
              help="Plan for the Franka Panda arm (a joint trajectory and gripper commands) or the floating palm "
                   "(quick checks). Default: the arm for the actions it does (pushes, picks and places), the floating "
                   "palm for tool use and two hands (with a warning).")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on success.")
@handle_errors
def plan(model_file: str, scene_file: str, output: str, mcap_file: str | None, binds: tuple[str, ...],
         hand: str | None, quiet: bool) -> None:
    """Plan the hand motions that perform MODEL in a new scene (steps 7-10).

    Roles bind by the labels learned for them (or --bind); segments follow the
    model's transitions (approach, touch, move with the object, release,
    retreat). Infeasible requests exit with status 2.
    """
    from ..execution.foxglove_scene import write_plan_mcap
    from ..core.document import atomic_write
    from ..execution.planning import PlanError, plan as make_plan
    from ..execution.scene import load_scene
    from ..recognition.model_file import check_model_file

    model = check_model_file(read_sec(model_file), model_file)
    scene = load_scene(scene_file)
    try:
        p = make_plan(model, scene, _bindings(binds), hand=hand)
    except PlanError as exc:
        echo_diagnostics(exc.diagnostics, scene_file)
        sys.exit(EXIT_UNREADABLE)
    if p.meta.get("hand_fallback"):
        warn(p.meta["hand_fallback"], model_file, "hand-fallback")
    targets = [output] + ([mcap_file] if mcap_file else [])
    for t in targets:
        if t.lower().endswith(".mcap"):
            write_plan_mcap(p, t)
        else:
            atomic_write(t, json.dumps(p.to_dict(), indent=1) + "\n")
    if not quiet:
        arm = "".join(f", {a.robot}{f' ({a.hand})' if a.hand else ''}: {len(a.times)} trajectory points, "
                      f"{len(a.gripper)} gripper commands ({a.hand_shape} hand)"
                      for a in (p.arm, p.second_arm) if a is not None)
        click.echo(escape(f"{output}: {p.hand} hand{arm}; {len(p.motions)} segments ({p.mode}), {p.duration:.1f} s, bindings "
                          + ", ".join(f"{k}={v}" for k, v in p.bindings.items())
                          + f"; planned in {p.meta['planning_ms']:.1f} ms"))
        for i, m in enumerate(p.motions):
            anchor = f" -> key event {m.anchor}" if m.anchor is not None else ""
            click.echo(f"  {i:2d} {m.kind:<8} {m.object or '':<8} S ({', '.join(f'{v:+.3f}' for v in m.start)}) "
                       f"E ({', '.join(f'{v:+.3f}' for v in m.end)}) {m.duration:.2f} s{anchor}")


@click.command(epilog=epilog("sec simulate plan.json --log run.mcap -o executed.json",
                             "sec simulate plan.json --format json > run.json"))
@click.argument("plan_file", metavar="PLAN", type=click.Path(dir_okay=False))
@click.option("--log", "log_file", type=click.Path(dir_okay=False), help="Write the run as an MCAP log (opens in Foxglove).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write the executed SEC here.")
@click.option("--min-duration", type=click.FloatRange(min=0.0), default=0.1, show_default=True,
              help="Seconds a contact change must last to be a key event.")
@click.option("--mjcf", "mjcf_file", type=click.Path(dir_okay=False), help="Also write the MuJoCo model (MJCF) it ran here.")
@format_option("text", "json", help="Print the result as text or as JSON.")
@deprecated_option("--json", "--format", "out_format", "json")
@handle_errors
def simulate(plan_file: str, log_file: str | None, output: str | None, min_duration: float, mjcf_file: str | None,
             out_format: str) -> None:
    """Run PLAN in the MuJoCo simulator and check the executed SEC against the plan's.

    The executed SEC must be the model's under the plan's bindings (the same
    rows of the same objects, not of look-alikes); rows of objects the model
    does not mention are warned about as side effects; the ontology's
    requirements the plan carries (relative pose at release, the hand's
    direction) are measured with tolerances. A plan outside the bounds of
    schemas/plan.schema.json, or whose embedded scene was swapped, is refused
    before anything runs (exit 2, nothing written). Needs the `sim` extra
    (pip install 'sec-format[sim]'). Exit status 0 when the run succeeds, 1 when not.
    """
    from ..execution.mujoco_sim import ARM_CLEARANCE_CAP, simulate as run
    from ..converters.registry import write
    from ..execution.planning import PlanError, load_plan
    from ..execution.success import describe_requirement

    p = load_plan(plan_file)
    try:
        ex = run(p, log=log_file, min_duration=min_duration)
    except PlanError as exc:
        echo_diagnostics(exc.diagnostics, plan_file)
        sys.exit(EXIT_UNREADABLE)
    for effect in ex.side_effects:
        warn(f"side effect: {effect}", plan_file, "side-effect")
    if output:
        write(ex.executed, output)
    if mjcf_file:
        from ..core.document import atomic_write
        from ..execution.mujoco_sim import scene_mjcf

        atomic_write(mjcf_file, scene_mjcf(p.scene, p.arm is not None, p.second_arm is not None) + "\n")
    if out_format == "json":
        click.echo(json.dumps(ex.to_dict(), indent=2))
    else:
        r = ex.run
        click.echo(escape(f"{plan_file}: {p.hand} hand, simulated {r.sim_time:.2f} s in {r.wall_time:.2f} s "
                          f"({r.sim_time / r.wall_time:.1f}x real time)" + (f", log {log_file}" if log_file else "")))
        click.echo(ex.executed.informative().table())
        bound = ", ".join(f"{k}={v}" for k, v in p.bindings.items())
        if ex.equivalent:
            click.echo(f"executed SEC matches the model's under the bindings {bound}")
        else:
            click.echo(f"executed SEC differs from the model's under the bindings {bound}: {ex.difference}")
        for req in ex.requirements:
            click.echo(describe_requirement(req))
        if r.arm_clearance is not None:
            d, t, a, b = r.arm_clearance
            click.echo(escape(f"the arms came within {d * 1000:.1f} mm of each other ({a} and {b} at t = {t:.3f} s)"
                              if d < ARM_CLEARANCE_CAP else f"the arms stayed at least {d * 1000:.0f} mm apart"))
    for line in ex.arm_contact_lines():
        error_line(line, "arm-contact", plan_file)
    if not ex.success:
        sys.exit(EXIT_INVALID)
