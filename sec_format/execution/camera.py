"""Recordings in a camera's frame (MANIAC): the table's up direction, and the poses turned so that z is up.

A depth camera gives positions in metres in its own frame: z along the view
(depth), y down the image. The spatial anchors (:mod:`.anchors`) take z as up
and x-y as the table plane, so in that frame a lift is learned as a change of
depth and a displacement on the table as a partly vertical one. The objects
standing on the table at a recording's first key event have their centres in a
plane parallel to the table (each a half height above it): :func:`table_up`
fits that plane and takes its normal, turned towards the camera (which looks
down on the table), as up. :func:`level` turns every position of a recording
by the rotation that takes up to +z and the camera's x into the table plane.
Distances, heights and poses relative to an object carry over; where the
camera stood round the table (the frame's azimuth) does not, so a learned
direction in the table plane is relative to the camera's x, not to the scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from ..core.model import SEC

__all__ = ["TableUp", "table_up", "level", "level_all", "up_rotation", "MIN_OBJECTS", "MAX_FLATNESS", "AGREE_DEG",
           "LEVEL_KEY"]

#: objects with a position at the first key event the plane fit needs at least (three span a plane; a fourth
#: shows whether they lie in one)
MIN_OBJECTS = 4
#: the largest ratio of the plane's thickness to its width (smallest to middle singular value of the centred
#: positions) for which the objects are taken to stand on one table
MAX_FLATNESS = 0.5
#: degrees within which a recording's own up must agree with the recordings' common one to be used
AGREE_DEG = 20.0
#: the SEC ``meta`` key that records how a recording was levelled
LEVEL_KEY = "levelled"


@dataclass(frozen=True)
class TableUp:
    """The table's up direction in a recording's frame, and the evidence for it."""

    up: tuple[float, float, float]
    objects: int           # the objects whose positions the plane goes through
    flatness: float        # thickness / width of their spread (0: exactly one plane)

    @property
    def tilt(self) -> float:
        """Degrees between up and the frame's -z (the camera's view axis turned back): the camera's pitch."""
        return math.degrees(math.acos(max(-1.0, min(1.0, -self.up[2]))))


def _object_positions(sec: SEC) -> list[np.ndarray]:
    """Positions (metres) of the nodes other than hands at the first key event that has any."""
    hands = {n.id for n in sec.nodes if n.role == "hand" or (n.label or "").lower() == "hand"}
    for k in range(sec.n_events):
        found = [np.asarray(a.pose.position, dtype=float) for a in sec.annotations_at(k)
                 if a.node is not None and a.node not in hands and a.pose is not None and a.pose.position is not None]
        if found:
            return found
    return []


def _units(sec: SEC) -> set[str | None]:
    """The position units the pose annotations of ``sec`` name (None: not named, metres)."""
    return {(a.extra or {}).get("position_units") for a in sec.annotations if a.pose is not None}


def table_up(sec: SEC) -> TableUp:
    """The up direction of the table ``sec`` was recorded on (:class:`ValueError` saying why it cannot be told)."""
    units = _units(sec)
    if units - {None, "m"}:
        raise ValueError(f"its positions are in {', '.join(sorted(map(str, units - {None, 'm'})))}, not metres")
    pts = _object_positions(sec)
    if len(pts) < MIN_OBJECTS:
        raise ValueError(f"{len(pts)} objects have a position at its first key event: the table plane needs "
                         f"{MIN_OBJECTS}")
    p = np.array(pts)
    centre = p.mean(axis=0)
    _, s, vt = np.linalg.svd(p - centre)
    flatness = float(s[2] / s[1]) if s[1] > 0 else math.inf
    if flatness > MAX_FLATNESS:
        raise ValueError(f"its objects at the first key event do not lie in one plane (thickness / width "
                         f"{flatness:.2f} > {MAX_FLATNESS})")
    normal = vt[2]
    if float(normal @ centre) > 0:   # towards the camera at the origin: it looks down on the table
        normal = -normal
    return TableUp((float(normal[0]), float(normal[1]), float(normal[2])), len(pts), flatness)


def up_rotation(up: Sequence[float]) -> np.ndarray:
    """The rotation (rows: the new x, y, z in the old frame) that takes ``up`` to +z and the old x into the
    plane normal to it (the old y where x is along up)."""
    z = np.asarray(up, dtype=float)
    z = z / np.linalg.norm(z)
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    return np.array([x, np.cross(z, x), z])


def _turn_quaternion(r: np.ndarray, q: Sequence[float]) -> tuple[float, float, float, float]:
    """The orientation (x, y, z, w) ``q`` seen in the frame ``r`` turns to."""
    from .scene import rotation_matrix

    m = r @ rotation_matrix(tuple(q))   # type: ignore[arg-type]
    w = math.sqrt(max(0.0, 1 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    if w > 1e-6:
        return ((m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w), (m[1, 0] - m[0, 1]) / (4 * w), w)
    i = int(np.argmax(np.diag(m)))
    j, k = (i + 1) % 3, (i + 2) % 3
    v = [0.0, 0.0, 0.0]
    v[i] = math.sqrt(max(0.0, 1 + m[i, i] - m[j, j] - m[k, k])) / 2
    v[j] = (m[j, i] + m[i, j]) / (4 * v[i])
    v[k] = (m[k, i] + m[i, k]) / (4 * v[i])
    return (v[0], v[1], v[2], (m[k, j] - m[j, k]) / (4 * v[i]))


def level(sec: SEC, up: Sequence[float] | None = None) -> SEC:
    """``sec`` with every pose turned so that the table's up is +z (``up`` given, else :func:`table_up`).

    The positions keep their metres and their origin (the camera); ``meta["levelled"]`` records the up
    direction used and, when it was estimated, the evidence (objects, flatness)."""
    found = table_up(sec) if up is None else None
    u = found.up if found is not None else tuple(float(v) for v in up)  # type: ignore[union-attr]
    if not all(math.isfinite(v) for v in u) or float(np.linalg.norm(u)) < 1e-9:
        raise ValueError(f"the up direction {list(u)} is not a direction")
    r = up_rotation(u)
    anns = []
    for a in sec.annotations:
        if a.pose is None or a.pose.position is None:
            anns.append(a)
            continue
        pos = tuple(float(v) for v in r @ np.asarray(a.pose.position, dtype=float))
        ori = _turn_quaternion(r, a.pose.orientation) if a.pose.orientation is not None else None
        anns.append(replace(a, pose=replace(a.pose, position=pos, orientation=ori)))  # type: ignore[arg-type]
    unit = np.asarray(u, dtype=float) / float(np.linalg.norm(u))
    record = {"up": [round(float(v), 6) for v in unit], "estimated": found is not None}
    if found is not None:
        record.update(objects=found.objects, flatness=round(found.flatness, 4), tilt_deg=round(found.tilt, 2))
    return sec.replace(annotations=anns, meta={**sec.meta, LEVEL_KEY: record})




def level_all(secs: Sequence[SEC], up: Sequence[float] | None = None,
              measured: Sequence[SEC] | None = None) -> tuple[list[SEC], list[str]]:
    """The recordings levelled (:func:`level`), and a note per recording whose own up was not used.

    With ``up`` given, every recording is turned by it. Else the recordings are
    taken to come from one camera set-up (MANIAC: one RGB-D camera over the
    table): each one's table plane is fitted (:func:`table_up`, on
    ``measured[i]`` where given: the recording as read, before cleaning drops
    nodes), their common up is the mean of those estimates (again without those
    more than :data:`AGREE_DEG` off the first mean), and a recording whose own
    estimate cannot be made (too few objects, not in one plane) or is more than
    :data:`AGREE_DEG` off the common one (four objects that do not span the
    table) is turned by the common up instead. Recordings in image pixels are
    left as they are (the anchors leave them out).
    """
    if up is not None:
        return [level(s, up) for s in secs], []
    own: list[TableUp | None] = []
    reasons: list[str] = []
    for s in (measured if measured is not None else secs):
        try:
            own.append(table_up(s))
            reasons.append("")
        except ValueError as exc:
            own.append(None)
            reasons.append(str(exc))
    found = [np.asarray(t.up) for t in own if t is not None]
    if not found:
        raise ValueError("no recording gives the table's up direction: " + "; ".join(sorted(set(reasons))))
    common = np.sum(found, axis=0)
    common /= np.linalg.norm(common)
    agree = [u for u in found if float(u @ common) >= math.cos(math.radians(AGREE_DEG))]
    if agree:   # once more without the estimates far off the first mean (a wrong plane would pull it)
        common = np.sum(agree, axis=0)
        common /= np.linalg.norm(common)
    out: list[SEC] = []
    notes: list[str] = []
    for s, t, why in zip(secs, own, reasons):
        if _units(s) - {None, "m"}:   # image pixels: nothing to level (the anchors leave them out, saying so)
            out.append(s)
            continue
        off = math.degrees(math.acos(float(np.clip(np.asarray(t.up) @ common, -1.0, 1.0)))) if t is not None else None
        if t is not None and off is not None and off <= AGREE_DEG:
            done = level(s, t.up)
            out.append(done.replace(meta={**done.meta, LEVEL_KEY: {**done.meta[LEVEL_KEY], "estimated": True,
                                                                   "objects": t.objects,
                                                                   "flatness": round(t.flatness, 4),
                                                                   "tilt_deg": round(t.tilt, 2)}}))
            continue
        note = (f"{why}: turned by the recordings' common up" if t is None else
                f"its table plane is {off:.0f} deg off the recordings' common up: turned by the common up")
        done = level(s, tuple(common))
        out.append(done.replace(meta={**done.meta, LEVEL_KEY: {**done.meta[LEVEL_KEY], "common": True}}))
        notes.append(f"{s.id or 'recording'}: {note}")
    return out, notes
