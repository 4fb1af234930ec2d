"""Inverse kinematics of the arm with `mink` (MuJoCo-native differential IK, a maintained library).

:class:`ArmIK` solves for the joint positions that put the gripper's ``tcp``
site at a position with the fingers pointing down and the hand turned to a
yaw: a :class:`mink.FrameTask` on the site, a :class:`mink.PostureTask`
towards the robot's home posture (the redundant seventh degree of freedom),
:class:`mink.ConfigurationLimit` (joint ranges) and a
:class:`mink.CollisionAvoidanceLimit` keeping the hand and the forearm links
off the table. The model is the table and the arm only (objects are moved by
the plan, so they are not obstacles for the IK). Along a path each point
starts from the previous solution, so the joints move continuously.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from .robot import PANDA, Robot, kinematic_model, require
from .scene import Scene

__all__ = ["ArmIK", "IKFailure", "down_rotation", "POSITION_TOLERANCE", "ORIENTATION_TOLERANCE"]

#: m between the solved TCP and the target beyond which a target is unreachable
POSITION_TOLERANCE = 0.002
#: rad between the solved and the wanted hand orientation beyond which a target is unreachable
ORIENTATION_TOLERANCE = 0.03


class IKFailure(ValueError):
    """A TCP target the IK could not reach within the tolerances (and the joint limits)."""

    def __init__(self, target: Sequence[float] | np.ndarray, error: float, angle: float) -> None:
        super().__init__(f"the arm cannot reach {[round(float(v), 3) for v in target]} with the fingers down "
                         f"(closest: {error * 1000:.1f} mm, {math.degrees(angle):.1f} deg off)")
        self.target, self.error, self.angle = tuple(target), error, angle


def down_rotation(yaw: float) -> np.ndarray:
    """The TCP frame for fingers pointing down (z = -world z) with the hand's x turned to ``yaw`` about world z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


class ArmIK:
    """IK for one scene's arm (table and arm model); :meth:`solve` one target, warm-started from ``q``."""

    def __init__(self, scene: Scene, robot: Robot = PANDA) -> None:
        mink = require("mink")
        self.mink, self.robot = mink, robot
        self.model = kinematic_model(scene, robot)   # shared, read only: mink's Configuration has its own data
        self.configuration = mink.Configuration(self.model)
        self.qadr = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in robot.joint_names])
        self.task = mink.FrameTask(robot.tcp, "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3)
        self.posture = mink.PostureTask(self.model, cost=1e-3)
        q = np.zeros(self.model.nq)
        q[self.qadr] = robot.home
        self.posture.set_target(q)
        avoid = [self.model.geom(n).id for n in ("link5", "link6", "link7", scene.hand.id)]
        table = self.model.geom(scene.table_id).id
        self.limits = [mink.ConfigurationLimit(self.model),
                       mink.CollisionAvoidanceLimit(self.model, [(avoid, [table])],
                                                    minimum_distance_from_collisions=0.01,
                                                    collision_detection_distance=0.05)]

    def full(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """The IK model's configuration for the arm's joint positions ``q`` (fingers at 0)."""
        out = np.zeros(self.model.nq)
        out[self.qadr] = q
        return out

    def tcp(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """The TCP's position and rotation matrix at joint positions ``q``."""
        self.configuration.update(self.full(q))
        site = self.model.site(self.robot.tcp).id
        data = self.configuration.data
        return data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3).copy()

    def solve(self, position: Sequence[float] | np.ndarray, yaw: float, q: Sequence[float] | np.ndarray,
              iterations: int = 60) -> np.ndarray:
        """The joint positions that put the TCP at ``position``, fingers down, hand at ``yaw`` (:class:`IKFailure`)."""
        mink = self.mink
        target = np.asarray(position, dtype=float)
        rot = down_rotation(yaw)
        self.task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rot), target))
        self.configuration.update(self.full(q))
        dt = 0.05
        err = ang = math.inf
        for _ in range(iterations):
            vel = mink.solve_ik(self.configuration, [self.task, self.posture], dt, "daqp", damping=1e-4,
                                limits=self.limits)
            self.configuration.integrate_inplace(vel, dt)
            e = self.task.compute_error(self.configuration)
            err, ang = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
            if err < POSITION_TOLERANCE / 4 and ang < ORIENTATION_TOLERANCE / 4:
                break
        if err > POSITION_TOLERANCE or ang > ORIENTATION_TOLERANCE:
            raise IKFailure(target, err, ang)
        return self.configuration.q[self.qadr].copy()
