"""Issue 10.19: every key of our sheets is declared for its own domain, so igraph keeps poses and trajectories."""

from __future__ import annotations

import warnings
from pathlib import Path

import networkx as nx
import pytest
from lxml import etree

from sec_format import SEC, loads
from sec_format.converters.graphml import NS, read_graphml, sheet_bytes, to_graphml_bytes
from sec_format.core.model import Annotation, Pose, Trajectory

G = f"{{{NS}}}"


@pytest.fixture(scope="module")
def stir(data_dir: Path) -> SEC:
    return loads((data_dir / "graphml" / "stir.json").read_text())


def _with_edge_annotation(stir: SEC) -> SEC:
    k = next(k for k in range(stir.n_events) if stir.touching(k))
    pair = stir.touching(k)[0]
    ann = Annotation(k, pair=pair, pose=Pose((0.1, 0.2, 0.3)), trajectory=Trajectory("circular"))
    return stir.replace(annotations=list(stir.annotations) + [ann])


def test_no_key_is_declared_for_all(stir: SEC) -> None:
    root = etree.fromstring(to_graphml_bytes(_with_edge_annotation(stir)))
    keys = root.findall(G + "key")
    assert keys and {k.get("for") for k in keys} == {"graph", "node", "edge"}
    ids = [k.get("id") for k in keys]
    assert len(ids) == len(set(ids))
    declared = {k.get("id"): k.get("for") for k in keys}
    for tag, domain in (("node", "node"), ("edge", "edge"), ("graph", "graph")):
        for el in root.iter(G + tag):
            for d in el.iterchildren(G + "data"):
                assert declared[d.get("key")] == domain, (tag, d.get("key"))


def test_igraph_keeps_pose_trajectory_and_hand_shape(stir: SEC, tmp_path: Path) -> None:
    igraph = pytest.importorskip("igraph")
    sheets = sheet_bytes(stir)  # one graph per file: igraph reads only the first graph of a file
    for k in (1, 2):
        (tmp_path / f"e{k}.graphml").write_bytes(sheets[k])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no key igraph ignores (sheets before 1.1 declared some for="graphml")
        g1 = igraph.Graph.Read_GraphML(str(tmp_path / "e1.graphml"))  # the hand's pose relative to the cup
        g2 = igraph.Graph.Read_GraphML(str(tmp_path / "e2.graphml"))  # the spoon-cup trajectory on the edge
    hand = g1.vs.find(sec_id="hand")
    assert hand["pose_z"] == pytest.approx(0.1) and hand["pose_qw"] == pytest.approx(0.7071067811865476)
    assert hand["pose_frame"] == "cup" and hand["traj_pattern"] == "circular" and hand["hand_shape"] == "grasp"
    assert "traj_velocity_x" in g2.es.attributes()
    assert "circular" in g2.es["traj_pattern"] and 0.1 in g2.es["traj_velocity_x"]


def test_networkx_still_loads_every_attribute(stir: SEC, tmp_path: Path) -> None:
    path = tmp_path / "stir.graphml"
    path.write_bytes(to_graphml_bytes(stir))
    g = nx.read_graphml(path)  # networkx reads the first graph: key event 0
    assert g.nodes["e000:n4"]["pose_x"] == pytest.approx(0.02) and g.nodes["e000:n4"]["sec_id"] == "tea bag"
    assert read_graphml(path) == stir


def test_sheets_written_with_keys_for_all_still_read(stir: SEC, data_dir: Path) -> None:
    old = data_dir / "graphml" / "stir_keys_for_all.graphml"
    assert 'for="all"' in old.read_text()
    assert read_graphml(old) == stir
