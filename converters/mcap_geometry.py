"""Entity shapes and the gap between their surfaces, for extracting contacts from poses.

Shapes are spheres (``{"shape": "sphere", "radius": r}`` or ``{"sphere": r}``)
and boxes centred on the entity's pose (``{"shape": "box", "size": [x, y, z]}``
or ``{"box": [x, y, z]}``, full edge lengths in metres, axes along the pose's
orientation). :func:`gap` is the signed distance between the surfaces
(negative when they interpenetrate): exact for sphere-sphere and sphere-box;
for box-box it is the largest separation along the 15 separating axes, which
equals the distance for face contacts and underestimates it near edges and
corners by at most the tolerance used for contact, so resting and stacked
boxes are classified correctly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Union

from ..core.errors import ReadError
from ..core.jsonsafe import decode_json

__all__ = ["Sphere", "Box", "Shape", "parse_shape", "parse_geometry", "rotation", "compose", "gap", "touches"]

Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Mat = tuple[Vec, Vec, Vec]  # rows


@dataclass(frozen=True)
class Sphere:
    radius: float


@dataclass(frozen=True)
class Box:
    size: Vec

    @property
    def half(self) -> Vec:
        return (self.size[0] / 2, self.size[1] / 2, self.size[2] / 2)


Shape = Union[Sphere, Box]


def _positive(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ValueError(f"{what} must be a positive number of metres, not {v!r}")
    return float(v)


def parse_shape(value: Any, entity: str) -> Shape:
    """A shape from its JSON form (a dict or the JSON text of one); ValueError says what is wrong."""
    if isinstance(value, str):
        try:
            value = decode_json(value, what=f"geometry of {entity!r}")
        except ReadError as exc:
            raise ValueError(exc.diagnostics[0].message) from None
    if not isinstance(value, Mapping):
        raise ValueError(f"geometry of {entity!r} must be an object such as "
                         '{"shape": "sphere", "radius": 0.04} or {"shape": "box", "size": [0.05, 0.05, 0.05]}')
    kind = value.get("shape")
    if kind is None:
        kind = "sphere" if "sphere" in value else "box" if "box" in value else None
    if kind == "sphere":
        r = value.get("radius", value.get("sphere"))
        return Sphere(_positive(r, f"radius of {entity!r}"))
    if kind == "box":
        size = value.get("size", value.get("box"))
        if not isinstance(size, (list, tuple)) or len(size) != 3:
            raise ValueError(f"box size of {entity!r} must be three edge lengths [x, y, z]")
        return Box(tuple(_positive(s, f"box size of {entity!r}") for s in size))  # type: ignore[arg-type]
    raise ValueError(f"geometry of {entity!r} has unknown shape {kind!r} (use sphere or box)")


def parse_geometry(mapping: Mapping[str, Any]) -> dict[str, Shape]:
    """Shapes of several entities, e.g. a ``sec.geometry`` metadata record (entity -> JSON text)."""
    return {str(k): parse_shape(v, str(k)) for k, v in mapping.items()}


def rotation(q: Quat) -> Mat:
    """The rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def _mul(a: Mat, b: Mat) -> Mat:
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3))  # type: ignore[return-value]


def _apply(m: Mat, v: Vec) -> Vec:
    return (m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2])


def compose(parent: tuple[Vec, Mat], child: tuple[Vec, Mat]) -> tuple[Vec, Mat]:
    """The pose of a child given in its parent's frame, expressed in the parent's parent frame."""
    (pp, pr), (cp, cr) = parent, child
    off = _apply(pr, cp)
    return (pp[0] + off[0], pp[1] + off[1], pp[2] + off[2]), _mul(pr, cr)


def _sphere_box(c: Vec, r: float, bp: Vec, br: Mat, half: Vec) -> float:
    d = (c[0] - bp[0], c[1] - bp[1], c[2] - bp[2])
    # into box coordinates: R^T d (the columns of R are the box axes)
    local = (br[0][0] * d[0] + br[1][0] * d[1] + br[2][0] * d[2],
             br[0][1] * d[0] + br[1][1] * d[1] + br[2][1] * d[2],
             br[0][2] * d[0] + br[1][2] * d[1] + br[2][2] * d[2])
    outside = [max(abs(local[i]) - half[i], 0.0) for i in range(3)]
    dist = math.sqrt(outside[0] ** 2 + outside[1] ** 2 + outside[2] ** 2)
    if dist > 0:
        return dist - r
    return -min(half[i] - abs(local[i]) for i in range(3)) - r


def _box_box(ap: Vec, ar: Mat, ah: Vec, bp: Vec, br: Mat, bh: Vec, stop: float = math.inf) -> float:
    """Largest separation over the 15 SAT axes; returns early once it exceeds ``stop``."""
    a_axes = [(ar[0][i], ar[1][i], ar[2][i]) for i in range(3)]
    b_axes = [(br[0][i], br[1][i], br[2][i]) for i in range(3)]
    t = (bp[0] - ap[0], bp[1] - ap[1], bp[2] - ap[2])
    axes = a_axes + b_axes
    for u in a_axes:
        for v in b_axes:
            c = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
            n = math.sqrt(c[0] ** 2 + c[1] ** 2 + c[2] ** 2)
            if n > 1e-6:
                axes.append((c[0] / n, c[1] / n, c[2] / n))
    best = -math.inf
    for ax in axes:
        ra = sum(ah[i] * abs(a_axes[i][0] * ax[0] + a_axes[i][1] * ax[1] + a_axes[i][2] * ax[2]) for i in range(3))
        rb = sum(bh[i] * abs(b_axes[i][0] * ax[0] + b_axes[i][1] * ax[1] + b_axes[i][2] * ax[2]) for i in range(3))
        sep = abs(t[0] * ax[0] + t[1] * ax[1] + t[2] * ax[2]) - ra - rb
        if sep > best:
            best = sep
            if best > stop:
                return best
    return best


def gap(a: Shape, a_pose: tuple[Vec, Mat], b: Shape, b_pose: tuple[Vec, Mat]) -> float:
    """Signed distance between the surfaces of two posed shapes (metres; < 0 when they overlap)."""
    (ap, ar), (bp, br) = a_pose, b_pose
    if isinstance(a, Sphere) and isinstance(b, Sphere):
        return math.dist(ap, bp) - a.radius - b.radius
    if isinstance(a, Sphere):
        return _sphere_box(ap, a.radius, bp, br, b.half)  # type: ignore[union-attr]
    if isinstance(b, Sphere):
        return _sphere_box(bp, b.radius, ap, ar, a.half)
    return _box_box(ap, ar, a.half, bp, br, b.half)


def bounding_radius(shape: Shape) -> float:
    if isinstance(shape, Sphere):
        return shape.radius
    h = shape.half
    return math.sqrt(h[0] ** 2 + h[1] ** 2 + h[2] ** 2)


def touches(a: Shape, a_pose: tuple[Vec, Mat], b: Shape, b_pose: tuple[Vec, Mat], tolerance: float) -> bool:
    """Whether the surfaces are within ``tolerance``: :func:`gap` <= tolerance, with cheap early rejections."""
    (ap, ar), (bp, br) = a_pose, b_pose
    if math.dist(ap, bp) - bounding_radius(a) - bounding_radius(b) > tolerance:
        return False
    if isinstance(a, Box) and isinstance(b, Box):
        return _box_box(ap, ar, a.half, bp, br, b.half, stop=tolerance) <= tolerance
    return gap(a, a_pose, b, b_pose) <= tolerance
