"""The ``meta`` of a model file (``sec learn``): checked against ``schemas/model.schema.json`` and beyond it.

A model file is a SEC document whose ``meta`` holds what learning recorded:
``learning``, ``anchors``, ``recognition``, ``spatial_anchors``. The commands
that read one (``sec classify --models``, ``sec anchors``, ``sec plan``) use
those values directly; unchecked, a null mean or a role naming no node ends in
a ``TypeError`` or ``KeyError`` deep inside. :func:`model_meta_diagnostics`
checks the schema and what a schema cannot say: the roles of the spatial
anchors name nodes of the model, and its phases index its key events. It is
the ``model-file`` rule set of ``sec validate`` and the check of every command
that reads a model (:func:`check_model_file`).
"""

from __future__ import annotations

from typing import Mapping

from ..core.errors import Diagnostic, InvalidSEC, Location, Severity
from ..core.model import SEC
from ..core.rules import register

__all__ = ["MODEL_META_KEYS", "model_meta_diagnostics", "check_model_file"]

#: the keys of ``meta`` that make a document a model file
MODEL_META_KEYS = ("learning", "anchors", "recognition", "spatial_anchors")
_MAX_REPORTED = 20


def _error(message: str, *path: str | int) -> Diagnostic:
    return Diagnostic("model-file", message, Severity.ERROR, Location(path=("meta",) + path))


@register("model-file")
def model_meta_diagnostics(sec: SEC) -> list[Diagnostic]:
    """Errors of a model file's ``meta`` (none for a document that is no model file), each at its JSON path."""
    meta = sec.meta
    if not isinstance(meta, Mapping) or not any(k in meta for k in MODEL_META_KEYS):
        return []
    from ..core.schema import first_schema_errors

    errors = sorted(first_schema_errors("model", dict(meta)), key=lambda e: [str(p) for p in e.absolute_path])
    if errors:
        return [_error(" ".join(e.message.split())[:200], *e.absolute_path) for e in errors[:_MAX_REPORTED]]
    anchors = meta.get("spatial_anchors")
    if not isinstance(anchors, Mapping):
        return []
    out = []
    nodes = set(sec.node_ids)
    for role, node in anchors["roles"].items():
        if node is not None and node not in nodes:
            out.append(_error(f"the {role} role names {node!r}, which is no node of the model", "spatial_anchors",
                              "roles", role))
    for phase, k in anchors["phases"].items():
        if isinstance(k, int) and k >= len(anchors["events"]):
            out.append(_error(f"the {phase} phase is key event {k}, but the anchors have {len(anchors['events'])}",
                              "spatial_anchors", "phases", phase))
    return out


def check_model_file(sec: SEC, file: str | None = None) -> SEC:
    """``sec`` itself when its ``meta`` is a sound model file's; else :class:`InvalidSEC` naming ``file`` and the places."""
    errors = list(model_meta_diagnostics(sec))
    if errors:
        raise InvalidSEC(errors).with_file(file)
    return sec
