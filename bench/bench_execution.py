"""Execution figures (issue 12): Fig. 11 reproduced per goal category, plan time and simulation speed.

For each action: 10 scripted MuJoCo demonstrations (seeds 0-9) -> learned model
with spatial anchors -> plans for 10 new seeded scenes (seeds 1000-1009, random
positions and orientations) -> MuJoCo runs; prints successes and every failure
with where the executed SEC first differs. Timings: planning per scene (ms;
min and median over the scenes), and the simulation's real-time factor
(simulated seconds / wall seconds on this core) with and without the MCAP log,
alternating the two sides over the rounds.

    python bench/bench_execution.py [ACTION ...]
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

from sec_format.execution.anchors import spatial_anchors
from sec_format.execution.mujoco_sim import run_motions, simulate
from sec_format.converters.pose_log import read_observation
from sec_format.execution.demonstrations import ACTIONS, INSTANTIATIONS, demonstration, random_scene
from sec_format.recognition.learning import learn
from sec_format.execution.planning import PlanError, plan


def main(actions: list[str]) -> None:
    tmp = Path(tempfile.mkdtemp())
    for action in actions:
        obs = []
        for seed in range(10):
            scene, motions = demonstration(action, seed)
            log = tmp / f"{action}-{seed}.mcap"
            run_motions(scene, motions, log=log, name=log.stem)
            obs.append(read_observation(log))
        model = learn(obs, label=action)
        anchors = spatial_anchors(model, obs, INSTANTIATIONS[action])
        model = model.replace(meta={**model.meta, "spatial_anchors": anchors})
        ok, plan_ms, rtf, rtf_log, failures = 0, [], [], [], []
        for seed in range(1000, 1010):
            scene = random_scene(action, seed)
            t0 = time.perf_counter()
            try:
                p = plan(model, scene)
            except PlanError as exc:
                failures.append(f"seed {seed}: no plan: {exc}")
                continue
            plan_ms.append((time.perf_counter() - t0) * 1000)
            ex = simulate(p)                                  # A: no log
            rtf.append(ex.run.sim_time / ex.run.wall_time)
            t1 = time.perf_counter()
            simulate(p, log=tmp / "run.mcap")                 # B: with the MCAP log
            rtf_log.append(ex.run.sim_time / (time.perf_counter() - t1))
            if ex.equivalent:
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
    main(sys.argv[1:] or list(ACTIONS))
