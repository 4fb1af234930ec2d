"""Execution figures (issue 12): Fig. 11 reproduced per goal category, plan time and simulation speed.

For each action (the 12 of ``ACTIONS``): 10 scripted MuJoCo demonstrations (seeds 0-9) -> learned model
with spatial anchors -> plans for 10 new seeded scenes (seeds 1000-1009, random
positions and orientations) -> MuJoCo runs; prints successes and every failure
with where the executed SEC first differs. Timings: planning per scene (ms;
min and median over the scenes), and the simulation's real-time factor
(simulated seconds / wall seconds on this core) with and without the MCAP log,
alternating the two sides over the rounds.

    python bench/bench_execution.py [ACTION ...]

``--scenes N`` (issue 20) instead runs N new random scenes per action (seeds
2000.., made by ``make_scene`` with 0-3 distractors in turn) through plan and
simulate and prints the success table per action under the check before and
after issue 20: *before*, the executed SEC "equivalent up to renaming" to the
model's (the old check); *after*, the same rows of the same objects under the
plan's bindings, bystanders' rows as side effects, and the ontology's
requirements met. For every scene with a distractor it also runs a wrong plan
(the bound objects' expected SEC, the hand moving a distractor instead:
``bind`` primary=distractor) and counts how many each check detects.

    python bench/bench_execution.py --scenes 30 [ACTION ...]

``--hand arm`` (issue 20 items 1-3) plans and runs with the Panda arm
instead (:func:`arm_table`; 20 scenes per action unless ``--scenes N``):

    python bench/bench_execution.py --hand arm --scenes 20 [ACTION ...]

``--demos arm`` (issue 20 item 5, the default with ``--hand arm``) learns the models from demonstrations
recorded with the arm under its own via-point motion generator
(:mod:`sec_format.execution.arm_demonstrations`) instead of the scripted
floating-palm ones (``--demos floating``):

    python bench/bench_execution.py --hand arm --scenes 20 --demos floating [ACTION ...]

``--speed`` (issue 20's targets) plans the scenes with the arm twice in this process, A B A B: A on the
reference paths the fast ones must equal, B as shipped; it prints each side's CPU time, the per-round ratios
and the largest difference between the two plans (20 scenes per one-arm action unless ``--scenes N``):

    python bench/bench_execution.py --speed --scenes 20 put-on-top stir

``--first-seed N`` starts the scenes at seed N instead of 2000 (a second range to check that a figure
generalises), ``--seeds 2003,2017`` runs only those scenes (the failing ones while iterating):

    python bench/bench_execution.py --hand arm --scenes 100 --first-seed 5000 push-down
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from sec_format.execution.teaching import demonstrated_model
from sec_format.execution.mujoco_sim import simulate
from sec_format.execution.demonstrations import ACTIONS, INSTANTIATIONS, random_scene
from sec_format.execution.planning import PlanError, plan
from sec_format.execution.demonstrations import make_scene
from sec_format.execution.success import describe_requirement
from sec_format.core.errors import SecError


def learned_model(action: str, tmp: Path, n: int = 10, demos: str = "floating") -> tuple[Any, dict[str, Any]]:
    """The model of ``action`` learned from ``n`` demonstrations (``demos``: floating or arm), and its anchors."""
    model = demonstrated_model(action, tmp, n, hand=demos)
    return model, model.meta["spatial_anchors"]


def print_table(header: tuple[str, ...], rows: list[tuple[Any, ...]], widths: dict[str, int] | None = None) -> None:
    """The rows under the header: the action left-aligned in 14 columns, each other column as wide as its name
    (or as ``widths`` says)."""
    sizes = [(widths or {}).get(h, len(h)) for h in header[1:]]

    def line(values: tuple[Any, ...]) -> str:
        return " ".join([f"{values[0]:<14}"] + [f"{v:>{w}}" for v, w in zip(values[1:], sizes)])

    print(line(header))
    for r in rows:
        print(line(r))


def renaming_check(p: Any, executed: Any) -> bool:
    """The check before issue 20: the executed SEC equivalent to the expected one up to renaming of nodes."""
    try:
        return bool(p.expected.informative().equivalent(executed.informative()))
    except SecError:
        return False


def scenes_table(actions: list[str], seeds: list[int]) -> None:
    """Success per action on new random scenes (``seeds``) with 0-3 distractors, before and after issue 20's check."""
    tmp = Path(tempfile.mkdtemp())
    rows = []
    for action in actions:
        model, anchors = learned_model(action, tmp)
        # the role a wrong plan gives a distractor: the moved object, or the target a tool works on
        primary = anchors["tool"]["target"] if anchors.get("tool") else anchors["roles"]["primary"]
        n_main = len(random_scene(action, 0).objects)
        before = after = planned = effects = unmet = wrong = caught_before = caught_after = 0
        notes = []
        for seed in seeds:
            scene = make_scene(action, seed, seed % 4)
            try:
                p = plan(model, scene, hand="floating")
            except PlanError as exc:
                notes.append(f"seed {seed} ({seed % 4} distractors): no plan: {exc}")
                continue
            planned += 1
            ex = simulate(p)
            before += renaming_check(p, ex.executed)
            after += ex.success
            effects += bool(ex.side_effects)
            unmet += not ex.requirements_met
            if not ex.success:
                notes.append(f"seed {seed} ({seed % 4} distractors): {ex.difference or 'requirements not met: '}"
                             + "; ".join(describe_requirement(r) for r in ex.requirements if r["ok"] is False))
            others = [o.id for o in scene.objects[n_main:] if o.label not in {x.label for x in scene.objects[:n_main]}]
            if others:
                try:
                    bad = plan(model, scene, bind={primary: others[0]}, hand="floating")
                except PlanError:
                    continue
                wrong += 1
                wx = simulate(replace(p, motions=bad.motions))
                caught_before += not renaming_check(p, wx.executed)
                caught_after += not wx.success
        rows.append((action, len(seeds), planned, before, after, effects, unmet, wrong, caught_before, caught_after))
        for line in notes:
            print(f"    {action}: {line}")
    print_table(("action", "scenes", "planned", "before", "after", "side-effect runs", "reqs unmet", "wrong plans",
                 "caught before", "caught after"), rows, {"before": 7, "after": 6})


def arm_table(actions: list[str], seeds: list[int], demos: str = "floating") -> None:
    """Issue 20 items 1-3: success per action with the Panda arm on new scenes (``seeds``, 0-3 distractors).

    Per action: scenes planned (the rest refused at plan time, with the reason),
    runs whose executed SEC is the model's (``equivalent``), runs that also meet
    every measured requirement (``success``), runs with side effects, wrong
    plans (a scene with a distractor: the arm moves the distractor, checked
    against the bound object's expected SEC) and how many the check catches,
    planning time per scene (IK and time parametrisation included; median /
    max) and the real-time factor of the runs (median / min) in wall time and
    in the process's CPU time (one core, whatever else the machine runs).
    ``demos="arm"``: the models are learned from demonstrations recorded with
    the arm (``--demos arm``). Each action's row is printed when it is done.
    """
    tmp = Path(tempfile.mkdtemp())
    header = ("action", "scenes", "planned", "equivalent", "success", "side-effect runs", "wrong plans", "caught",
              "plan s (med / max)", "plan cpu s (med / max)", "real-time x wall (med / min)", "cpu (med / min)",
              "arm-contact runs", "arms apart mm (min)")
    rows = []
    for action in actions:
        model, anchors = learned_model(action, tmp, demos=demos)
        primary = anchors["roles"]["primary"]
        n_main = len(random_scene(action, 0).objects)
        planned = equivalent = success = effects = wrong = caught = 0
        plan_s: list[float] = []
        plan_cpu: list[float] = []
        touched = 0
        apart: list[float] = []
        rtf: list[float] = []
        rtf_cpu: list[float] = []
        notes = []
        for seed in seeds:
            scene = make_scene(action, seed, seed % 4)
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                p = plan(model, scene, hand="arm")
            except PlanError as exc:
                notes.append(f"seed {seed}: no plan: {str(exc).splitlines()[0]}")
                continue
            plan_s.append(time.perf_counter() - t0)
            plan_cpu.append(time.process_time() - c0)
            planned += 1
            ex = simulate(p)
            rtf.append(ex.run.sim_time / ex.run.wall_time)
            rtf_cpu.append(ex.run.sim_time / max(ex.run.cpu_time, 1e-9))
            equivalent += ex.equivalent
            success += ex.success
            touched += not ex.arms_apart
            if ex.run.arm_clearance is not None:
                apart.append(ex.run.arm_clearance[0])
            effects += bool(ex.side_effects)
            if not ex.success:
                notes.append(f"seed {seed}: {ex.difference or 'requirements: '}"
                             + "; ".join(describe_requirement(r) for r in ex.requirements if r["ok"] is False)
                             + "; ".join(ex.arm_contact_lines()))
            others = [o.id for o in scene.objects[n_main:] if o.label not in {x.label for x in scene.objects[:n_main]}]
            if others:
                try:
                    bad = plan(model, scene, bind={primary: others[0]}, hand="arm")
                except PlanError:
                    continue
                wrong += 1
                caught += not simulate(replace(p, motions=bad.motions, arm=bad.arm)).success
        rows.append((action, len(seeds), planned, equivalent, success, effects, wrong, caught,
                     f"{statistics.median(plan_s):.2f} / {max(plan_s):.2f}" if plan_s else "-",
                     f"{statistics.median(plan_cpu):.2f} / {max(plan_cpu):.2f}" if plan_cpu else "-",
                     f"{statistics.median(rtf):.1f} / {min(rtf):.1f}" if rtf else "-",
                     f"{statistics.median(rtf_cpu):.1f} / {min(rtf_cpu):.1f}" if rtf_cpu else "-",
                     touched if apart else "-", f"{min(apart) * 1000:.1f}" if apart else "-"))
        for line in notes:
            print(f"    {action}: {line}")
        print_table(header, rows[-1:])
        sys.stdout.flush()
    print_table(header, rows)


def _slow_side() -> Any:
    """Switch planning to its reference paths (the sides the fast paths must equal) until the returned undo is called:
    every piece of a joint path checked by sampling alone (:func:`~sec_format.execution.timing._sampled_monotone`)
    and the kinematic model compiled at every use instead of once per MJCF."""
    from sec_format.execution import ik, robot, timing

    saved = timing._monotone, ik.kinematic_model, robot.kinematic_model
    timing._monotone = timing._sampled_monotone
    ik.kinematic_model = robot.kinematic_model = lambda scene, r=robot.PANDA: robot.model_for(scene, r)

    def undo() -> None:
        timing._monotone, ik.kinematic_model, robot.kinematic_model = saved

    return undo


def speed_table(actions: list[str], seeds: list[int], demos: str = "arm") -> None:
    """Planning's CPU time with its fast paths (B) against their reference paths (A) in this process, A B A B:
    per scene one round, the two sides in turn (the first side alternating from round to round); prints per
    action the median and max CPU s of each side, the min and median of the per-round ratios A / B, and the
    largest difference between the two sides' trajectories (0: the same plan)."""
    import numpy as np

    tmp = Path(tempfile.mkdtemp())
    header = ("action", "rounds", "A cpu s (med / max)", "B cpu s (med / max)", "A / B (min / med)", "max |A - B|")
    rows = []
    for action in actions:
        model, _ = learned_model(action, tmp, demos=demos)
        a_s: list[float] = []
        b_s: list[float] = []
        diff = 0.0
        for r, seed in enumerate(seeds):
            scene = make_scene(action, seed, seed % 4)
            out: dict[str, Any] = {}
            for side in ("AB" if r % 2 == 0 else "BA"):
                undo = _slow_side() if side == "A" else (lambda: None)
                t0 = time.process_time()
                try:
                    out[side] = plan(model, scene, hand="arm")
                except PlanError as exc:
                    out[side] = str(exc)
                finally:
                    spent = time.process_time() - t0
                    undo()
                (a_s if side == "A" else b_s).append(spent)
            pa, pb = out["A"], out["B"]
            if isinstance(pa, str) or isinstance(pb, str):
                diff = max(diff, 0.0 if pa == pb else float("inf"))
                continue
            same = pa.arm.positions.shape == pb.arm.positions.shape
            diff = max(diff, float(np.abs(pa.arm.positions - pb.arm.positions).max()) if same else float("inf"))
        ratios = sorted(x / max(y, 1e-9) for x, y in zip(a_s, b_s))
        rows.append((action, len(seeds), f"{statistics.median(a_s):.3f} / {max(a_s):.3f}",
                     f"{statistics.median(b_s):.3f} / {max(b_s):.3f}",
                     f"{ratios[0]:.2f} / {statistics.median(ratios):.2f}", f"{diff:.3g}"))
        print_table(header, rows[-1:])
        sys.stdout.flush()
    print_table(header, rows)


def main(actions: list[str]) -> None:
    tmp = Path(tempfile.mkdtemp())
    for action in actions:
        model, anchors = learned_model(action, tmp)
        ok, plan_ms, rtf, rtf_log, failures = 0, [], [], [], []
        for seed in range(1000, 1010):
            scene = random_scene(action, seed)
            t0 = time.perf_counter()
            try:
                p = plan(model, scene, hand="floating")
            except PlanError as exc:
                failures.append(f"seed {seed}: no plan: {exc}")
                continue
            plan_ms.append((time.perf_counter() - t0) * 1000)
            ex = simulate(p)                                  # A: no log
            rtf.append(ex.run.sim_time / ex.run.wall_time)
            t1 = time.perf_counter()
            simulate(p, log=tmp / "run.mcap")                 # B: with the MCAP log
            rtf_log.append(ex.run.sim_time / (time.perf_counter() - t1))
            if ex.success:
                ok += 1
            else:
                failures.append(f"seed {seed}: {ex.difference}")
        skipped = len(anchors["observations"]["skipped"])
        print(f"{action:<14} ({INSTANTIATIONS[action]}): {ok}/10 equivalent; model from {10 - skipped} of 10 "
              f"demonstrations; plan {min(plan_ms):.2f} / {statistics.median(plan_ms):.2f} ms (min / median); "
              f"real-time factor {min(rtf):.1f} / {statistics.median(rtf):.1f} without log, "
              f"{min(rtf_log):.1f} / {statistics.median(rtf_log):.1f} with MCAP log")
        for f in failures:
            print(f"    failure {f}")


if __name__ == "__main__":
    args = sys.argv[1:]
    demos = "arm" if args[:2] == ["--hand", "arm"] else "floating"   # the arm learns from the arm's demonstrations
    if "--demos" in args:
        i = args.index("--demos")
        demos = args[i + 1]
        del args[i:i + 2]
    first = 2000
    chosen: list[int] | None = None
    if "--first-seed" in args:
        i = args.index("--first-seed")
        first = int(args[i + 1])
        del args[i:i + 2]
    if "--seeds" in args:
        i = args.index("--seeds")
        chosen = [int(x) for x in args[i + 1].split(",")]
        del args[i:i + 2]
    if args[:1] == ["--speed"]:
        rest = args[1:]
        count = int(rest[1]) if rest[:1] == ["--scenes"] else 20
        speed_table((rest[2:] if rest[:1] == ["--scenes"] else rest) or [a for a in ACTIONS if a != "hold-and-cut"],
                    chosen or list(range(first, first + count)))
    elif args[:2] == ["--hand", "arm"]:
        rest = args[2:]
        count = int(rest[1]) if rest[:1] == ["--scenes"] else 20
        arm_table((rest[2:] if rest[:1] == ["--scenes"] else rest) or list(ACTIONS),
                  chosen or list(range(first, first + count)), demos)
    elif args[:1] == ["--scenes"]:
        scenes_table(args[2:] or list(ACTIONS), chosen or list(range(first, first + int(args[1]))))
    else:
        main(args or list(ACTIONS))
