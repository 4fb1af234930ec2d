"""Recognition: what manipulation a SEC shows.

Similarity of two SECs (:mod:`.similarity`), cleaning of vision-derived SECs
(:mod:`.cleaning`), roles (:mod:`.roles`), enriched spatial relations
(:mod:`.enriched`), learning a model SEC (:mod:`.learning`), learned models,
matching and calibration (:mod:`.models`), cross-validated evaluation
(:mod:`.evaluation`), zero-shot classification into the ontology and the
primitive segmentation (:mod:`.classification`, :mod:`.primitive_rules`).

May import: :mod:`sec_format.core`, :mod:`sec_format.ontology`, and
:mod:`sec_format.scale` (evaluation runs its folds through ``scale.batch.map``).
"""
