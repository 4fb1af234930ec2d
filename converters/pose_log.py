"""Poses at the key events of a SEC extracted from an MCAP log, as pose annotations.

``sec extract`` turns a log into the SEC (contacts, key events); the poses the
log carries on its ``foxglove.FrameTransforms`` / ``foxglove.FrameTransform``
channels are what spatial anchors need. :func:`read_observation` does both:
the SEC, a pose annotation per entity at each key event (the last pose at or
before the key event's time, in the log's root frame) and the object labels
of the ``sec.scene`` metadata record the simulator writes.
"""

from __future__ import annotations

import json
import os
from typing import Any

from ..core.errors import Location, ReadError
from ..core.model import SEC, Annotation, Pose
from . import mcap_messages as mm

__all__ = ["read_observation", "with_poses"]


def _poses_at(path: str, times: list[int], window: int = 100_000_000) -> list[dict[str, tuple[tuple[float, ...], tuple[float, ...]]]]:
    """Per time: child frame -> (translation, rotation) of its last transform in the ``window`` ns before it.

    The log's message index takes the reader straight to each window, so only a
    few messages per key event are decoded, however long the log.
    """
    from mcap.reader import make_reader

    out = []
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        for t in times:
            latest: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {}
            try:
                messages = reader.iter_messages(starting_at=max(0, t - window), ending_at=t, log_time_order=True)
            except TypeError:  # mcap < 1.5 names the bounds start_time / end_time (exclusive)
                messages = reader.iter_messages(start_time=max(0, t - window), end_time=t + 1, log_time_order=True)
            for schema, channel, message in messages:
                if schema is None or schema.name not in (mm.FRAME_TRANSFORMS, mm.FRAME_TRANSFORM):
                    continue
                try:
                    d = mm.decode(message.data)
                    items = d["transforms"] if schema.name == mm.FRAME_TRANSFORMS else [d]
                    for j, x in enumerate(items):
                        stamp, parent, child, pos, q = mm.frame_transform(x, f"transforms[{j}]")
                        if stamp <= t:
                            latest[child] = (pos, q)
                except (mm.BadMessage, KeyError, TypeError) as exc:
                    raise ReadError(f"bad pose message on {channel.topic!r}: {exc}",
                                    Location(file=path, record=f"message at log time {message.log_time}"),
                                    "bad-message") from None
            out.append(latest)
    return out


def with_poses(sec: SEC, path: str | os.PathLike[str]) -> SEC:
    """``sec`` with a pose annotation for every node with a transform at each key event (times from the log start)."""
    name = str(path)
    start = sec.meta.get("source", {}).get("start")
    t0 = start["sec"] * 1_000_000_000 + start["nsec"] if isinstance(start, dict) else 0
    timed = [(k, t0 + round(ev.time * 1_000_000_000)) for k, ev in enumerate(sec.events) if ev.time is not None]
    anns = list(sec.annotations)
    for (k, _), poses in zip(timed, _poses_at(name, [t for _, t in timed])):
        for node in sec.node_ids:
            if node in poses:
                pos, q = poses[node]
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


def _has_topic(path: str, topic: str) -> bool:
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as fh:
            summary = make_reader(fh).get_summary()
    except Exception:  # noqa: BLE001 - no summary: let extract read (and report) the whole log
        return False
    return summary is not None and any(c.topic == topic for c in summary.channels.values())


def read_observation(path: str | os.PathLike[str], **options: Any) -> SEC:
    """The SEC of a raw MCAP log with the poses at its key events and the scene's object labels."""
    from .mcap_extract import extract

    name = str(path)
    if "geometry" not in options and _has_topic(name, options.get("topic", "/contacts")):
        options["geometry"] = {}  # the contact stream is the source: no need to test the poses for contact
    sec = extract(name, **options)
    labels = _scene_labels(name)
    if labels:
        sec = sec.replace(nodes=[n._replace(label=labels.get(n.id, n.label)) for n in sec.nodes])
    return with_poses(sec, name)
