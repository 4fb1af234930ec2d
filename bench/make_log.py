"""Generate realistic raw MCAP logs of a hand putting one block on another.

The scene: a table, two blocks standing on it, a hand (a sphere). The hand
comes down onto block1, grasps it, lifts it off the table, carries it over
block2, sets it down on block2 and lets go, then moves away: the put-on-top
manipulation of SPEC section 5, whose SEC (with the background) is

    hand-block1   N T T T N
    block1-table  T T N N N
    block1-block2 N N N T T
    block2-table  T T T T T

Two variants:

* ``contacts``: a ``sec.ContactFrame`` stream on ``/contacts`` with contact
  flicker (a pair briefly reported touching/not touching for 1-3 frames) and
  occlusion flicker (the hand briefly missing), like a contact sensor or a
  vision tracker;
* ``poses``: ``foxglove.FrameTransform`` messages on ``/tf`` (one per entity
  and frame, world -> entity) with Gaussian position noise, plus the entity
  shapes in a ``sec.geometry`` metadata record.

* ``ros2``: one CDR ``tf2_msgs/msg/TFMessage`` per frame on ``/tf``, as a
  ROS 2 bag records it (needs ``mcap-ros2-support``).

All carry a ``sec.roles`` metadata record.

    python bench/make_log.py contacts out.mcap --frames 5000 --seed 1
    python bench/make_log.py poses out.mcap --frames 3000 --noise 0.0005
    python bench/make_log.py ros2 out.mcap --frames 1000
"""

from __future__ import annotations

import argparse
import math
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sec_format.converters.mcap_streams import LogWriter  # noqa: E402
from sec_format.converters import mcap_messages as mm  # noqa: E402
from sec_format.core.model import SEC  # noqa: E402
from sec_format.commands._common import EXIT_UNREADABLE, error_line  # noqa: E402

ENTITIES = ("hand", "block1", "block2", "table")
ROLES = {"hand": "hand", "block1": "object", "block2": "object", "table": "background"}
GEOMETRY = {
    "hand": {"shape": "sphere", "radius": 0.04},
    "block1": {"shape": "box", "size": [0.05, 0.05, 0.05]},
    "block2": {"shape": "box", "size": [0.05, 0.05, 0.05]},
    "table": {"shape": "box", "size": [1.0, 0.6, 0.04]},
}
EXPECTED_ROWS = {
    ("hand", "block1"): "NTTTN",
    ("block1", "table"): "TTNNN",
    ("block1", "block2"): "NNNTT",
    ("block2", "table"): "TTTTT",
}
#: phase boundaries as fractions of the recording
TOUCH, LIFT, CARRY, LOWER, SET, RELEASE = 0.15, 0.25, 0.40, 0.60, 0.75, 0.85
START_SEC = 1_700_000_000
H = 0.025          # half block size
R = 0.04           # hand radius
LIFT_H = 0.15      # lift height


def expected_sec() -> SEC:
    """The SEC the generated logs encode (put block1 on block2, with the table)."""
    return SEC.from_rows({f"{a},{b}": rel for (a, b), rel in EXPECTED_ROWS.items()}, nodes=ROLES)


def _lerp(a: float, b: float, u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    u = u * u * (3 - 2 * u)  # smooth start and stop
    return a + (b - a) * u


def scene(f: float) -> dict[str, tuple[float, float, float]]:
    """Noise-free entity positions at fraction ``f`` of the recording (table top at z = 0)."""
    x1, x2 = -0.2, 0.2
    b1 = (x1, 0.0, H)
    if f < TOUCH:
        hand = (x1, 0.0, _lerp(0.30, 2 * H + R, f / TOUCH))
    elif f < LIFT:
        hand = (x1, 0.0, 2 * H + R)
    elif f < SET:
        if f < CARRY:
            z, x = _lerp(H, H + LIFT_H, (f - LIFT) / (CARRY - LIFT)), x1
        elif f < LOWER:
            z, x = H + LIFT_H, _lerp(x1, x2, (f - CARRY) / (LOWER - CARRY))
        else:
            z, x = _lerp(H + LIFT_H, 3 * H, (f - LOWER) / (SET - LOWER)), x2
        b1 = (x, 0.0, z)
        hand = (x, 0.0, z + H + R)
    else:
        b1 = (x2, 0.0, 3 * H)
        up = 0.0 if f < RELEASE else (f - RELEASE) / (1 - RELEASE)
        hand = (x2, 0.0, _lerp(4 * H + R, 0.30, up))
    return {"hand": hand, "block1": b1, "block2": (x2, 0.0, H), "table": (0.0, 0.0, -0.02)}


def true_contacts(f: float) -> list[tuple[str, str]]:
    """The touching pairs at fraction ``f`` (phase boundaries of the scene)."""
    pairs = [("block2", "table")]
    if TOUCH <= f < RELEASE:
        pairs.append(("hand", "block1"))
    if f < LIFT:
        pairs.append(("block1", "table"))
    if f >= SET:
        pairs.append(("block1", "block2"))
    return pairs


def write_contact_log(path: str | Path, frames: int = 3000, seed: int = 0, rate: float = 100.0,
                      flicker: float = 0.01, occlusion: float = 0.002, topic: str = "/contacts",
                      chunk_size: int = 1 << 20) -> None:
    """A contact-stream log of ``frames`` frames at ``rate`` Hz, with flicker of 1-3 frames."""
    rng = random.Random(seed)
    step = round(1e9 / rate)
    t0 = START_SEC * 1_000_000_000
    all_pairs = [(a, b) for i, a in enumerate(ENTITIES) for b in ENTITIES[i + 1:]]
    flick: dict[tuple[str, str], int] = {}   # pair -> frames of flipped reading left
    hidden = 0
    with LogWriter(path, chunk_size=chunk_size) as log:
        log.roles(ROLES)
        ch = log.channel(topic, mm.CONTACT_FRAME)
        for k in range(frames):
            f = k / max(frames - 1, 1)
            touching = set(true_contacts(f))
            if rng.random() < flicker:
                flick[rng.choice(all_pairs)] = rng.randint(1, 3)
            for p in list(flick):
                touching ^= {p}
                flick[p] -= 1
                if flick[p] == 0:
                    del flick[p]
            if hidden == 0 and rng.random() < occlusion:
                hidden = rng.randint(1, 2)
            present = list(ENTITIES)
            if hidden:
                hidden -= 1
                present.remove("hand")
                touching = {p for p in touching if "hand" not in p}
            log.contact(ch, t0 + k * step, present, sorted(touching))


def write_pose_log(path: str | Path, frames: int = 3000, seed: int = 0, rate: float = 100.0,
                   noise: float = 0.0005, topic: str = "/tf", chunk_size: int = 1 << 20) -> None:
    """A pose-stream log: world -> entity FrameTransforms with Gaussian noise of ``noise`` metres."""
    rng = random.Random(seed)
    step = round(1e9 / rate)
    t0 = START_SEC * 1_000_000_000
    with LogWriter(path, chunk_size=chunk_size) as log:
        log.roles(ROLES)
        log.geometry(GEOMETRY)
        ch = log.channel(topic, mm.FRAME_TRANSFORM)
        for k in range(frames):
            f = k / max(frames - 1, 1)
            t = t0 + k * step
            for name, (x, y, z) in scene(f).items():
                if name != "table":
                    x, y, z = x + rng.gauss(0, noise), y + rng.gauss(0, noise), z + rng.gauss(0, noise)
                yaw = 0.0 if name in ("hand", "table") else rng.gauss(0, 0.002)
                log.transform(ch, t, "world", name, (x, y, z), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))


#: the ros2msg definition of tf2_msgs/msg/TFMessage with its dependencies, as ROS 2 bags embed it
TF_MSGDEF = """geometry_msgs/TransformStamped[] transforms
================================================================================
MSG: geometry_msgs/TransformStamped
std_msgs/Header header
string child_frame_id
Transform transform
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Transform
Vector3 translation
Quaternion rotation
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1
"""


def write_ros2_log(path: str | Path, frames: int = 1000, seed: int = 0, rate: float = 100.0,
                   noise: float = 0.0005, topic: str = "/tf") -> None:
    """A ROS 2 style log: one CDR tf2_msgs/msg/TFMessage per frame (needs mcap-ros2-support)."""
    import json

    from mcap_ros2.writer import Writer

    rng = random.Random(seed)
    step = round(1e9 / rate)
    t0 = START_SEC * 1_000_000_000
    with open(path, "wb") as f:
        w = Writer(f)
        schema = w.register_msgdef("tf2_msgs/msg/TFMessage", TF_MSGDEF)
        w.add_metadata("sec.roles", dict(ROLES))
        w.add_metadata("sec.geometry", {k: json.dumps(v) for k, v in GEOMETRY.items()})
        for k in range(frames):
            f_ = k / max(frames - 1, 1)
            t = t0 + k * step
            transforms = []
            for name, (x, y, z) in scene(f_).items():
                if name != "table":
                    x, y, z = x + rng.gauss(0, noise), y + rng.gauss(0, noise), z + rng.gauss(0, noise)
                transforms.append({"header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": "world"},
                                   "child_frame_id": name,
                                   "transform": {"translation": {"x": x, "y": y, "z": z},
                                                 "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}})
            w.write_message(topic, schema, {"transforms": transforms}, log_time=t, publish_time=t)
        w.finish()


def _have_ros2() -> bool:
    """Whether mcap-ros2-support (an optional package) can be imported."""
    try:
        import mcap_ros2.writer  # noqa: F401
    except ImportError:
        return False
    return True


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("variant", choices=["contacts", "poses", "ros2"])
    ap.add_argument("output")
    ap.add_argument("--frames", type=int, default=3000, help="number of frames (default 3000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rate", type=float, default=100.0, help="frames per second (default 100)")
    ap.add_argument("--flicker", type=float, default=0.01, help="contacts: chance per frame of a flicker")
    ap.add_argument("--noise", type=float, default=0.0005, help="poses: position noise (m, std dev)")
    args = ap.parse_args(argv)
    if args.variant == "ros2" and not _have_ros2():
        # the one error-line form, no traceback; the same code as sec extract's for the missing decoder
        error_line("the ros2 variant needs the mcap-ros2-support package (pip install mcap-ros2-support)",
                   "missing-dependency", file=args.output)
        raise SystemExit(EXIT_UNREADABLE)
    if args.variant == "contacts":
        write_contact_log(args.output, args.frames, args.seed, args.rate, args.flicker)
    elif args.variant == "poses":
        write_pose_log(args.output, args.frames, args.seed, args.rate, args.noise)
    else:
        write_ros2_log(args.output, args.frames, args.seed, args.rate, args.noise)
    print(f"wrote {args.output}: {args.frames} frames ({args.variant})")


if __name__ == "__main__":
    main()
