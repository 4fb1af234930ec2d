"""The fuzz campaign of issue 10 in the test suite: a short run always, a long one with --runslow.

The campaign itself is :mod:`fuzz_campaign`; ``bench/fuzz.py`` runs it at any
length and prints counts per format and outcome. The known failures (open
points of issue 10, fixed elsewhere) are data: ``tests/fuzz_known.json``.
"""

from __future__ import annotations

import gzip
import json
import random
import subprocess
import sys
from pathlib import Path

import pytest

import fuzz_campaign as fc
import fuzz_commands as fcmd

HERE = Path(__file__).parent


def _explain(report: fc.Report) -> str:
    lines = report.lines(fc.load_known())
    for m, result in report.failures[:10]:
        f = result["findings"][0]
        lines.append(f"{m.fmt} from {m.seed} by {m.ops}: {f['kind']} in {f['command']}: {f['detail']}")
    return "\n".join(lines)


def test_short_campaign(tmp_path: Path) -> None:
    """A few hundred mutants of every format through the CLI: nothing outside the known failures."""
    report = fc.campaign(200, seed=20261215, save=tmp_path)
    assert report.mutants == 200
    assert {f for f, _ in report.counts} == set(fc.FORMATS)
    assert not report.failures, _explain(report)


@pytest.mark.slow
def test_long_campaign(tmp_path: Path) -> None:
    report = fc.campaign(3000, seed=7, save=tmp_path)
    assert not report.failures, _explain(report)


def _explain_commands(report: fcmd.Report) -> str:
    lines = report.table()
    for rec in report.failures[:10]:
        f = rec["findings"][0]
        lines.append(f"mutant {rec['i']}: {rec['kind']} from {rec['seed']} by {rec['ops']}: {f['kind']} in "
                     f"{rec['command']}: {f['detail'][:300]}")
    return "\n".join(lines)


#: the input kinds of the command campaign: the SEC formats and the inputs that are no SEC document
COMMAND_KINDS = set(fc.FORMATS) | set(fcmd.KIND_COMMANDS)


def _fresh_campaign(n: int, seed: int, save: Path, jobs: int = 1) -> "fcmd.Report":
    """``fcmd.campaign`` in a fresh interpreter: its runs are forks, and a fork of this test process (whose
    earlier tests may have left threads behind, holding locks) can hang before it starts (seen under xdist:
    every run past 20 s with no CPU time)."""
    import pickle

    out = save / "report.pickle"
    code = (f"import pickle, sys; from pathlib import Path; sys.path.insert(0, {str(HERE)!r}); "
            f"import fuzz_commands as f; r = f.campaign({n}, seed={seed}, jobs={jobs}, save=Path({str(save)!r})); "
            f"open({str(out)!r}, 'wb').write(pickle.dumps(r))")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=HERE.parent, stdin=subprocess.DEVNULL)
    report: fcmd.Report = pickle.loads(out.read_bytes())
    return report


def test_short_command_campaign(tmp_path: Path) -> None:
    """A mutant of every input kind through the other commands (forked runs): no failure."""
    report = _fresh_campaign(len(COMMAND_KINDS), 20261222, tmp_path)
    assert report.mutants == len(COMMAND_KINDS)
    assert {kind for _, kind in report.cells} == COMMAND_KINDS
    assert not report.failures, _explain_commands(report)


@pytest.mark.slow
def test_long_command_campaign(tmp_path: Path) -> None:
    report = _fresh_campaign(2000, 11, tmp_path, jobs=2)
    assert not report.failures, _explain_commands(report)


@pytest.mark.parametrize("out, err, code, canary, kinds", [
    ("", "x.json: error: bad [bad-json]\n", 2, False, []),
    ("", "", 2, False, ["silent-failure"]),
    ("\x1b]0;pwned\x07", "", 0, False, ["raw-control"]),
    ("", "sec query: error: internal error: KeyError: 'x' [internal]\n", 70, False, ["internal-error"]),
    ("[]", "", 0, True, ["federation"]),
])
def test_the_command_oracles_catch_what_they_must(tmp_path: Path, out: str, err: str, code: int, canary: bool,
                                                  kinds: list[str]) -> None:
    case = tmp_path / "case" / "run"
    case.mkdir(parents=True)
    if canary:
        (case / ".canary").write_text("hit")
    run = fcmd.Run(code, None, 0.1, 0.1, 1 << 20, out, err, False)
    before = fcmd._files_under(case.parent)
    found = fcmd.judge(case, fcmd.Input("sparql", {}, "q.rq", "x"), ["query", "ASK {}"], run, before,
                       fc.allowed_exit_codes())
    assert [f.kind for f in found] == kinds


def test_the_command_oracle_catches_a_file_written_outside_the_run(tmp_path: Path) -> None:
    case = tmp_path / "case" / "run"
    case.mkdir(parents=True)
    before = fcmd._files_under(case.parent)
    (case.parent / "PWNED.ttl").write_text("x")
    run = fcmd.Run(0, None, 0.1, 0.1, 1 << 20, "", "", False)
    found = fcmd.judge(case, fcmd.Input("manifest", {}, "m.csv", "x"), ["convert", "--manifest", "m.csv"], run,
                       before, fc.allowed_exit_codes())
    assert [f.kind for f in found] == ["escaped-output"]


@pytest.mark.parametrize("hangs_again, cpu, second_cap", [(False, 0.5, 1.0), (True, 0.5, 1.0), (True, 0.1, 3.0)])
def test_a_run_past_the_time_cap_is_run_once_more(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                  hangs_again: bool, cpu: float, second_cap: float) -> None:
    """A time-out is a finding only when the run, on a fresh copy of its case, times out again; a run that got
    less than half a core (``cpu`` seconds in its 1 s) has three caps the second time."""
    calls: list[bool] = []
    caps: list[float] = []

    def fake_run_one(run_dir: Path, inp: fcmd.Input, argv: list[str], memory_cap: int, time_cap: float) -> fcmd.Run:
        assert (run_dir / "q.rq").read_text() == "ASK {}"  # each run gets its own copy of the input
        (run_dir / "q.rq").write_text("spoiled")
        timed_out = not calls or hangs_again
        calls.append(timed_out)
        caps.append(time_cap)
        return fcmd.Run(-1 if timed_out else 0, None, time_cap if timed_out else 0.1, cpu, 1 << 20, "true\n", "",
                        timed_out)

    monkeypatch.setattr(fcmd, "run_one", fake_run_one)
    inp = fcmd.Input("sparql", {"q.rq": b"ASK {}"}, "q.rq", "x")
    command = sorted(fcmd.commands_of("sparql"))[0]
    rec = fcmd.run_mutant(0, inp, command, tmp_path, [], fc.allowed_exit_codes(), 1 << 30, 1.0, None)
    assert calls == [True, hangs_again] and caps == [1.0, second_cap]
    assert rec["first_timeout"]["seconds"] == 1.0
    assert rec["exit"] == ("timeout" if hangs_again else "0")
    assert ("timeout" in [f["kind"] for f in rec["findings"]]) is hangs_again
    report = fcmd.Report()
    report.add(rec)
    assert report.retried == (0 if hangs_again else 1)


def test_mutants_are_reproducible() -> None:
    """The same seed makes the same mutants (a failure can be rerun from its seed)."""
    seeds = fc.seed_corpus(random.Random(1))

    def some(seed: int) -> list[bytes]:
        rng = random.Random(seed)
        return [b"".join(fc.mutate(s, rng, seeds).files.values()) for s in seeds[:40]]

    assert some(5) == some(5)
    assert some(5) != some(6)


def test_every_format_has_valid_seeds_that_round_trip(tmp_path: Path) -> None:
    """The seeds include valid documents in every format, and the round-trip oracle holds for them."""
    seeds = fc.seed_corpus(random.Random(3))
    by_fmt: dict[str, fc.Mutant] = {}
    for s in seeds:
        if s.seed.startswith("generated-1.") or "Hiding_01" in s.seed:
            by_fmt.setdefault(s.fmt, s)
    assert set(by_fmt) == set(fc.FORMATS)
    for fmt, s in by_fmt.items():
        result = fc.run_mutant(s, tmp_path)
        assert result["outcome"] == "valid", (fmt, result)
        assert result["findings"] == [], (fmt, result)


@pytest.mark.parametrize("argv, code, out, err, kinds", [
    (["validate", "x.json"], 0, "x.json: valid\n", "", []),
    (["validate", "x.json"], 2, "", "Traceback (most recent call last):\n  File ...\nKeyError: 'H'\n", ["traceback"]),
    (["validate", "x.json"], 2, "", "sec: internal error: KeyError: 'H'\n", ["internal-error"]),
    (["validate", "x.json"], 3, "", "x.json: error: no such file [unreadable]\n", ["exit-code"]),
])
def test_the_oracle_catches_what_it_must(argv: list[str], code: int, out: str, err: str, kinds: list[str]) -> None:
    allowed = {0, 1, 2}
    assert [f.kind for f in fc._judge(argv, code, out, err, allowed)] == kinds


def test_exit_codes_come_from_the_cli_plumbing() -> None:
    from sec_format.commands import _common

    codes = fc.allowed_exit_codes()
    assert {0, _common.EXIT_INVALID, _common.EXIT_UNREADABLE} <= codes


def test_half_written_output_is_caught(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A writer that leaves a partial file behind on failure is reported (the oracle can fail)."""
    import sec_format.core.document as document

    def leaky_dump(sec: object, fp: object) -> None:
        Path(str(fp)).write_text("{\"format\": \"sec\", ")
        raise ValueError("disk full")

    monkeypatch.setattr(document, "dump", leaky_dump)
    seed = next(s for s in fc.seed_corpus(random.Random(0)) if s.fmt == "json" and "fundamental" in s.seed)
    result = fc.run_mutant(seed, tmp_path, roundtrip=False)
    assert "half-written" in [f["kind"] for f in result["findings"]], result


@pytest.fixture(scope="module")
def worker() -> object:
    """One campaign worker process (memory cap, its own stderr) for the reproducers."""
    w = fc.Worker()
    yield w
    w.stop()


@pytest.mark.parametrize("kid", [pytest.param(k["id"], marks=[pytest.mark.slow] if k.get("slow") else [])
                                 for k in fc.load_known() if k.get("campaign") != "commands"])
def test_known_failure_still_reproduces(kid: str, worker: fc.Worker) -> None:
    """Each known failure's reproducer still fails as described; once its point is fixed this test says
    so, and the entry is to be deleted from tests/fuzz_known.json. (Slow ones, time-outs, need --runslow.)"""
    entry = next(k for k in fc.load_known() if k["id"] == kid)
    repro = HERE / entry["repro"]["file"]
    fmt = entry["repro"]["format"]
    data = gzip.decompress(repro.read_bytes()) if repro.suffix == ".gz" else repro.read_bytes()
    m = fc.Mutant(fmt, {fc.FORMATS[fmt]: data}, str(repro))
    result = worker.run(m, timeout=10 * fc.TIME_CAP)
    matched = [f for f in result["findings"] if fc.classify(fmt, f, [entry]) == kid]
    if not result["findings"]:
        pytest.fail(f"point {entry['point']} looks fixed: {repro.name} no longer fails; delete the entry "
                    f"{kid!r} from tests/fuzz_known.json (and {repro.parent.name}/)")
    assert matched, f"{kid}: the reproducer fails otherwise than described: {json.dumps(result['findings'])[:500]}"


def test_known_failures_name_their_points() -> None:
    for k in fc.load_known():
        assert {"id", "point", "match", "repro"} <= set(k), k
        if k.get("campaign") == "commands":
            assert (HERE / k["repro"]["folder"] / "finding.json").is_file(), k
        else:
            assert (HERE / k["repro"]["file"]).is_file(), k


@pytest.mark.slow
@pytest.mark.parametrize("kid", [k["id"] for k in fc.load_known() if k.get("campaign") == "commands"])
def test_known_command_failure_still_reproduces(kid: str) -> None:
    """Each known failure of the command campaign still fails as described (they are time-outs: --runslow)."""
    entry = next(k for k in fc.load_known() if k["id"] == kid)
    (rec,) = fcmd.rerun([HERE / entry["repro"]["folder"]])
    if not rec["findings"]:
        pytest.fail(f"{kid} looks fixed: delete its entry from tests/fuzz_known.json (and its folder)")
    assert rec["label"] == f"known:{kid}", rec


# --------------------------------------------------------------- found by the campaign, fixed here
def test_numbers_beyond_a_double_are_refused_where_they_are(tmp_path: Path) -> None:
    """A 400-digit integer: in a document a non-finite error with its path (no writer could write it back),
    in an MCAP transform a bad message naming the record, never an OverflowError."""
    doc = {"format": "sec", "version": "1.0", "id": "x", "nodes": [{"id": "H", "role": "hand"},
           {"id": "o", "role": "object"}], "events": [{"time": 10 ** 400}, {"time": 2}, {"time": 3}],
           "rows": [{"pair": ["H", "o"], "relations": "NTN"}], "meta": {"k": -(10 ** 400)}}
    bad = tmp_path / "big.json"
    bad.write_text(json.dumps(doc))
    for path, code, words in ((bad, 1, "which a double cannot hold [non-finite]"),
                              (HERE / "data" / "fuzz" / "fixed" / "huge-int-quaternion.mcap", 2, "[bad-message]")):
        proc = subprocess.run([sys.executable, "-m", "sec_format.cli", "validate", str(path)], capture_output=True,
                              text=True, cwd=HERE.parent)
        assert proc.returncode == code and words in proc.stderr and "internal" not in proc.stderr, proc.stderr


def test_graphml_number_beyond_a_double_is_a_clear_error(tmp_path: Path) -> None:
    """A 400-digit integer in a pose is a bad-value error at its line, not an OverflowError."""
    from sec_format.converters.graphml import read_graphml
    from sec_format.core.errors import ReadError

    text = (HERE / "data" / "graphml" / "stir.graphml").read_text()
    key = '<data key="pose_x">'
    assert key in text
    start = text.index(key) + len(key)
    end = text.index("<", start)
    bad = tmp_path / "huge.graphml"
    bad.write_text(text[:start] + "1" + "0" * 400 + text[end:])
    with pytest.raises(ReadError) as err:
        read_graphml(bad)
    assert "out of the range of a double" in str(err.value) and err.value.location.line


def test_graphml_time_beyond_a_double_is_a_clear_error(tmp_path: Path) -> None:
    """A 400-digit event time (typed double) is a bad-value error at its line, not an OverflowError."""
    from sec_format.converters.graphml import read_graphml
    from sec_format.core.errors import ReadError

    text = (HERE / "data" / "graphml" / "stir.graphml").read_text()
    key = '<data key="g_time">'
    start = text.index(key) + len(key)
    bad = tmp_path / "huge-time.graphml"
    bad.write_text(text[:start] + "1" + "0" * 400 + text[text.index("<", start):])
    with pytest.raises(ReadError, match="out of the range of a double") as err:
        read_graphml(bad)
    assert err.value.location.line


def test_accepted_limits_are_not_failures() -> None:
    m = fc.Mutant("json", {"doc.json": b"{}"}, "x")
    finding = {"kind": "writer-refused", "command": "convert to text",
               "detail": "sec: node id 'tea bag' cannot be written in the text table (spaces, '#' or '=')"}
    label, bad = fc.judge(m, {"outcome": "valid", "findings": [finding]}, [])
    assert bad == [] and label == "valid, accepted:text-table-ids"
    other = dict(finding, command="convert to turtle", detail="sec: cannot write")
    label, bad = fc.judge(m, {"outcome": "valid", "findings": [other]}, [])
    assert label == "FAIL:writer-refused" and bad == [other]


def test_graphml_pose_numbers_declared_as_strings_are_numbers() -> None:
    """Found by the campaign: a pose component whose <key> lacks attr.type (so string), in a file read by the
    careful path (another key declared for="long"), gave a pose holding the text "0.0"; no writer's output
    could be read back. It is read as a number."""
    from sec_format.converters.graphml import read_graphml
    from sec_format.core.document import dumps, loads

    sec = read_graphml(HERE / "data" / "fuzz" / "fixed" / "untyped-pose-key.graphml")
    values = [v for a in sec.annotations if a.pose and a.pose.orientation for v in a.pose.orientation]
    assert values and all(type(v) in (int, float) for v in values)
    assert loads(dumps(sec)) == sec


def test_graphml_structured_data_keeps_its_declared_type(tmp_path: Path) -> None:
    """A <data> with element content (as yEd writes) is converted by its key's attr.type like plain text:
    an event time read from it is a number, so the document it gives can be written and read back."""
    from sec_format.converters.graphml import read_graphml
    from sec_format.core.errors import ReadError

    text = (HERE / "data" / "graphml" / "stir.graphml").read_text()
    key = '<data key="g_time">'
    assert key in text
    start = text.index(key) + len(key)
    end = text.index("</data>", start)
    value = text[start:end]
    wrapped = tmp_path / "wrapped.graphml"
    wrapped.write_text(text[:start] + f"<y:Label xmlns:y='http://x'>{value}</y:Label>" + text[end:])
    sec = read_graphml(wrapped)
    assert isinstance(sec.events[0].time, float)
    bad = tmp_path / "wrapped-bad.graphml"
    bad.write_text(text[:start] + "<y:Label xmlns:y='http://x'>soon</y:Label>" + text[end:])
    with pytest.raises(ReadError, match="soon"):
        read_graphml(bad)


def test_annotation_values_outside_the_enumerations_are_errors() -> None:
    """Found by the campaign: a GraphML sheet with hand shape '0x10' was valid, and no writer could write it
    readably. The SEC's own checks (for every reader, not only the JSON Schema's) reject it."""
    import sec_format as sf
    from sec_format.core.errors import InvalidSEC
    from sec_format.converters.graphml import read_graphml

    with pytest.raises(InvalidSEC, match="hand shape '0x10'"):
        read_graphml(HERE / "data" / "fuzz" / "fixed" / "bad-hand-shape.graphml")
    base = sf.SEC.from_rows({"hand,cup": "NTN"}, nodes={"hand": "hand", "cup": "object"})
    with pytest.raises(InvalidSEC, match="trajectory pattern 'wobbly'"):
        base.replace(annotations=[sf.Annotation(1, "hand", trajectory=sf.Trajectory("wobbly", False))])
    with pytest.raises(InvalidSEC, match="annotation-value|hand shape"):
        base.replace(annotations=[sf.Annotation(1, "hand", hand_shape="claw")])


def test_graphml_node_list_fields_are_typed() -> None:
    """Found by the campaign: a node label that is a JSON number in sec_nodes made a SEC no writer could write
    readably (and an internal error in the GraphML writer). It is a clear error naming the field."""
    from sec_format.converters.graphml import read_graphml
    from sec_format.core.errors import ReadError

    with pytest.raises(ReadError, match="sec_nodes/sec_rows malformed.*label"):
        read_graphml(HERE / "data" / "fuzz" / "fixed" / "node-label-number.graphml")


# --------------------------------------------------------------- found by the command campaign (issue 22)
def _under_hard_memory_limit(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """``sec ARGS`` with RLIMIT_AS at 2 GiB, soft and hard (as ``ulimit -v`` sets it, and the campaign)."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (fc.MEMORY_CAP, fc.MEMORY_CAP))

    return subprocess.run([sys.executable, "-m", "sec_format.cli", *args], capture_output=True, text=True,
                          preexec_fn=limit, cwd=cwd or HERE.parent, stdin=subprocess.DEVNULL, timeout=300)


def test_a_store_is_read_under_a_hard_memory_limit_below_sec_store_memory(tmp_path: Path) -> None:
    """Found by the command campaign: under a hard RLIMIT_AS below SEC_STORE_MEMORY (8 GiB by default), the
    store reader's setrlimit was refused, so every store read, of a sound store too, was 'damaged or
    unreadable (its reader ended with exit status 70)'. The reader now takes at most the hard limit."""
    store = tmp_path / "s.oxi"
    docs = [str(HERE / "data" / "fundamental" / n) for n in ("hide.json", "break.json")]
    assert subprocess.run([sys.executable, "-m", "sec_format.cli", "store", "add", str(store), *docs, "-q"],
                          capture_output=True, text=True, cwd=HERE.parent).returncode == 0
    for args in (["store", "check", str(store)], ["store", "info", str(store)],
                 ["query", "--store", str(store), "--name", "corpus-tools"]):
        p = _under_hard_memory_limit(*args)
        assert p.returncode == 0, (args, p.stderr)
        assert "damaged" not in p.stderr, p.stderr


@pytest.mark.parametrize("mutant, command, words", [
    ("manifest-long-field.csv.gz", "classify", ":1: error: not a readable CSV manifest (field larger than field limit"),
    ("manifest-deep-line.jsonl.gz", "convert", ":5: error: not JSON (JSON nested deeper than"),
])
def test_a_damaged_manifest_is_a_located_error(tmp_path: Path, mutant: str, command: str, words: str) -> None:
    """Found by the command campaign: a CSV manifest with a field over the csv module's limit (131,072
    characters) and a JSON Lines manifest with a line nested 50,000 deep were internal errors (csv.Error,
    RecursionError), exit 70. Each is an error naming the manifest and its line, exit 2."""
    manifest = tmp_path / mutant[:-3]
    manifest.write_bytes(gzip.decompress((HERE / "data" / "fuzz" / "fixed" / mutant).read_bytes()))
    (tmp_path / "docs").mkdir()
    for name in ("break.json", "construct.json", "destroy.json"):
        (tmp_path / "docs" / name).write_bytes((HERE / "data" / "fundamental" / name).read_bytes())
    argv = [command, "--manifest", str(manifest)] + (["--output-dir", str(tmp_path / "out")] if command == "convert" else [])
    p = subprocess.run([sys.executable, "-m", "sec_format.cli", *argv], capture_output=True, text=True,
                       cwd=HERE.parent, stdin=subprocess.DEVNULL)
    assert p.returncode == 2, p.stderr
    assert p.stderr.startswith(f"{manifest}{words}"), p.stderr
    assert "internal" not in p.stderr


def _fixed_mutant(tmp_path: Path, name: str) -> Path:
    """A mutant the command campaign found, kept gzipped under data/fuzz/fixed/, as a file again."""
    path = tmp_path / name[:-3]
    path.write_bytes(gzip.decompress((HERE / "data" / "fuzz" / "fixed" / name).read_bytes()))
    return path


def _read_model_meta(path: Path) -> object:
    import sec_format as sf
    from sec_format.recognition.model_file import model_meta_diagnostics

    return model_meta_diagnostics(sf.load(path))


def _read_plan(path: Path) -> object:
    from sec_format.execution.planning import load_plan

    return load_plan(path)


def _read_sec(path: Path) -> object:
    import sec_format as sf

    return sf.load(path)


@pytest.mark.parametrize("mutant, read, words", [
    ("long-pair-list.json.gz", _read_sec, "not matching the schema, not explained one by one"),
    ("model-meta-long-lists.json.gz", _read_model_meta, "is not of type 'string'"),
    ("plan-long-segment-end.json.gz", _read_plan, "is not of type"),
])
def test_a_list_of_100000_bad_values_is_refused_without_making_100000_errors(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, mutant: str, read: object, words: str) -> None:
    """Found by the command campaign: one list of 100,000 bad values (a row's pair, a model's anchor row and
    column weights, a plan segment's end) made jsonschema build an error object per value: sec render,
    classify --models, plan and simulate ran past 20 s (4 to 5 s of CPU each). Readers stop at the first
    errors (one element's errors count against the document's limit)."""
    from jsonschema import exceptions

    made = [0]
    init = exceptions._Error.__init__

    def counting(self: object, *args: object, **kw: object) -> None:
        made[0] += 1
        init(self, *args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(exceptions._Error, "__init__", counting)
    path = _fixed_mutant(tmp_path, mutant)
    try:
        result = read(path)  # type: ignore[operator]
        text = " ".join(d.message for d in result)  # type: ignore[attr-defined]
    except ValueError as exc:
        text = str(exc)
    assert words in text, text[:500]
    assert made[0] < 5000, f"{made[0]} schema errors made"


def test_a_plan_requirement_is_checked_before_the_simulation(tmp_path: Path) -> None:
    """Found by the command campaign: a plan whose trajectory requirement lacks a segment's 'to' was accepted,
    and sec simulate ended in KeyError: 'to' (exit 70) after the run. The plan schema states the requirements'
    values, so it is a plan-schema error at its JSON path, before anything runs."""
    from sec_format.core.errors import ReadError

    path = _fixed_mutant(tmp_path, "plan-requirement-without-to.json.gz")
    with pytest.raises(ReadError) as err:
        _read_plan(path)
    d = err.value.diagnostics[0]
    assert d.code == "plan-schema" and "'to' is a required property" in d.message, d
    assert d.location.path == ("requirements", 0, "value", "segments", 1)


def test_a_pair_of_100000_valid_ids_is_not_walked_id_by_id(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Found by the command campaign: a row whose pair holds 100,002 ids (each valid) made jsonschema resolve
    the id definition 100,000 times (about 4 s of CPU; classify and similarity ran past 20 s on a loaded
    machine). A list the schema caps (maxItems) is checked cut one past its cap: the same error."""
    from referencing import _core

    lookups = [0]
    lookup = _core.Resolver.lookup

    def counting(self: object, ref: str) -> object:
        lookups[0] += 1
        return lookup(self, ref)  # type: ignore[arg-type]

    monkeypatch.setattr(_core.Resolver, "lookup", counting)
    path = _fixed_mutant(tmp_path, "long-pair-of-ids.json.gz")
    with pytest.raises(ValueError, match=r"\$\.rows\[2\]\.pair: error: .* is too long"):
        _read_sec(path)
    assert lookups[0] < 5000, f"{lookups[0]} references resolved"


def test_a_scene_list_of_487000_numbers_is_not_walked_number_by_number(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """Found by the command campaign: a scene whose hand base holds 487,213 numbers (the schema caps it at 3)
    made jsonschema check every number (4.6 s of CPU for sec plan). Capped lists are checked cut one past
    their cap, in scenes, plans and model files too: the same error, at the same path."""
    from sec_format.core.schema import schema_validator
    from sec_format.execution.scene import load_scene

    checks = [0]
    cls = type(schema_validator("scene"))
    is_type = cls.is_type

    def counting(self: object, instance: object, type_: str) -> bool:
        checks[0] += 1
        return is_type(self, instance, type_)  # type: ignore[arg-type]

    monkeypatch.setattr(cls, "is_type", counting)
    path = _fixed_mutant(tmp_path, "scene-long-hand-base.json.gz")
    with pytest.raises(ValueError, match=r"\$\.hand\.base: error: .* is too long"):
        load_scene(path)
    assert checks[0] < 50_000, f"{checks[0]} type checks"


def test_resuming_from_a_parquet_results_file_leaves_memory_for_the_inputs(tmp_path: Path) -> None:
    """Found by the command campaign (mutant 8935 of seed 22; issue 22 item 11): after ``--resume`` read a
    Parquet results file, Arrow's default allocator (mimalloc) held about 1 GiB of address space, so under a
    2 GiB ``ulimit -v`` every input then failed with ``MemoryError [failed]``. Results files are read and
    written with the system allocator: the three inputs are validated."""
    pytest.importorskip("pyarrow")
    (tmp_path / "goods").mkdir()
    for name in ("break.json", "construct.json", "destroy.json"):
        (tmp_path / "goods" / name).write_bytes((HERE / "data" / "fundamental" / name).read_bytes())
    results = tmp_path / "r.parquet"
    results.write_bytes((HERE / "data" / "fuzz" / "fixed" / "resume-damaged-records.parquet").read_bytes())
    p = _under_hard_memory_limit("validate", "goods", "--results", "r.parquet", "--resume", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "MemoryError" not in p.stderr and "3 inputs, 3 done" in p.stderr, p.stderr


def test_a_model_whose_anchors_name_a_role_its_chain_does_not_give_is_refused(tmp_path: Path) -> None:
    """Found by the command campaign (seed 27, mutant 7046): a put-on-top model whose cube-base row was edited to
    never touch kept `secondary: base` in its anchors; the planner dropped base from the role model and
    `sec plan` ended in an internal error (KeyError). It is refused: exit 2, `plan-roles`, nothing written."""
    model = tmp_path / "model.json"
    model.write_bytes(gzip.decompress((HERE / "data" / "fuzz" / "fixed" / "model-roles-not-the-chains.json.gz")
                                      .read_bytes()))
    p = subprocess.run([sys.executable, "-m", "sec_format.cli", "plan", "model.json", "--scene",
                        str(HERE / "data" / "execution" / "scene-put-on-top.json"), "-o", "plan.json"],
                       capture_output=True, text=True, cwd=tmp_path, stdin=subprocess.DEVNULL, timeout=600)
    assert p.returncode == 2, p.stderr
    assert "give base a role that the model's SEC does not" in p.stderr and "[plan-roles]" in p.stderr, p.stderr
    assert not (tmp_path / "plan.json").exists()


@pytest.mark.parametrize("mutant, command, code, words", [
    ("model-segments-not-objects.json.gz", "anchors", 1, "requirements[0].value.segments[25]: error: 'X' is not of type 'object'"),
    ("model-std-not-numbers.json.gz", "anchors", 1, "requirements[1].value.std[25]: error: {} is not of type 'number'"),
    ("model-relative-pose-without-std.json.gz", "anchors", 1, "requirements[1].value: error: 'std' is a required property"),
    ("plan-whole-float-event.json.gz", "simulate", 0, ""),
    ("plan-segment-length-not-number.json.gz", "simulate", 2,
     "requirements[0].value.segments[0].length.mean: error: 'long' is not of type 'number'"),
    ("model-segment-speed-not-number.json.gz", "anchors", 1,
     "requirements[0].value.segments[0].speed.mean: error: [1] is not of type 'number'"),
])
def test_requirement_values_are_checked_before_they_are_used(tmp_path: Path, mutant: str, command: str, code: int,
                                                             words: str) -> None:
    """Found by the command campaign (seed 23): a model whose requirement values were not what the anchors
    write (segments that are no objects, a spread that is no number or none, seed 24) was an internal error in `sec anchors`
    (TypeError), and a plan whose trajectory segment named its key event as 2.0 (a JSON Schema integer)
    one in `sec simulate`; so was a segment's learned length or speed that is no number (seed 25, mutant
    7593). The model file's schema checks requirement values as the plan's does, and the success check reads
    whole floats as key-event indexes."""
    name = tmp_path / mutant[:-3]
    name.write_bytes(gzip.decompress((HERE / "data" / "fuzz" / "fixed" / mutant).read_bytes()))
    p = subprocess.run([sys.executable, "-m", "sec_format.cli", command, name.name, "-q"], capture_output=True,
                       text=True, cwd=tmp_path, stdin=subprocess.DEVNULL, timeout=600)
    assert p.returncode == code, p.stderr
    assert words in p.stderr and "internal" not in p.stderr, p.stderr
