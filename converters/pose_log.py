"""Poses at the key events of a SEC extracted from an MCAP log, as pose annotations.

``sec extract`` turns a log into the SEC (contacts, key events); the poses the
log carries on its ``foxglove.FrameTransforms`` / ``foxglove.FrameTransform``
channels are what spatial anchors need. :func:`read_observation` does both:
the SEC, a pose annotation per entity at each key event (the last pose at or
before the key event's time, in the log's root frame) and the object labels
of the ``sec.scene`` metadata record the simulator writes.
"""

from __future__ import annotations

import bisect
import json
import os
from typing import Any

from ..errors import Location, ReadError
from ..model import SEC, Annotation, Pose
from . import mcap_messages as mm

__all__ = ["read_observation", "with_poses"]


def _transforms(path: str) -> dict[str, tuple[list[int], list[tuple[tuple[float, ...], tuple[float, ...]]]]]:
    """child frame -> (times, [(translation, rotation)]) of every world-parented transform in the log."""
    from mcap.reader import make_reader

    out: dict[str, tuple[list[int], list[tuple[tuple[float, ...], tuple[float, ...]]]]] = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages():
            if schema is None or schema.name not in (mm.FRAME_TRANSFORMS, mm.FRAME_TRANSFORM):
                continue
            try:
                d = mm.decode(message.data)
                items = d["transforms"] if schema.name == mm.FRAME_TRANSFORMS else [d]
                for j, x in enumerate(items):
                    t, parent, child, pos, q = mm.frame_transform(x, f"transforms[{j}]")
                    ts, ps = out.setdefault(child, ([], []))
                    ts.append(t)
                    ps.append((pos, q))
            except (mm.BadMessage, KeyError, TypeError) as exc:
                raise ReadError(f"bad pose message on {channel.topic!r}: {exc}",
                                Location(file=path, record=f"message at log time {message.log_time}"), "bad-message") from None
    return out


def with_poses(sec: SEC, path: str | os.PathLike[str]) -> SEC:
    """``sec`` with a pose annotation for every node with transforms at each key event (times from the log start)."""
    name = str(path)
    tf = _transforms(name)
    start = sec.meta.get("source", {}).get("start")
    t0 = start["sec"] * 1_000_000_000 + start["nsec"] if isinstance(start, dict) else 0
    anns = list(sec.annotations)
    for k, ev in enumerate(sec.events):
        if ev.time is None:
            continue
        t = t0 + round(ev.time * 1_000_000_000)
        for node in sec.node_ids:
            if node not in tf:
                continue
            ts, ps = tf[node]
            i = bisect.bisect_right(ts, t) - 1
            if i < 0:
                continue
            pos, q = ps[i]
            anns.append(Annotation(k, node, pose=Pose(tuple(pos), tuple(q))))  # type: ignore[arg-type]
    return sec.replace(annotations=anns)


def _scene_labels(path: str) -> dict[str, str]:
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as fh:
            for m in make_reader(fh).iter_metadata():
                if m.name == "sec.scene":
                    scene = json.loads(m.metadata["scene"])
                    return {o["id"]: o["label"] for o in scene.get("objects", []) if "label" in o}
    except Exception:  # noqa: BLE001 - labels are optional: without them roles bind by id
        return {}
    return {}


def read_observation(path: str | os.PathLike[str], **options: Any) -> SEC:
    """The SEC of a raw MCAP log with the poses at its key events and the scene's object labels."""
    from .mcap_extract import extract

    name = str(path)
    sec = extract(name, **options)
    labels = _scene_labels(name)
    if labels:
        sec = sec.replace(nodes=[n._replace(label=labels.get(n.id, n.label)) for n in sec.nodes])
    return with_poses(sec, name)
