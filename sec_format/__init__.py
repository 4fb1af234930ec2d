"""sec: Semantic Event Chains and the manipulation-action ontology of Wörgötter et al. (2013).

The public API is re-exported here and imported lazily, so that ``sec --version``
and ``import sec_format`` stay fast; ``from sec_format import SEC`` works as usual.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from pathlib import Path

from ._layout import install as _install_layout
from ._version import __version__

_install_layout(Path(__file__).parent)

if TYPE_CHECKING:
    from .document import dump, dumps, load, loads
    from .jsonsafe import decode_json
    from .errors import Diagnostic, InvalidSEC, Location, ReadError, SecError, Severity
    from .model import SEC, Annotation, Event, Node, Pose, Row, Segment, Trajectory
    from .relations import Relation, parse_relations
    from .classification import Classification, classify, classify_many
    from .drawing import render
    from .learning import learn
    from .recognition import Combination, LearnedModel, calibrate, fit_combination, learn_model, match, read_model
    from .evaluation import evaluate
    from .anchors import spatial_anchors
    from .scene import Scene, load_scene
    from .motion import Motion
    from .planning import Plan, PlanError, plan
    from .converters.mujoco_sim import simulate
    from .enriched import enriched_relations, enriched_similarity
    from .roles import ToolUse, tool_uses
    from .similarity import Similarity, similarity_matrix, spatial_similarity, temporal_similarity
    from .textformat import dump_text, dumps_text, load_text, loads_text
    from .validation import is_valid, iter_errors, validate
    from .converters.rdf import to_graph

_EXPORTS: dict[str, str] = {
    "SEC": "model", "Node": "model", "Event": "model", "Row": "model", "Pose": "model",
    "Trajectory": "model", "Annotation": "model", "Segment": "model", "ROLES": "model", "HAND_SHAPES": "model",
    "Relation": "relations", "parse_relations": "relations",
    "Diagnostic": "errors", "Location": "errors", "Severity": "errors", "SecError": "errors",
    "InvalidSEC": "errors", "ReadError": "errors",
    "load": "document", "loads": "document", "dump": "document", "dumps": "document",
    "decode_json": "jsonsafe",
    "load_text": "textformat", "loads_text": "textformat", "dump_text": "textformat", "dumps_text": "textformat",
    "iter_errors": "validation", "validate": "validation", "is_valid": "validation",
    "read": "converters.registry", "write": "converters.registry",
    "classify": "classification", "classify_many": "classification", "Classification": "classification",
    "render": "drawing",
    "learn": "learning",
    "to_graph": "converters.rdf",
    "learn_model": "recognition", "read_model": "recognition", "match": "recognition", "LearnedModel": "recognition",
    "calibrate": "recognition", "fit_combination": "recognition", "Combination": "recognition",
    "evaluate": "evaluation", "read_dataset": "converters.dataset",
    "spatial_anchors": "anchors", "Scene": "scene", "load_scene": "scene", "Motion": "motion",
    "plan": "planning", "Plan": "planning", "PlanError": "planning", "simulate": "converters.mujoco_sim",
    "Similarity": "similarity", "similarity_matrix": "similarity",
    "spatial_similarity": "similarity", "temporal_similarity": "similarity",
    "BatchError": "batch", "StoreError": "store",
    "enriched_relations": "enriched", "enriched_similarity": "enriched",
    "tool_uses": "roles", "ToolUse": "roles",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:  # a submodule such as sec_format.ontology
        try:
            return importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            raise AttributeError(f"module 'sec_format' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
