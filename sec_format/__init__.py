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
    from .core.document import dump, dumps, load, loads
    from .core.jsonsafe import decode_json
    from .core.errors import Diagnostic, InvalidSEC, Location, ReadError, SecError, Severity
    from .core.model import SEC, Annotation, Event, Node, Pose, Row, Segment, Trajectory
    from .core.relations import Relation, parse_relations
    from .recognition.classification import Classification, classify, classify_many
    from .core.drawing import render
    from .recognition.learning import learn
    from .recognition.models import Combination, LearnedModel, calibrate, fit_combination, learn_model, match, read_model
    from .recognition.evaluation import evaluate
    from .recognition.modelsets import calibrated, learn_set, model_set_key
    from .execution.anchors import spatial_anchors
    from .execution.scene import Scene, load_scene
    from .execution.motion import Motion
    from .execution.planning import Plan, PlanError, plan
    from .execution.mujoco_sim import simulate
    from .execution.demonstrations import make_scene
    from .execution.arm_demonstrations import arm_demonstration
    from .execution.arm_plan import ArmTrajectory
    from .execution.arm_bimanual import ArmPair
    from .execution.robot import two_arm_mjcf
    from .execution.robot import PANDA, Robot, arm_mjcf
    from .recognition.enriched import enriched_relations, enriched_rows, enriched_similarity
    from .recognition.roles import ToolUse, tool_uses
    from .recognition.classification import zero_shot_goal
    from .recognition.similarity import Similarity, similarity_matrix, spatial_similarity, temporal_similarity
    from .core.textformat import dump_text, dumps_text, load_text, loads_text
    from .core.validation import is_valid, iter_errors, validate
    from .converters.rdf import to_graph

_EXPORTS: dict[str, str] = {
    "SEC": "core.model", "Node": "core.model", "Event": "core.model", "Row": "core.model", "Pose": "core.model",
    "Trajectory": "core.model", "Annotation": "core.model", "Segment": "core.model", "ROLES": "core.model", "HAND_SHAPES": "core.model",
    "Relation": "core.relations", "parse_relations": "core.relations",
    "Diagnostic": "core.errors", "Location": "core.errors", "Severity": "core.errors", "SecError": "core.errors",
    "InvalidSEC": "core.errors", "ReadError": "core.errors",
    "load": "core.document", "loads": "core.document", "dump": "core.document", "dumps": "core.document",
    "decode_json": "core.jsonsafe",
    "load_text": "core.textformat", "loads_text": "core.textformat", "dump_text": "core.textformat", "dumps_text": "core.textformat",
    "iter_errors": "core.validation", "validate": "core.validation", "is_valid": "core.validation",
    "read": "converters.registry", "write": "converters.registry",
    "classify": "recognition.classification", "classify_many": "recognition.classification", "Classification": "recognition.classification",
    "render": "core.drawing",
    "learn": "recognition.learning",
    "to_graph": "converters.rdf",
    "learn_model": "recognition.models", "read_model": "recognition.models", "match": "recognition.models", "LearnedModel": "recognition.models",
    "calibrate": "recognition.models", "fit_combination": "recognition.models", "Combination": "recognition.models",
    "evaluate": "recognition.evaluation", "read_dataset": "converters.dataset",
    "calibrated": "recognition.modelsets", "learn_set": "recognition.modelsets", "model_set_key": "recognition.modelsets",
    "spatial_anchors": "execution.anchors", "Scene": "execution.scene", "load_scene": "execution.scene", "Motion": "execution.motion",
    "plan": "execution.planning", "Plan": "execution.planning", "PlanError": "execution.planning", "simulate": "execution.mujoco_sim",
    "make_scene": "execution.demonstrations", "arm_demonstration": "execution.arm_demonstrations", "demonstrated_model": "execution.teaching",
    "PANDA": "execution.robot", "Robot": "execution.robot", "arm_mjcf": "execution.robot",
    "ArmTrajectory": "execution.arm_plan",
    "ArmPair": "execution.arm_bimanual", "two_arm_mjcf": "execution.robot",
    "Similarity": "recognition.similarity", "similarity_matrix": "recognition.similarity",
    "spatial_similarity": "recognition.similarity", "temporal_similarity": "recognition.similarity",
    "BatchError": "scale.batch", "StoreError": "scale.store",
    "enriched_relations": "recognition.enriched", "enriched_similarity": "recognition.enriched",
    "enriched_rows": "recognition.enriched",
    "tool_uses": "recognition.roles", "ToolUse": "recognition.roles",
    "zero_shot_goal": "recognition.classification",
}

#: where the modules of 0.1 went (``sec_format.similarity`` still resolves as an attribute)
_MOVED: dict[str, str] = {
    "anchors": "execution.anchors",
    "atomic": "core.atomic",
    "batch": "scale.batch",
    "classification": "recognition.classification",
    "cleaning": "recognition.cleaning",
    "demonstrations": "execution.demonstrations",
    "document": "core.document",
    "drawing": "core.drawing",
    "enriched": "recognition.enriched",
    "errors": "core.errors",
    "evaluation": "recognition.evaluation",
    "fundamental": "ontology.fundamental",
    "inputs": "core.inputs",
    "jsonsafe": "core.jsonsafe",
    "learning": "recognition.learning",
    "limits": "core.limits",
    "model": "core.model",
    "motion": "execution.motion",
    "motion_builders": "execution.motion_builders",
    "ontology_build": "ontology.build",
    "ontology_checks": "ontology.checks",
    "planning": "execution.planning",
    "pools": "core.pools",
    "primitive_rules": "recognition.primitive_rules",
    "relations": "core.relations",
    "roles": "recognition.roles",
    "rules": "core.rules",
    "scene": "execution.scene",
    "schema": "core.schema",
    "similarity": "recognition.similarity",
    "stdin": "core.stdin",
    "store": "scale.store",
    "terminal": "core.terminal",
    "textformat": "core.textformat",
    "validation": "core.validation",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:  # a submodule such as sec_format.ontology.access
        try:
            return importlib.import_module(f".{_MOVED.get(name, name)}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            raise AttributeError(f"module 'sec_format' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
