"""Rules of a manipulation primitive and of a claimed manipulation (SPEC sections 2 and 8.1), on real files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import sec_format as sf
from sec_format.ontology import access as ontology
from sec_format.core.errors import Severity
from sec_format.recognition.primitive_rules import anchor_events
from sec_format.core.rules import DEFAULT_RULES, registered
from sec_format.core.validation import iter_errors

REC = Path(__file__).parent / "data" / "recognition"


def diags(name: str) -> list[sf.Diagnostic]:
    return list(iter_errors(sf.load(REC / f"{name}.json")))


def codes(name: str, severity: Severity = Severity.ERROR) -> set[str]:
    return {d.code for d in diags(name) if d.severity is severity}


def test_rule_sets_are_registered_and_default() -> None:
    rules = registered()
    assert {"primitive", "claim"} <= set(rules)
    assert {"primitive", "claim"} <= set(DEFAULT_RULES)


@pytest.mark.parametrize("name, expected", [
    ("not-free", {"hand-not-free-at-start", "hand-not-free-at-end", "touches-other-object"}),
    ("first-touch-several", {"first-touch-several"}),
    ("touches-other", {"touches-other-object"}),
    ("combines-several", {"combines-several"}),
    ("claim-unknown", {"claim-unknown"}),
    ("claim-mismatch", {"claim-mismatch"}),
    ("claim-goal-category", {"claim-mismatch"}),
    ("put-on-top-claim-missing", {"claim-missing-annotation"}),
    ("stir-claim-missing", {"claim-missing-annotation"}),
    ("destroy-pieces", set()),
    ("two-primitives", set()),
    ("split-hand", set()),
    ("put-on-top-claim-ok", set()),
    ("stir-claim-ok", set()),
    ("construct-renamed-shuffled", set()),
    ("take-down-background", set()),
])
def test_expected_error_codes(name: str, expected: set[str]) -> None:
    assert codes(name) == expected


def test_errors_name_the_key_event_and_pair() -> None:
    d = next(x for x in diags("touches-other") if x.code == "touches-other-object")
    assert d.location.event == 2 and d.location.pair == ("H", "2") and "key event 2" in str(d)
    d = next(x for x in diags("combines-several") if x.code == "combines-several")
    assert d.location.event == 3 and d.location.pair == ("1", "3")
    starts = {x.code: x.location.event for x in diags("not-free")}
    assert starts["hand-not-free-at-start"] == 0 and starts["hand-not-free-at-end"] == 3


def test_missing_annotations_name_their_key_events() -> None:
    missing = [d for d in diags("put-on-top-claim-missing") if d.code == "claim-missing-annotation"]
    # the trajectory just before release is there (key event 3); pose and trajectory at release (4) are not
    assert len(missing) == 2 and {d.location.event for d in missing} == {4}
    assert any("relative pose" in d.message for d in missing) and all("key event 4" in str(d) for d in missing)
    (stir,) = [d for d in diags("stir-claim-missing") if d.code == "claim-missing-annotation"]
    assert stir.location.event == 1 and "trajectory during contact" in stir.message


def test_requirements_come_from_the_ontology(monkeypatch: pytest.MonkeyPatch) -> None:
    # the rule checks what the ontology says: without the pose requirement only the trajectory is missing
    import dataclasses

    real = ontology.instantiation

    def fewer(name: str) -> ontology.Instantiation:
        inst = real(name)
        return dataclasses.replace(inst, requirements=tuple(r for r in inst.requirements if r.kind != "relative-pose"))

    monkeypatch.setattr(ontology, "instantiation", fewer)
    missing = [d for d in diags("put-on-top-claim-missing") if d.code == "claim-missing-annotation"]
    assert len(missing) == 1 and "trajectory at release" in missing[0].message


def test_two_primitives_are_a_sequence_not_an_error() -> None:
    (seq,) = [d for d in diags("two-primitives") if d.code == "primitive-sequence"]
    assert seq.severity is Severity.WARNING and "2 primitives" in seq.message and "key events 3-6" in seq.message


def test_no_hand_gives_one_warning() -> None:
    for name in ("no-hand", "no-hand-claim"):
        found = diags(name)
        assert [d.code for d in found if d.code not in ("static-row",)] == ["no-hand"], name
        assert not any(d.is_error for d in found)


def test_reversed_destroy_starts_on_two_pieces() -> None:
    sec = ontology.prototype("DestroyPrototype").sec.reversed().replace(manipulation=None)
    assert {d.code for d in iter_errors(sec) if d.is_error} == {"first-touch-several"}


def test_every_ontology_prototype_is_valid() -> None:
    for p in ontology.prototypes():
        errors = [d for d in iter_errors(p.sec) if d.is_error]
        assert not errors, (p.name, errors)


def test_time_reversed_prototypes_follow_the_rules() -> None:
    # types 2 and 3 are each other's time inverses; reversed Destroy is no primitive (the hand starts on two pieces)
    for p in ontology.prototypes():
        if ontology.time_inverse(p.goal_category) is None:
            continue
        sec = p.sec.reversed().replace(manipulation=None)
        assert not [d for d in iter_errors(sec) if d.is_error], p.name


def test_anchor_events_of_put_on_top() -> None:
    sec = sf.load(REC / "put-on-top-claim-ok.json")
    a = anchor_events(sec, "h")
    assert a["first_touch"] == (1,) and a["at_release"] == (4,) and a["continuous_contact"] == (1, 2, 3)
    assert a["just_before_release"] == (3, 4) and a["before_touch"] == (0, 1)


def test_default_rules_do_not_load_the_ontology() -> None:
    code = ("import sys, sec_format as sf; from sec_format.core.validation import iter_errors; "
            "sec = sf.load(sys.argv[1]); list(iter_errors(sec)); print('sec_format.ontology.access' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code, str(REC / "two-primitives.json")], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_validate_cli_reports_claim_errors(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from sec_format.cli import cli

    res = CliRunner().invoke(cli, ["validate", str(REC / "put-on-top-claim-missing.json")])
    assert res.exit_code == 1
    assert "key event 4" in res.output and "claim-missing-annotation" in res.output
    res = CliRunner().invoke(cli, ["validate", str(REC / "two-primitives.json")])
    assert res.exit_code == 0 and "primitive-sequence" in res.output


def test_wrong_trajectory_pattern_is_a_warning() -> None:
    import dataclasses

    sec = sf.load(REC / "stir-claim-ok.json")
    (ann,) = sec.annotations
    linear = dataclasses.replace(ann, trajectory=dataclasses.replace(ann.trajectory, pattern="linear"))
    found = list(iter_errors(sec.replace(annotations=(linear,))))
    (warn,) = [d for d in found if d.code == "claim-pattern"]
    assert warn.severity is Severity.WARNING and "circular" in warn.message and warn.location.event == 1
    assert not any(d.is_error for d in found)
