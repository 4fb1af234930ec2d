"""Time parametrisation of a joint path with `ruckig` (jerk-limited, a maintained library).

The community version of ruckig moves from one state to another (no
intermediate waypoints), so a path is timed piece by piece:
:func:`time_path` takes the joint positions at the path's points with the
times the Cartesian plan wants there (a minimum-jerk profile per segment),
sets each point's velocity and acceleration from its neighbours (finite
differences, clipped to the limits), and lets ruckig compute every piece
between two neighbouring points as a time-synchronised, jerk-limited motion
within the velocity, acceleration and jerk limits, lasting at least the
wanted time (``minimum_duration``): where the limits need longer, ruckig
takes longer, so the result never breaks them. A piece in which a joint
would leave the range between its two points (an estimated passing state
that needs a wind-up or an overshoot: the TCP would leave its straight line,
e.g. the open fingers coming back down on a released cup) is computed again
stopping at its end point, or at both. The pieces are sampled at
:data:`SAMPLE` seconds into trajectory points (position, velocity,
acceleration), as a ROS ``JointTrajectory`` carries them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .robot import PANDA, Robot, require

__all__ = ["time_path", "TimedPath", "SAMPLE", "hermite", "hermite_at"]

#: s between trajectory points
SAMPLE = 0.04
_PASSES = 4   # timings of a path at most (each with the pieces as long as the limits made them)


@dataclass
class TimedPath:
    """Trajectory points and the time each input point is reached at."""

    times: np.ndarray          # (n,)
    positions: np.ndarray      # (n, dof)
    velocities: np.ndarray
    accelerations: np.ndarray
    waypoint_times: np.ndarray  # (m,): when each input point is reached


def time_path(points: np.ndarray, wanted: Sequence[float], robot: Robot = PANDA, sample: float = SAMPLE,
              margin: float = 0.9) -> TimedPath:
    """Time the joint path ``points`` (m x dof), reached no sooner than the ``wanted`` times, within the limits.

    ``margin`` scales the robot's limits (a controller keeps a reserve).
    """
    ruckig = require("ruckig")
    points = np.asarray(points, dtype=float)
    want = np.asarray(wanted, dtype=float)
    m, dof = points.shape
    vmax = np.asarray(robot.max_velocity) * margin
    amax = np.asarray(robot.max_acceleration) * margin
    jmax = np.asarray(robot.max_jerk) * margin
    for _ in range(_PASSES):
        pieces, lasts = _pieces(ruckig, points, want, vmax, amax, jmax)
        if not np.any(lasts > np.diff(want) * 1.02 + 1e-3):
            break
        # a piece the limits made longer than wanted arrives with the velocities estimated for the shorter time
        # (a detour off the path): time the path again with the pieces as long as they had to be
        want = np.concatenate([[want[0]], want[0] + np.cumsum(np.maximum(np.diff(want), lasts))])
    starts = np.concatenate([[0.0], np.cumsum([p.duration for p in pieces])])
    total = float(starts[-1])
    n = int(np.ceil(total / sample - 1e-9)) + 1
    times = np.minimum(np.arange(n) * sample, total)
    times[-1] = total
    pos, vl, ac = np.zeros((n, dof)), np.zeros((n, dof)), np.zeros((n, dof))
    j = 0
    for i, t in enumerate(times):
        while j < len(pieces) - 1 and t > starts[j + 1]:
            j += 1
        if not pieces:
            pos[i] = points[0]
            continue
        p, v, a = pieces[j].at_time(float(t - starts[j]))
        pos[i], vl[i], ac[i] = p, v, a
    return TimedPath(times, pos, vl, ac, starts)


def _pieces(ruckig: Any, points: np.ndarray, want: np.ndarray, vmax: np.ndarray, amax: np.ndarray,
            jmax: np.ndarray) -> tuple[list[Any], np.ndarray]:
    """Ruckig's piece between each two neighbouring points, passing them with velocities and accelerations
    estimated from the ``want`` times, and how long each piece lasts."""
    m, dof = points.shape
    vel = np.zeros_like(points)
    acc = np.zeros_like(points)
    for k in range(1, m - 1):
        h0, h1 = want[k] - want[k - 1], want[k + 1] - want[k]
        if h0 <= 1e-9 or h1 <= 1e-9:
            continue
        d0, d1 = (points[k] - points[k - 1]) / h0, (points[k + 1] - points[k]) / h1
        if _at_rest(d0) or _at_rest(d1):   # a stop (a dwell, a segment's end at rest)
            continue
        # shape-preserving (Fritsch-Carlson, as PCHIP): a joint passes a point at a weighted harmonic mean of
        # its speeds before and after, and at rest where it turns, so no piece overshoots its next point even
        # when its neighbours differ much in speed (a fast piece followed by one the limits made slow)
        w0, w1 = 2 * h1 + h0, h1 + 2 * h0
        same = d0 * d1 > 0
        vel[k] = np.where(same, (w0 + w1) / np.where(same, w0 / np.where(same, d0, 1.0) + w1 / np.where(same, d1, 1.0),
                                                      1.0), 0.0)
        acc[k] = np.where(same, 2 * (d1 - d0) / (h0 + h1), 0.0)
    vel = np.clip(vel, -0.95 * vmax, 0.95 * vmax)
    acc = np.clip(acc, -0.95 * amax, 0.95 * amax)
    otg = ruckig.Ruckig(dof)
    pieces: list[Any] = [None] * (m - 1)
    k = 0
    while k < m - 1:
        traj = _piece(ruckig, otg, points, vel, acc, k, max(want[k + 1] - want[k], 0.0), vmax, amax, jmax)
        if traj is None or not _monotone(traj, points[k], points[k + 1]):
            # the estimated passing state is infeasible, or needs a wind-up or an overshoot (a joint moving back
            # against its direction: the TCP leaves the straight line): stop at the next point, else at this one too
            if np.any(vel[k + 1]) or np.any(acc[k + 1]):
                vel[k + 1], acc[k + 1] = 0.0, 0.0
                continue
            if k > 0 and (np.any(vel[k]) or np.any(acc[k])):
                vel[k], acc[k] = 0.0, 0.0
                k -= 1
                continue
            if traj is None:
                raise ValueError(f"ruckig cannot time the path between points {k} and {k + 1}")
        pieces[k] = traj
        k += 1
    return pieces, np.array([p.duration for p in pieces])


def _at_rest(speeds: np.ndarray) -> bool:
    """Whether every joint's speed is 0 (within ``np.allclose``'s default 1e-8, without its cost per call)."""
    return bool(np.all(np.abs(speeds) <= 1e-8))


#: rad a joint may move beyond the two points a piece joins (a wind-up or overshoot beyond it is a detour)
DETOUR = 0.002


def _piece(ruckig: Any, otg: Any, points: np.ndarray, vel: np.ndarray, acc: np.ndarray, k: int, least: float,
           vmax: np.ndarray, amax: np.ndarray, jmax: np.ndarray) -> Any:
    """The ruckig trajectory from point ``k`` to ``k + 1`` (their states), lasting at least ``least`` s; None if infeasible."""
    inp = ruckig.InputParameter(len(vmax))
    inp.current_position, inp.current_velocity, inp.current_acceleration = points[k], vel[k], acc[k]
    inp.target_position, inp.target_velocity, inp.target_acceleration = points[k + 1], vel[k + 1], acc[k + 1]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = vmax, amax, jmax
    inp.minimum_duration = float(least)
    traj = ruckig.Trajectory(len(vmax))
    result = otg.calculate(inp, traj)
    return traj if result in (ruckig.Result.Working, ruckig.Result.Finished) else None


def _monotone(traj: Any, a: np.ndarray, b: np.ndarray, samples: int = 12) -> bool:
    """Whether every joint stays between its positions at the piece's two ends (within :data:`DETOUR`) at
    ``samples`` evenly spaced times (the ends' are the points themselves).

    The samples are checked at once (the answer of :func:`_sampled_monotone`, one comparison instead of one per
    sample). Ruckig's own ``position_extrema`` would be exact, but ruckig 0.19 reports extrema of a piece it
    stretched to a minimum duration that its positions exceed (by 3 cm in the tests' case): not used.
    """
    lo, hi = np.minimum(a, b) - DETOUR, np.maximum(a, b) + DETOUR
    at = traj.at_time
    p = np.array([at(float(s))[0] for s in np.linspace(0.0, traj.duration, samples)[1:-1]])
    return not (np.any(p < lo) or np.any(p > hi))


def _sampled_monotone(traj: Any, a: np.ndarray, b: np.ndarray, samples: int = 12) -> bool:
    """:func:`_monotone` by sampling alone (its reference: the tests and the speed bench compare the two)."""
    lo, hi = np.minimum(a, b) - DETOUR, np.maximum(a, b) + DETOUR
    for s in np.linspace(0.0, traj.duration, samples)[1:-1]:
        p = np.asarray(traj.at_time(float(s))[0])
        if np.any(p < lo) or np.any(p > hi):
            return False
    return True


def _quintic(s: Any, h: Any, p0: Any, p1: Any, v0: Any, v1: Any, a0: Any, a1: Any) -> tuple[Any, Any]:
    """Position and velocity at the fraction ``s`` of a piece of length ``h`` between two points (velocities
    and accelerations scaled to the piece: ``v * h``, ``a * h * h``); floats or arrays alike."""
    s2, s3, s4, s5 = s * s, s ** 3, s ** 4, s ** 5
    h00 = 1 - 10 * s3 + 15 * s4 - 6 * s5
    h10 = s - 6 * s3 + 8 * s4 - 3 * s5
    h20 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5
    h01 = 10 * s3 - 15 * s4 + 6 * s5
    h11 = -4 * s3 + 7 * s4 - 3 * s5
    h21 = 0.5 * s3 - s4 + 0.5 * s5
    p = h00 * p0 + h10 * v0 + h20 * a0 + h01 * p1 + h11 * v1 + h21 * a1
    d00 = -30 * s2 + 60 * s3 - 30 * s4
    d10 = 1 - 18 * s2 + 32 * s3 - 15 * s4
    d20 = s - 4.5 * s2 + 6 * s3 - 2.5 * s4
    d11 = -12 * s2 + 28 * s3 - 15 * s4
    d21 = 1.5 * s2 - 4 * s3 + 2.5 * s4
    v = (d00 * p0 + d10 * v0 + d20 * a0 - d00 * p1 + d11 * v1 + d21 * a1) / h
    return p, v


def hermite(times: np.ndarray, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity at ``t`` by quintic Hermite interpolation of trajectory points (as ROS controllers do)."""
    if t <= times[0]:
        return pos[0].copy(), vel[0].copy()
    if t >= times[-1]:
        return pos[-1].copy(), vel[-1].copy()
    k = int(np.searchsorted(times, t, side="right")) - 1
    h = float(times[k + 1] - times[k])
    s = (t - times[k]) / h
    return _quintic(s, h, pos[k], pos[k + 1], vel[k] * h, vel[k + 1] * h, acc[k] * h * h, acc[k + 1] * h * h)


def hermite_at(times: np.ndarray, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, ts: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`hermite` at every time of ``ts`` at once (len(ts) x dof positions and velocities), the same numbers:
    the simulator's driver takes the servo references of a whole run from it instead of one call per step."""
    ts = np.asarray(ts, dtype=float)
    n, dof = len(ts), pos.shape[1]
    p_out, v_out = np.empty((n, dof)), np.empty((n, dof))
    before, after = ts <= times[0], ts >= times[-1]
    p_out[before], v_out[before] = pos[0], vel[0]
    p_out[after & ~before], v_out[after & ~before] = pos[-1], vel[-1]
    inner = ~(before | after)
    t = ts[inner]
    k = np.searchsorted(times, t, side="right") - 1
    h = times[k + 1] - times[k]
    s = ((t - times[k]) / h)[:, None]
    hh = h[:, None]
    p_out[inner], v_out[inner] = _quintic(s, hh, pos[k], pos[k + 1], vel[k] * hh, vel[k + 1] * hh,
                                          acc[k] * hh * hh, acc[k + 1] * hh * hh)
    return p_out, v_out
