"""What GraphML key-event sheets are made of: the namespace, every declared key, escaping, numbers, rotations.

Shared by the writer (:mod:`.graphml`), the reader (:mod:`.graphml_read`)
and nothing else.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any, Sequence

__all__ = ["NS", "SHEETS_FORMAT", "SHEETS_FORMATS", "xml_ids", "rotation_matrix", "quaternion_from_matrix"]

NS = "http://graphml.graphdrawing.org/xmlns"
XSI = "http://www.w3.org/2001/XMLSchema-instance"
SCHEMA_LOCATION = "http://graphml.graphdrawing.org/xmlns http://graphml.graphdrawing.org/xmlns/1.0/graphml.xsd"
#: value of the ``sec_format`` data that marks sheets written by this module. 1.1: the document-level data sit on
#: the graphs (``for="graph"``) and node ids are unique across the file (``e001:hand``, the SEC's id in ``sec_id``)
SHEETS_FORMAT = "sec-graphml-sheets/1.1"
#: every marker the reader takes: 1.0 kept the document-level data on ``<graphml>`` and repeated node ids per graph
SHEETS_FORMATS = frozenset(("sec-graphml-sheets/1.0", SHEETS_FORMAT))

_T_GRAPHML, _T_KEY, _T_GRAPH = f"{{{NS}}}graphml", f"{{{NS}}}key", f"{{{NS}}}graph"
_T_NODE, _T_EDGE, _T_DATA = f"{{{NS}}}node", f"{{{NS}}}edge", f"{{{NS}}}data"
_T_DEFAULT, _T_HYPER = f"{{{NS}}}default", f"{{{NS}}}hyperedge"

# ----------------------------------------------------------------------------- keys
#: document-level keys: (attr.name, attr.type). Declared ``for="graph"``, where networkx, igraph and JGraphT keep
#: graph attributes (igraph ignores ``for="graphml"``, networkx and JGraphT do not return it), on graph elements:
_FILE_KEYS = (
    ("sec_format", "string"), ("sec_id", "string"), ("sec_label", "string"), ("sec_manipulation", "string"),
    ("sec_meta", "string"), ("sec_nodes", "string"), ("sec_rows", "string"), ("sec_n_events", "int"),
)
#: ... these short ones on every graph (each key event loaded alone still says what it belongs to); the node and
#: row lists and the metadata on the first graph only (and on every split sheet, each a file of one graph)
_EVERY_GRAPH = ("sec_format", "sec_id", "sec_label", "sec_manipulation", "sec_n_events")
#: graph-level keys (one graph = one key event)
_GRAPH_KEYS = (
    ("event", "int"), ("time", "double"), ("frame", "long"), ("confidence", "double"),
    ("event_extra", "string"), ("changed", "string"), ("n_changed", "int"), ("annotations", "string"),
)
_VEC = ("x", "y", "z")
_QUAT = ("qx", "qy", "qz", "qw")
_MAT = tuple(f"r{i}{j}" for i in range(3) for j in range(3))
#: annotation fields, on nodes and on edges alike
_ANN_KEYS: tuple[tuple[str, str], ...] = (
    ("ann_index", "int"),
    *((f"pose_{c}", "double") for c in _VEC),
    *((f"pose_{c}", "double") for c in _QUAT),
    *((f"pose_{c}", "double") for c in _MAT),
    ("pose_frame", "string"),
    ("traj_pattern", "string"), ("traj_dynamic", "boolean"),
    ("traj_velocity", "double"), *((f"traj_velocity_{c}", "double") for c in _VEC),
    ("traj_acceleration", "double"), *((f"traj_acceleration_{c}", "double") for c in _VEC),
    *((f"traj_start_{c}", "double") for c in _VEC), *((f"traj_end_{c}", "double") for c in _VEC),
    ("hand_shape", "string"), ("ann_extra", "string"),
    ("pose_empty", "boolean"), ("traj_empty", "boolean"),  # a pose/trajectory given with no field set
)
_NODE_KEYS = (("sec_id", "string"), ("role", "string"), ("label", "string")) + _ANN_KEYS
_EDGE_KEYS = _ANN_KEYS
_ANN_NAMES = frozenset(n for n, _ in _ANN_KEYS)


def _key_table() -> list[tuple[str, str, str, str]]:
    """(id, for, attr.name, attr.type) of every key our sheets declare."""
    out = [(f"g_{n}", "graph", n, t) for n, t in _FILE_KEYS + _GRAPH_KEYS]
    # every key is declared for its own domain, so that readers which keep node and edge attributes apart
    # (igraph ignores for="all" keys) see them: node data use the attribute name as key id, edge data the
    # name with an ``e_`` prefix (a key id is unique in the document; attr.name may repeat across domains).
    # Files written before declared the annotation keys once, for="all", and the document-level keys
    # for="graphml" (as G_sec_nodes ...); the reader takes all of these.
    out += [(n, "node", n, t) for n, t in _NODE_KEYS]
    out += [(edge_key(n), "edge", n, t) for n, t in _EDGE_KEYS]
    return out


def edge_key(name: str) -> str:
    """The key id of an edge attribute in our sheets."""
    return f"e_{name}"


_KEYS = _key_table()
_KID = {(f, n): i for i, f, n, _ in _KEYS}

# --------------------------------------------------------------------------- escaping
_NMTOKEN_SAFE = re.compile(r"[A-Za-z0-9._-]+\Z")
_XML_BAD = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
_TEXT_ESC = str.maketrans({"&": "&amp;", "<": "&lt;", ">": "&gt;", "\r": "&#13;"})


def _text(value: str, what: str) -> str:
    """``value`` escaped for element content; characters XML 1.0 cannot hold are refused."""
    bad = _XML_BAD.search(value)
    if bad:
        raise ValueError(f"{what} holds the character {bad.group()!r}, which XML 1.0 cannot represent")
    return value.translate(_TEXT_ESC)


def _json(value: Any) -> str:
    """Compact JSON, ASCII only, so any string survives the XML layer."""
    return _json_text(value).translate(_TEXT_ESC)


def _json_text(value: Any) -> str:
    """The JSON text :func:`_json` writes, before XML escaping: what the reader finds in the data element."""
    return json.dumps(value, ensure_ascii=True, separators=(",", ":"), allow_nan=False)


def xml_ids(node_ids: Sequence[str]) -> list[str]:
    """The GraphML (NMTOKEN) id of each node: the id itself when it is one, else a unique stand-in ``nI``."""
    safe = {i for i in node_ids if _NMTOKEN_SAFE.match(i)}
    taken: set[str] = set()
    out = []
    for k, nid in enumerate(node_ids):
        if nid in safe and nid not in taken:
            x = nid
        else:
            x = f"n{k}"
            while x in safe or x in taken:
                x += "_"
        taken.add(x)
        out.append(x)
    return out


def _num(v: float) -> str:
    """A number as xs:double text; integers stay integers ("2", read back as int) so JSON round trips exactly."""
    if type(v) is float and v - v == 0:
        return repr(v)
    if isinstance(v, int) and not isinstance(v, bool):
        return str(v)
    f = float(v)
    if not math.isfinite(f):
        raise ValueError(f"{v!r} is not a finite number")
    return repr(f)


def _dbl(text: str) -> float:
    """xs:double text as a number: int when written without a fraction or exponent (see :func:`_num`)."""
    if "." in text or "e" in text or "E" in text:
        return float(text)
    try:
        return int(text)
    except ValueError:
        return float(text)  # "INF", "NaN": rejected by the finiteness checks


# --------------------------------------------------------------------- rotations
def rotation_matrix(q: Sequence[float]) -> tuple[float, ...] | None:
    """Row-major 3x3 rotation matrix of quaternion (x, y, z, w), normalised; None for a zero quaternion."""
    x, y, z, w = (float(c) for c in q)
    n = x * x + y * y + z * z + w * w
    if n == 0 or not math.isfinite(n):
        return None
    s = 2.0 / n
    return (
        1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w),
        s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w),
        s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y),
    )


def quaternion_from_matrix(m: Sequence[float]) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a row-major rotation matrix (Shepperd's method)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = (float(c) for c in m)
    tr = r00 + r11 + r22
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = ((r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s)
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2
        q = (0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s)
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2
        q = ((r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s)
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2
        q = ((r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s)
    return q



_POS_NAMES = tuple(f"pose_{c}" for c in _VEC)
_QUAT_NAMES = tuple(f"pose_{c}" for c in _QUAT)
_MAT_NAMES = tuple(f"pose_{c}" for c in _MAT)


_PROLOG = "".join(
    ['<?xml version="1.0" encoding="UTF-8"?>\n',
     f'<graphml xmlns="{NS}" xmlns:xsi="{XSI}" xsi:schemaLocation="{SCHEMA_LOCATION}">\n',
     "  <desc>Semantic Event Chain: one graph per key event (sec toolkit)</desc>\n"]
    + [f'  <key id="{kid}" for="{for_}" attr.name="{name}" attr.type="{typ}"/>\n' for kid, for_, name, typ in _KEYS])
_PROLOG_LINES = _PROLOG.count("\n")


