"""Hostile XML: every XML reader goes through one hardened parser; each attack gets a clear error with the line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from sec_format.cli import cli
from sec_format.converters import xmlsafe
from sec_format.converters.graphml import from_graphml_bytes, read_graphml
from sec_format.converters.maniac import read_keyframe_xml
from sec_format.core.errors import ReadError

#: file, error code, line the error must name (None: no line, e.g. an empty file)
CASES = [
    ("xxe.graphml", "xml-doctype", 2),
    ("billion_laughs.graphml", "xml-doctype", 2),
    ("doctype.graphml", "xml-doctype", 3),
    ("doctype_utf16.graphml", "xml-doctype", 2),
    ("undeclared_key.graphml", "undeclared-key", 6),
    ("dangling_edge.graphml", "dangling-edge", 7),
    ("duplicate_node.graphml", "duplicate-id", 6),
    ("duplicate_key.graphml", "duplicate-id", 4),
    ("not_graphml.graphml", "not-graphml", 2),
    ("no_namespace.graphml", "not-graphml", 2),
    ("truncated.graphml", "xml-syntax", 32),
    ("bad_value.graphml", "bad-value", 6),
    ("nested_graph.graphml", "graphml-nested", 6),
    ("two_roots.graphml", "xml-syntax", 6),
    ("empty.graphml", "xml-syntax", None),
]


@pytest.fixture(scope="module")
def hostile(data_dir: Path) -> Path:
    return data_dir / "graphml" / "hostile"


@pytest.fixture(params=["whole", "streamed"])
def mode(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run a test with small files parsed whole (the default) and with every file streamed by iterparse."""
    from sec_format.converters import graphml_read

    monkeypatch.setattr(graphml_read, "STREAM_FROM", 1 << 40 if request.param == "whole" else 0)
    return str(request.param)


def _outcome(data: bytes) -> object:
    """What reading ``data`` gives: the SEC, or the error's code and line."""
    from sec_format.core.errors import InvalidSEC

    try:
        return from_graphml_bytes(data, "m.graphml")
    except ReadError as exc:
        return exc.diagnostics[0].code, exc.location.line
    except InvalidSEC as exc:
        return "invalid", str(exc)
    # anything else (a crash) fails the test


def test_parser_options_are_the_hardened_ones() -> None:
    assert xmlsafe.PARSER_OPTIONS == dict(resolve_entities=False, no_network=True, load_dtd=False,
                                          dtd_validation=False, huge_tree=False)
    p = xmlsafe.make_parser()
    assert p.resolvers is not None  # an lxml parser, built per use


@pytest.mark.parametrize("name, code, line", CASES)
def test_reader_rejects_with_code_and_line(hostile: Path, name: str, code: str, line: int | None, mode: str) -> None:
    path = hostile / name
    with pytest.raises(ReadError) as info:
        read_graphml(path)
    loc = info.value.location
    assert info.value.diagnostics[0].code == code, str(info.value)
    assert loc.file == str(path)
    assert loc.line == line, str(info.value)


@pytest.mark.parametrize("name, code, line", CASES)
def test_cli_exits_non_zero_naming_file_and_line(hostile: Path, name: str, code: str, line: int | None) -> None:
    path = str(hostile / name)
    for args in (["show", path], ["validate", path], ["convert", path, path + ".json"]):
        r = CliRunner().invoke(cli, args)
        assert r.exit_code == 2, (args, r.output)
        assert "Traceback" not in r.output
        where = f"{path}:{line}" if line else path
        assert where in r.output and f"[{code}]" in r.output
    assert not Path(path + ".json").exists()


def test_nothing_from_outside_the_file_is_read(hostile: Path) -> None:
    secret = Path("/etc/passwd").read_text(errors="replace") if Path("/etc/passwd").exists() else "root:"
    first = secret.splitlines()[0] if secret else "root:"
    for name in ("xxe.graphml", "xinclude.graphml"):
        r = CliRunner().invoke(cli, ["show", str(hostile / name)])
        assert first not in r.output
    # XInclude is never processed: the include elements are inert foreign markup
    sec = read_graphml(hostile / "xinclude.graphml")
    assert sec.n_events == 1 and sec.node("a").role == "hand"
    assert all(first not in str(a.to_dict()) for a in sec.annotations)
    assert sec.node("b").label is None


def test_doctype_after_comments_and_in_memory_input() -> None:
    data = b'<?xml version="1.0"?>\n<!-- one -->\n<!-- two\n lines -->\n<!DOCTYPE x>\n<graphml/>'
    with pytest.raises(ReadError, match="DOCTYPE") as info:
        from_graphml_bytes(data, "mem.graphml")
    assert info.value.location.line == 5 and info.value.location.file == "mem.graphml"
    with pytest.raises(ReadError, match="DOCTYPE"):
        xmlsafe.parse(data)


def test_every_truncation_of_a_sheet_file_is_a_clean_error(data_dir: Path, mode: str) -> None:
    data = (data_dir / "graphml" / "stir.graphml").read_bytes()
    for cut in range(1, len(data) - 12, 97):
        with pytest.raises(ReadError) as info:
            from_graphml_bytes(data[:cut], "cut.graphml")
        assert info.value.diagnostics[0].code == "xml-syntax"
        assert cut < 40 or info.value.location.line is not None


def test_undeclared_key_in_our_own_sheets_is_found(data_dir: Path, mode: str) -> None:
    """The reader of our own sheets hands an irregular graph to the careful one, which names the line."""
    text = (data_dir / "graphml" / "stir.graphml").read_text()
    lines = text.splitlines()
    k = next(i for i, l in enumerate(lines) if "<node id=\"e001:hand\"" in l and "pose_x" in l)
    lines[k] = lines[k].replace('key="pose_x"', 'key="nope"')
    with pytest.raises(ReadError) as info:
        from_graphml_bytes("\n".join(lines).encode(), "t.graphml")
    assert info.value.diagnostics[0].code == "undeclared-key" and info.value.location.line == k + 1
    lines = text.splitlines()
    lines[k] = lines[k].replace('<data key="pose_y">0</data>', '')
    with pytest.raises(ReadError, match="pose_y missing") as info:
        from_graphml_bytes("\n".join(lines).encode(), "t.graphml")
    assert info.value.location.line == k + 1


def test_maniac_xml_goes_through_the_same_parser(data_dir: Path) -> None:
    path = data_dir / "maniac" / "hostile" / "xxe_GraphML.xml"
    with pytest.raises(ReadError) as info:
        read_keyframe_xml(path)
    assert info.value.diagnostics[0].code == "xml-doctype" and info.value.location.line == 2


def test_subprocess_cli_has_no_traceback(hostile: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "sec_format.cli", "show", str(hostile / "billion_laughs.graphml")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and "billion_laughs.graphml:2" in r.stderr


def test_own_sheet_path_is_no_weaker_than_the_careful_one(data_dir: Path, mode: str) -> None:
    """Our own sheets with an undeclared key on a plain node, or a graph hidden in the header, are not accepted."""
    text = (data_dir / "graphml" / "stir.graphml").read_text()
    plain = '<node id="e000:cup"><data key="sec_id">cup</data><data key="role">object</data>'
    assert plain in text
    bad = text.replace(plain, plain.replace('key="role"', 'key="bogus"'), 1)
    with pytest.raises(ReadError) as info:
        from_graphml_bytes(bad.encode(), "t.graphml")
    assert info.value.diagnostics[0].code == "undeclared-key"
    first = text.index("  <graph ")
    moved = text[:first] + text[first:].replace("  <graph ", "<graph ", 1)  # first graph now "in the header"
    sec = from_graphml_bytes(moved.encode(), "t.graphml")
    assert sec == from_graphml_bytes(text.encode())


def _located(text: str, needle: str, graph: str) -> tuple[ReadError, int]:
    """The ReadError of our sheets edited to ``text``, and the line of ``needle`` in graph ``graph``."""
    lines = text.splitlines()
    start = next(i for i, ln in enumerate(lines) if f'<graph id="{graph}"' in ln)
    line = next(i for i, ln in enumerate(lines[start:], start) if needle in ln) + 1
    with pytest.raises(ReadError) as info:
        from_graphml_bytes(text.encode(), "t.graphml")
    return info.value, line


def test_sheets_1_1_whose_graphs_contradict_the_first_are_refused(data_dir: Path, mode: str) -> None:
    """What every graph repeats of the document (sec_manipulation ...) must be what the first graph says."""
    text = (data_dir / "graphml" / "stir.graphml").read_text()
    second = text.index('<graph id="e002"')
    bad = text[:second] + text[second:].replace('<data key="g_sec_manipulation">Stir</data>',
                                                '<data key="g_sec_manipulation">Cut</data>', 1)
    err, line = _located(bad, '<graph id="e002"', "e002")
    assert err.diagnostics[0].code == "graphml-contradiction" and err.location.line == line
    assert "graph e002 has sec_manipulation 'Cut', but the sheets' first graph 'Stir'" in str(err)


@pytest.mark.parametrize("edit, code, says", [  # edit: old text, new text, the node whose line is named
    (("<data key=\"sec_id\">spoon</data>", "<data key=\"sec_id\">ghost</data>", "e001:spoon"), "graphml",
     "node 'e001:spoon' stands for the node 'ghost' (sec_id), which the node list of the sheets (sec_nodes) does "
     "not hold"),
    (("<data key=\"sec_id\">cup</data>", "<data key=\"sec_id\">spoon</data>", "e001:cup"), "duplicate-id",
     "nodes 'e001:spoon' and 'e001:cup' of graph e001 both stand for the node 'spoon'"),
])
def test_sheets_1_1_nodes_are_found_by_sec_id(data_dir: Path, mode: str, edit: tuple[str, str, str], code: str,
                                               says: str) -> None:
    """A node's SEC id is its sec_id data: one the node list lacks, or two nodes for one, is a located error."""
    text = (data_dir / "graphml" / "stir.graphml").read_text()
    at = text.index('<graph id="e001"')
    bad = text[:at] + text[at:].replace(edit[0], edit[1], 1)
    err, line = _located(bad, f'<node id="{edit[2]}"', "e001")
    assert err.diagnostics[0].code == code and err.location.line == line and says in str(err), str(err)


@pytest.mark.parametrize("name", ["graphml/stir.graphml", "graphml/sequence.graphml",
                                  "maniac/training/PUSHING_SECs/Pushing_01/GraphML.xml"])
def test_mutated_files_fail_cleanly(data_dir: Path, tmp_path: Path, name: str) -> None:
    """Random damage (bytes changed, lines dropped or repeated) gives a SEC or a located error, never a crash."""
    import random

    from sec_format.core.errors import InvalidSEC

    original = (data_dir / name).read_bytes()
    rnd = random.Random(4)
    reader = read_keyframe_xml if name.endswith("GraphML.xml") else read_graphml
    for trial in range(120):
        data = bytearray(original)
        kind = trial % 3
        if kind == 0:
            for _ in range(rnd.randint(1, 4)):
                data[rnd.randrange(len(data))] = rnd.choice(b'<>&"/=x0 \n\x00\xff')
        else:
            lines = bytes(data).split(b"\n")
            i = rnd.randrange(len(lines))
            lines[i:i + 1] = [] if kind == 1 else [lines[i], lines[i]]
            data = bytearray(b"\n".join(lines))
        path = tmp_path / f"mutated-{trial}.xml"
        path.write_bytes(bytes(data))
        try:
            reader(path)
        except ReadError as exc:
            assert exc.location.file == str(path)
        except InvalidSEC:
            pass


@pytest.mark.parametrize("name", ["graphml/stir.graphml", "graphml/sequence.graphml"])
def test_whole_and_streamed_reads_agree_on_damaged_files(data_dir: Path, monkeypatch: pytest.MonkeyPatch,
                                                         name: str) -> None:
    """Parsing a file whole or streaming it gives the same SEC, or both an error with a line.

    (With two problems in one file the two may name different ones: parsed whole,
    a syntax error anywhere comes first; streamed, whatever comes first in the file.)
    """
    import random

    from sec_format.converters import graphml_read

    original = (data_dir / name).read_bytes()
    rnd = random.Random(7)
    for trial in range(150):
        data = bytearray(original)
        if trial % 2:
            for _ in range(rnd.randint(1, 3)):
                data[rnd.randrange(len(data))] = rnd.choice(b'<>&"/=x0 \n')
        else:
            lines = bytes(data).split(b"\n")
            i = rnd.randrange(len(lines))
            lines[i:i + 1] = [] if trial % 4 else [lines[i], lines[i]]
            data = bytearray(b"\n".join(lines))
        monkeypatch.setattr(graphml_read, "STREAM_FROM", 1 << 40)
        whole = _outcome(bytes(data))
        monkeypatch.setattr(graphml_read, "STREAM_FROM", 0)
        streamed = _outcome(bytes(data))
        if isinstance(whole, tuple) or isinstance(streamed, tuple):
            assert isinstance(whole, tuple) and isinstance(streamed, tuple), (trial, whole, streamed)
            assert whole[0] == "invalid" or whole[1] is not None or whole == streamed, (trial, whole)
        else:
            assert whole == streamed, trial
