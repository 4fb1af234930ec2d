"""A model taught by demonstrations: run them in the simulator, read the logs back, learn, add the anchors.

What ``sec demonstrate`` then ``sec learn --anchors`` do, in one call, for the
benches and the tests that need a model of an action (and for a user who wants
one without the files in between): the demonstrations are written as MCAP logs
into ``folder`` and read back as observations, so the model is learned from the
same files a user would learn it from.
"""

from __future__ import annotations

from pathlib import Path

from ..converters.pose_log import read_observation
from ..core.model import SEC
from ..recognition.learning import learn
from .anchors import spatial_anchors
from .arm_demonstrations import ARM_ACTIONS, arm_demonstration
from .demonstrations import INSTANTIATIONS, demonstration
from .mujoco_sim import RunResult, run_motions

__all__ = ["demonstrated_model", "record_demonstration", "default_hand"]


def default_hand(action: str, hand: str | None = None) -> str:
    """``hand``, or when None the arm for the actions it demonstrates (:data:`~.arm_demonstrations.ARM_ACTIONS`)
    and the floating palm for the others (tool use, two hands)."""
    return hand if hand is not None else "arm" if action in ARM_ACTIONS else "floating"


def record_demonstration(action: str, seed: int, log: str | Path, hand: str | None = None) -> RunResult:
    """Run the demonstration of ``action`` (seeded) and write it as an MCAP log: ``sec demonstrate``.

    ``hand="arm"`` (the default for the actions the arm does, :func:`default_hand`): recorded with the arm
    under its own via-point generator; ``"floating"``: the scripted demonstration with the floating palm.
    """
    log = Path(log)
    if default_hand(action, hand) == "arm":
        scene, motions, trajectory = arm_demonstration(action, seed)
        return run_motions(scene, motions, log=log, name=log.stem, arm=trajectory.driver(scene))
    scene, motions = demonstration(action, seed)
    return run_motions(scene, motions, log=log, name=log.stem)


def demonstrated_model(action: str, folder: str | Path, count: int = 10, hand: str | None = None,
                       seeds: range | None = None, label: str | None = None) -> SEC:
    """The model of ``action`` learned from ``count`` demonstrations (seeds 0..count-1), anchors in its meta.

    ``hand`` as for :func:`record_demonstration`; ``label`` is the model's (default: the action's name).
    """
    folder = Path(folder)
    hand = default_hand(action, hand)
    observations = []
    for seed in seeds if seeds is not None else range(count):
        log = folder / f"{action}-{seed}-{hand}.mcap"
        record_demonstration(action, seed, log, hand)
        observations.append(read_observation(log))
    model = learn(observations, label=label or action)
    anchors = spatial_anchors(model, observations, INSTANTIATIONS[action])
    return model.replace(meta={**model.meta, "spatial_anchors": anchors})
