"""Table-top scenes for planning and simulation (``schemas/scene.schema.json``).

A scene is the table (the background node, its top at z = 0), the hand's start
pose and rigid objects (boxes, upright cylinders, covers) with labels, sizes
and poses. :func:`load_scene` checks a scene against its schema and then for
what a schema cannot say (unit quaternions, objects that interpenetrate,
objects off the table), collecting every problem as a located
:class:`~sec_format.core.errors.Diagnostic`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

from ..core.errors import Diagnostic, Location, ReadError, Severity

__all__ = ["SceneObject", "Hand", "Scene", "load_scene", "read_json", "scene_from_dict", "iter_scene_errors",
           "iter_number_errors", "initial_relation", "hidden_objects", "CONTACT_TOLERANCE", "SPLIT_GAP", "SPLIT_DEPTH", "split_halves",
           "yaw_quaternion", "quaternion_yaw", "rotation_matrix"]

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

#: interpenetration (m) beyond which two objects overlap; resting contacts are closer than this to 0
OVERLAP_TOLERANCE = 0.002


def yaw_quaternion(yaw: float) -> Quat:
    """The unit quaternion (x, y, z, w) of a rotation by ``yaw`` radians about z."""
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def quaternion_yaw(q: Sequence[float]) -> float:
    """The rotation about z of a quaternion (x, y, z, w), in radians."""
    x, y, z, w = q
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def rotation_matrix(q: Sequence[float]) -> np.ndarray:
    """The 3x3 rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)


def _corners(half: np.ndarray, position: Sequence[float], orientation: Sequence[float]) -> np.ndarray:
    """The 8 corners (8 x 3) of a box of half sizes ``half`` at a pose."""
    return np.asarray(position) + (_SIGNS * half) @ rotation_matrix(orientation).T


@dataclass(frozen=True)
class SceneObject:
    """A rigid object on the table: shape, bounding-box size, pose, mass and friction."""

    id: str
    shape: str
    size: Vec3
    position: Vec3
    orientation: Quat = (0.0, 0.0, 0.0, 1.0)
    label: str | None = None
    mass: float = 0.1
    friction: float = 0.6
    wall: float = 0.005
    #: a tool the hand grasps to use on another object (its SEC node has the role ``tool``)
    tool: bool = False
    #: the id of the second half when the object can be cut (see :data:`SPLIT_GAP`)
    piece: str | None = None

    @property
    def half(self) -> np.ndarray:
        return np.asarray(self.size) / 2

    @property
    def yaw(self) -> float:
        return quaternion_yaw(self.orientation)

    def corners(self) -> np.ndarray:
        """The 8 corners of the bounding box in the scene frame (8 x 3)."""
        return _corners(self.half, self.position, self.orientation)

    def extent_along(self, direction: np.ndarray) -> float:
        """Half the width of the object along a unit direction (its support function)."""
        r = rotation_matrix(self.orientation)
        return float(np.abs(r.T @ direction) @ self.half)

    @property
    def bottom(self) -> float:
        return float(self.corners()[:, 2].min())

    @property
    def top(self) -> float:
        return float(self.corners()[:, 2].max())

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"id": self.id}
        if self.label is not None:
            d["label"] = self.label
        d.update(shape=self.shape, size=list(self.size), position=list(self.position),
                 orientation=list(self.orientation), mass=self.mass, friction=self.friction)
        if self.shape in ("cover", "container"):
            d["wall"] = self.wall
        if self.tool:
            d["tool"] = True
        if self.piece is not None:
            d["piece"] = self.piece
        return d


@dataclass(frozen=True)
class Hand:
    """The hand: a flat palm (thin along its x axis), its start position, speed and optional reach."""

    position: Vec3
    id: str = "hand"
    size: Vec3 = (0.02, 0.06, 0.04)
    base: Vec3 | None = None
    reach: float | None = None
    speed: float = 0.25

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"id": self.id, "position": list(self.position), "size": list(self.size), "speed": self.speed}
        if self.base is not None:
            d["base"] = list(self.base)
        if self.reach is not None:
            d["reach"] = self.reach
        return d


@dataclass(frozen=True)
class Scene:
    """Table, hand and objects. ``table_id`` names the background node."""

    objects: tuple[SceneObject, ...]
    hand: Hand
    table_size: tuple[float, float] = (1.2, 0.8)
    table_id: str = "table"
    table_label: str | None = None
    table_friction: float = 0.6
    id: str | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)
    #: a second floating hand (bimanual actions: one hand holds, the other uses a tool), or None
    second_hand: Hand | None = None

    @property
    def hands(self) -> tuple[Hand, ...]:
        """The scene's hands: the hand, then the second hand if there is one."""
        return (self.hand,) if self.second_hand is None else (self.hand, self.second_hand)

    def hand_of(self, hand_id: str | None) -> Hand:
        """The hand called ``hand_id`` (None: the scene's hand); KeyError if the scene has none of that name."""
        for h in self.hands:
            if hand_id is None or h.id == hand_id:
                return h
        raise KeyError(f"the scene has no hand {hand_id!r} (hands: {', '.join(h.id for h in self.hands)})")

    def object(self, object_id: str) -> SceneObject:
        for o in self.objects:
            if o.id == object_id:
                return o
        raise KeyError(f"the scene has no object {object_id!r} (objects: {', '.join(o.id for o in self.objects)})")

    @property
    def object_ids(self) -> tuple[str, ...]:
        return tuple(o.id for o in self.objects)

    def with_object(self, obj: SceneObject) -> "Scene":
        return replace(self, objects=tuple(obj if o.id == obj.id else o for o in self.objects))

    def reachable(self, point: Sequence[float], hand: str | None = None) -> bool:
        """Whether the hand (or the hand called ``hand``) can reach ``point`` (inside its reach sphere, over the table)."""
        hx, hy = self.table_size[0] / 2, self.table_size[1] / 2
        if abs(point[0]) > hx or abs(point[1]) > hy:
            return False
        h = self.hand_of(hand)
        if h.base is not None and h.reach is not None:
            return float(np.linalg.norm(np.asarray(point) - np.asarray(h.base))) <= h.reach
        return True

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"format": "sec-scene", "version": "1.0"}
        if self.id is not None:
            d["id"] = self.id
        table: dict[str, Any] = {"id": self.table_id, "size": list(self.table_size), "friction": self.table_friction}
        if self.table_label is not None:
            table["label"] = self.table_label
        d["table"] = table
        d["hand"] = self.hand.to_dict()
        if self.second_hand is not None:
            d["second_hand"] = self.second_hand.to_dict()
        d["objects"] = [o.to_dict() for o in self.objects]
        return d


def _floats(v: Sequence[Any]) -> tuple[float, ...]:
    return tuple(float(x) for x in v)


def _footprint(o: SceneObject) -> np.ndarray:
    """The object's footprint on the table as a convex polygon (corners of the rotated box, 4 x 2)."""
    c = o.corners()
    pts = c[:, :2]
    centre = pts.mean(axis=0)
    ang = np.arctan2(pts[:, 1] - centre[1], pts[:, 0] - centre[0])
    order = np.argsort(ang)
    return pts[order][::2] if len(pts) == 8 else pts[order]


def penetration(a: SceneObject, b: SceneObject) -> float:
    """How deep two objects' bounding boxes interpenetrate (m, 0 when apart), by separating axes.

    Axes: the three face normals of each box and their nine cross products;
    the penetration is the least overlap over them. Covers count by their
    walls: an object inside a cover's cavity does not overlap it.
    """
    ra, rb = rotation_matrix(a.orientation), rotation_matrix(b.orientation)
    axes = [ra[:, i] for i in range(3)] + [rb[:, i] for i in range(3)]
    axes += [np.cross(ra[:, i], rb[:, j]) for i in range(3) for j in range(3)]
    d = np.asarray(b.position) - np.asarray(a.position)
    best = math.inf
    for ax in axes:
        n = float(np.linalg.norm(ax))
        if n < 1e-9:
            continue
        ax = ax / n
        overlap = a.extent_along(ax) + b.extent_along(ax) - abs(float(d @ ax))
        if overlap <= 0:
            return 0.0
        best = min(best, overlap)
    for outer, inner in ((a, b), (b, a)):
        if outer.shape in ("cover", "container") and _inside_cavity(outer, inner):
            return 0.0
    return best


def _inside_cavity(cover: SceneObject, obj: SceneObject, cover_pose: Sequence[float] | None = None,
                   obj_pose: Sequence[float] | None = None) -> bool:
    """Whether ``obj`` fits inside the cavity of an upright ``cover`` (all its corners within the inner box).

    A container's cavity is open at the top: above its bottom plate, within its walls. ``cover_pose`` and
    ``obj_pose`` (x y z and quaternion x y z w), when given, stand for the objects' own poses: the simulator
    asks at every step without building moved copies of the objects.
    """
    cpos, cq = (cover.position, cover.orientation) if cover_pose is None else (cover_pose[:3], cover_pose[3:])
    opos, oq = (obj.position, obj.orientation) if obj_pose is None else (obj_pose[:3], obj_pose[3:])
    r = rotation_matrix(cq)
    local = (_corners(obj.half, opos, oq) - np.asarray(cpos)) @ r
    inner = cover.half - np.array([cover.wall, cover.wall, 0.0])
    top_inner = cover.half[2] - cover.wall
    within = bool(np.all(np.abs(local[:, 0]) <= inner[0] + 1e-9) and np.all(np.abs(local[:, 1]) <= inner[1] + 1e-9))
    if cover.shape == "container":
        return within and bool(np.all(local[:, 2] >= -top_inner - 1e-9))
    return within and bool(np.all(local[:, 2] <= top_inner + 1e-9))


#: magnitude past which a number of a scene cannot be a float (and no bound of the schema allows it)
_HUGE = 1e300


def iter_number_errors(doc: Any, path: tuple[str | int, ...] = ()) -> Iterator[Diagnostic]:
    """Every number of a JSON document that is not finite or would overflow a float (``10**400``), located.

    JSON Schema's bounds say nothing of NaN, and Python reads an integer of
    400 digits exactly, so both are found here before the schema is applied.
    """
    if isinstance(doc, bool):
        return
    if isinstance(doc, (int, float)):
        if (isinstance(doc, float) and not math.isfinite(doc)) or abs(doc) > _HUGE:
            shown = repr(doc) if isinstance(doc, float) else f"an integer of {len(str(abs(doc)))} digits"
            yield Diagnostic("scene-number", f"{shown} is not a finite number of this range", Severity.ERROR,
                             Location(path=path))
    elif isinstance(doc, dict):
        for k, v in doc.items():
            yield from iter_number_errors(v, (*path, str(k)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from iter_number_errors(v, (*path, i))


#: a gap (m) below which two objects of a scene touch, as the simulator counts contacts
CONTACT_TOLERANCE = 0.003
#: the gap (m) between the two halves of an object that can be cut (a blade of up to 4 mm passes between them)
SPLIT_GAP = 0.008
#: how near (m) a held tool's lowest point must come to the bottom of such an object for the cut to be through
SPLIT_DEPTH = 0.01


def hidden_objects(scene: Scene) -> set[str]:
    """The objects enclosed in the cavity of a cover that rests on the table (a camera would not see them)."""
    out: set[str] = set()
    for c in scene.objects:
        if c.shape == "cover" and c.bottom < CONTACT_TOLERANCE:
            out.update(o.id for o in scene.objects if o.id != c.id and _inside_cavity(c, o))
    return out


def initial_relation(scene: Scene, a: str, b: str, hidden: set[str] | None = None) -> str:
    """The SEC relation of two of the scene's nodes (objects or the table) as the scene stands: T, N or A."""
    hidden = hidden_objects(scene) if hidden is None else hidden
    if a in hidden or b in hidden:
        return "A"
    if scene.table_id in (a, b):
        other = scene.object(b if a == scene.table_id else a)
        return "T" if other.bottom < CONTACT_TOLERANCE else "N"
    oa, ob = scene.object(a), scene.object(b)
    grown = replace(ob, size=tuple(v + 2 * CONTACT_TOLERANCE for v in ob.size))  # type: ignore[arg-type]
    return "T" if penetration(oa, grown) > 0 else "N"


def split_halves(o: SceneObject) -> tuple[tuple[np.ndarray, float], tuple[np.ndarray, float]]:
    """The centres and half lengths (along x) of the two halves of an object that can be cut: the first keeps
    the object's id (its pose is what a run records for it), the second is ``o.piece``."""
    half = (o.size[0] / 2 - SPLIT_GAP / 2) / 2
    r = rotation_matrix(o.orientation)
    centres = [np.asarray(o.position, dtype=float) + r @ np.array([sign * (SPLIT_GAP / 2 + half), 0.0, 0.0])
               for sign in (-1.0, 1.0)]
    return (centres[0], half), (centres[1], half)


def iter_scene_errors(doc: Any) -> Iterator[Diagnostic]:
    """Every problem of a scene document: bad numbers, then schema violations, then geometry."""
    from jsonschema.exceptions import best_match

    from ..core.schema import first_schema_errors

    numbers = list(iter_number_errors(doc))
    if numbers:
        yield from numbers
        return
    found = False
    for err in first_schema_errors("scene", doc):
        best = best_match([err]) or err
        found = True
        yield Diagnostic("scene-schema", best.message[:200], Severity.ERROR, Location(path=tuple(best.absolute_path)))
    if found:
        return
    ids: dict[str, int] = {}
    table_id = doc.get("table", {}).get("id", "table")
    hand_id = doc["hand"].get("id", "hand")
    if table_id == hand_id:
        yield Diagnostic("scene-duplicate-id", f"the hand and the table are both called {hand_id!r}", Severity.ERROR,
                         Location(path=("hand", "id")))
    hand_ids: tuple[str, ...] = (hand_id,)
    if "second_hand" in doc:
        second_id = doc["second_hand"].get("id", "hand2")
        if second_id in (table_id, hand_id):
            yield Diagnostic("scene-duplicate-id", f"the second hand is called {second_id!r}, as the "
                             f"{'table' if second_id == table_id else 'hand'} is", Severity.ERROR,
                             Location(path=("second_hand", "id")))
        hand_ids = (hand_id, second_id)
    for i, o in enumerate(doc["objects"]):
        if o["id"] in ids or o["id"] in (table_id, *hand_ids):
            yield Diagnostic("scene-duplicate-id", f"object id {o['id']!r} is used twice", Severity.ERROR,
                             Location(node=o["id"], path=("objects", i, "id")))
        ids.setdefault(o["id"], i)
        q = o.get("orientation")
        if q is not None and abs(math.sqrt(sum(x * x for x in q)) - 1) > 1e-3:
            yield Diagnostic("scene-quaternion", f"orientation {q} is not a unit quaternion", Severity.ERROR,
                             Location(node=o["id"], path=("objects", i, "orientation")))
        if o["shape"] == "cylinder" and abs(o["size"][0] - o["size"][1]) > 1e-9:
            yield Diagnostic("scene-cylinder", "a cylinder's size is [diameter, diameter, height]: x and y must be equal",
                             Severity.ERROR, Location(node=o["id"], path=("objects", i, "size")))
        if o["shape"] in ("cover", "container"):
            wall = o.get("wall", 0.005)
            if 2 * wall >= min(o["size"][0], o["size"][1]) or wall >= o["size"][2]:
                yield Diagnostic("scene-cover", f"the {o['shape']}'s wall {wall} m leaves no cavity in {o['size']}",
                                 Severity.ERROR, Location(node=o["id"], path=("objects", i, "wall")))
        if "piece" in o:
            if o["shape"] != "box" or o.get("tool"):
                yield Diagnostic("scene-piece", "only a box that is not a tool can be cut into pieces", Severity.ERROR,
                                 Location(node=o["id"], path=("objects", i, "piece")))
            elif o["size"][0] <= 2 * SPLIT_GAP:
                yield Diagnostic("scene-piece", f"a box {o['size'][0]} m long along x cannot be cut into two halves "
                                 f"{SPLIT_GAP} m apart", Severity.ERROR, Location(node=o["id"], path=("objects", i, "size")))
    pieces = [(i, o["piece"]) for i, o in enumerate(doc["objects"]) if "piece" in o]
    for n, (i, piece) in enumerate(pieces):
        if piece in ids or piece in (table_id, *hand_ids) or piece in [q for _, q in pieces[:n]]:
            yield Diagnostic("scene-duplicate-id", f"piece id {piece!r} is already used", Severity.ERROR,
                             Location(node=doc["objects"][i]["id"], path=("objects", i, "piece")))


def scene_from_dict(doc: Mapping[str, Any], file: str | None = None) -> Scene:
    """A checked :class:`Scene` from its JSON form; :class:`ReadError` lists every problem."""
    diags = [d.with_file(file) for d in iter_scene_errors(doc)]
    if diags:
        raise ReadError(diags)
    table = doc.get("table", {})
    hand = _hand_from_dict(doc["hand"], "hand")
    second = _hand_from_dict(doc["second_hand"], "hand2") if "second_hand" in doc else None
    objects = []
    for o in doc["objects"]:
        q = np.asarray(o.get("orientation", (0, 0, 0, 1)), dtype=float)
        objects.append(SceneObject(
            id=o["id"], shape=o["shape"], size=_floats(o["size"]), position=_floats(o["position"]),  # type: ignore[arg-type]
            orientation=tuple((q / np.linalg.norm(q)).tolist()), label=o.get("label"),  # type: ignore[arg-type]
            mass=float(o.get("mass", 0.1)), friction=float(o.get("friction", 0.6)), wall=float(o.get("wall", 0.005)),
            tool=bool(o.get("tool", False)), piece=o.get("piece")))
    scene = Scene(tuple(objects), hand, table_size=_floats(table.get("size", (1.2, 0.8))),  # type: ignore[arg-type]
                  table_id=table.get("id", "table"), table_label=table.get("label"),
                  table_friction=float(table.get("friction", 0.6)), id=doc.get("id"), second_hand=second)
    geometry = list(_geometry_errors(scene))
    if geometry:
        raise ReadError([d.with_file(file) for d in geometry])
    return scene


def _hand_from_dict(h: Mapping[str, Any], default_id: str) -> Hand:
    """A :class:`Hand` from its (checked) JSON form; ``default_id`` when it names none."""
    return Hand(position=_floats(h["position"]), id=h.get("id", default_id),  # type: ignore[arg-type]
                size=_floats(h.get("size", (0.02, 0.06, 0.04))),  # type: ignore[arg-type]
                base=_floats(h["base"]) if "base" in h else None, reach=h.get("reach"),  # type: ignore[arg-type]
                speed=float(h.get("speed", 0.25)))


def _geometry_errors(scene: Scene) -> Iterator[Diagnostic]:
    hx, hy = scene.table_size[0] / 2, scene.table_size[1] / 2
    for i, o in enumerate(scene.objects):
        if o.bottom < -OVERLAP_TOLERANCE:
            yield Diagnostic("scene-below-table", f"object {o.id!r} reaches {-o.bottom:.3f} m into the table",
                             Severity.ERROR, Location(node=o.id, path=("objects", i, "position")))
        if abs(o.position[0]) > hx or abs(o.position[1]) > hy:
            yield Diagnostic("scene-off-table", f"object {o.id!r} at {list(o.position)} is not over the table "
                             f"({scene.table_size[0]} x {scene.table_size[1]} m centred on the origin)",
                             Severity.ERROR, Location(node=o.id, path=("objects", i, "position")))
        for j in range(i):
            p = penetration(scene.objects[j], o)
            if p > OVERLAP_TOLERANCE:
                yield Diagnostic("scene-overlap", f"objects {scene.objects[j].id!r} and {o.id!r} overlap by "
                                 f"{p * 1000:.1f} mm", Severity.ERROR, Location(node=o.id, path=("objects", i)))


def read_json(path: str | os.PathLike[str]) -> Any:
    """JSON data from a file, with the toolkit's located errors for missing, binary or malformed files."""
    from ..core.document import parse_json, read_text_file

    return parse_json(read_text_file(path), str(path))


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read and check a scene JSON file; errors name the file and the JSON path."""
    return scene_from_dict(read_json(path), str(path))
