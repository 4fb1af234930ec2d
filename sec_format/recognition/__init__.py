"""Recognition: what manipulation a SEC shows.

Similarity of two SECs (:mod:`.similarity`), cleaning of vision-derived SECs
(:mod:`.cleaning`), roles (:mod:`.roles`), enriched spatial relations
(:mod:`.enriched`), learning a model SEC (:mod:`.learning`), learned models,
matching and calibration (:mod:`.models`), model sets with their stored calibration
(:mod:`.modelsets`), cross-validated evaluation
(:mod:`.evaluation`), zero-shot classification into the ontology (:mod:`.classification`; its score,
derived from the ontology: :mod:`.zero_shot`) and the primitive rules (:mod:`.primitive_rules`).

May import: :mod:`sec_format.core`, :mod:`sec_format.ontology`, and
:mod:`sec_format.scale` (evaluation runs its folds through ``scale.batch.map``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .models import *  # noqa: F403


def __getattr__(name: str) -> Any:
    """A submodule, or a public name of :mod:`.models` (``sec_format.recognition`` was that module up to 0.1:
    ``from sec_format.recognition import learn_model`` still works), loaded on first use."""
    if name.startswith("_"):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib
    import importlib.util

    if importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    models = importlib.import_module(f"{__name__}.models")  # not `from . import`: that asks this hook again
    try:
        return getattr(models, name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
