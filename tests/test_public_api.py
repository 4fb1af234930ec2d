"""Issue 19: the public API survived the move into sub-packages: every name of ``sec_format.__all__``,
listed here, imports from the package and is the object of the module that now defines it."""

from __future__ import annotations

import importlib

import pytest

import sec_format

#: every public name of 0.1, and the module that holds it since 0.2
PUBLIC: dict[str, str] = {
    **dict.fromkeys(["SEC", "Node", "Event", "Row", "Pose", "Trajectory", "Annotation", "Segment", "ROLES",
                     "HAND_SHAPES"], "core.model"),
    **dict.fromkeys(["Relation", "parse_relations"], "core.relations"),
    **dict.fromkeys(["Diagnostic", "Location", "Severity", "SecError", "InvalidSEC", "ReadError"], "core.errors"),
    **dict.fromkeys(["load", "loads", "dump", "dumps"], "core.document"),
    "decode_json": "core.jsonsafe",
    **dict.fromkeys(["load_text", "loads_text", "dump_text", "dumps_text"], "core.textformat"),
    **dict.fromkeys(["iter_errors", "validate", "is_valid"], "core.validation"),
    "render": "core.drawing",
    **dict.fromkeys(["read", "write"], "converters.registry"),
    "to_graph": "converters.rdf", "read_dataset": "converters.dataset",
    **dict.fromkeys(["classify", "classify_many", "Classification"], "recognition.classification"),
    "learn": "recognition.learning",
    **dict.fromkeys(["learn_model", "read_model", "match", "LearnedModel", "calibrate", "fit_combination",
                     "Combination"], "recognition.models"),
    "evaluate": "recognition.evaluation",
    **dict.fromkeys(["calibrated", "learn_set", "model_set_key"], "recognition.modelsets"),
    **dict.fromkeys(["Similarity", "similarity_matrix", "spatial_similarity", "temporal_similarity"],
                    "recognition.similarity"),
    **dict.fromkeys(["enriched_relations", "enriched_rows", "enriched_similarity"], "recognition.enriched"),
    **dict.fromkeys(["tool_uses", "ToolUse"], "recognition.roles"),
    "zero_shot_goal": "recognition.classification",
    "spatial_anchors": "execution.anchors", "Motion": "execution.motion",
    **dict.fromkeys(["Scene", "load_scene"], "execution.scene"),
    **dict.fromkeys(["plan", "Plan", "PlanError"], "execution.planning"),
    "simulate": "execution.mujoco_sim",
    "make_scene": "execution.demonstrations", "arm_demonstration": "execution.arm_demonstrations", "demonstrated_model": "execution.teaching",
    "PANDA": "execution.robot", "Robot": "execution.robot", "arm_mjcf": "execution.robot",
    "ArmTrajectory": "execution.arm_plan",
    "ArmPair": "execution.arm_bimanual", "two_arm_mjcf": "execution.robot",
    "BatchError": "scale.batch", "StoreError": "scale.store",
}


def test_all_lists_exactly_the_public_names() -> None:
    assert sorted(sec_format.__all__) == sorted(["__version__", *PUBLIC])


@pytest.mark.parametrize("name", sorted(PUBLIC))
def test_every_public_name_imports_and_is_its_module_s_object(name: str) -> None:
    value = getattr(importlib.import_module("sec_format"), name)
    assert value is getattr(importlib.import_module(f"sec_format.{PUBLIC[name]}"), name)
    namespace: dict[str, object] = {}
    exec(f"from sec_format import {name}", namespace)
    assert namespace[name] is value


def test_the_modules_of_0_1_still_resolve_as_attributes() -> None:
    assert sec_format.similarity.similarity_matrix is sec_format.similarity_matrix  # type: ignore[attr-defined]
    assert sec_format.ontology.instantiation("put on top") is not None
    from sec_format import ontology

    assert ontology.instantiation("put on top") == sec_format.ontology.access.instantiation("put on top")


def test_the_recognition_module_of_0_1_is_the_recognition_package() -> None:
    """``sec_format.recognition`` was the models module up to 0.1; its names still import from there."""
    from sec_format.recognition import LearnedModel, learn_model, merge_models, read_model
    from sec_format.recognition import models

    assert (LearnedModel, learn_model, merge_models, read_model) == (
        models.LearnedModel, models.learn_model, models.merge_models, models.read_model)
    assert sec_format.recognition.similarity is importlib.import_module("sec_format.recognition.similarity")
    with pytest.raises(AttributeError, match="has no attribute 'nothing_of_that_name'"):
        sec_format.recognition.nothing_of_that_name  # noqa: B018
