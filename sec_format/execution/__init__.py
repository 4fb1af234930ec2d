"""Execution: from a model SEC to a checked robot plan, and the simulation that checks it.

Spatial anchors (:mod:`.anchors`), table-top scenes (:mod:`.scene`), hand
motions (:mod:`.motion`, :mod:`.motion_builders`), plans (:mod:`.planning`),
scripted demonstrations and random scenes (:mod:`.demonstrations`), the check
of a run against its plan (:mod:`.success`), the MuJoCo simulation
(:mod:`.mujoco_sim`) and the Foxglove scene messages of scenes, plans and runs
(:mod:`.foxglove_scene`).

May import: :mod:`sec_format.core`, :mod:`sec_format.ontology`,
:mod:`sec_format.recognition`, :mod:`sec_format.scale` and the converters (MCAP).
"""
