"""The three spatial relations of a SEC and their numeric codes.

``A`` absent, ``N`` not touching, ``T`` touching (SPEC section 1). Earlier
implementations wrote numbers: the SEC papers use 9/0/2 (1 was "overlapping"
for 2-D segments), the MANIAC ``SEC.dat`` files use 9/0/1. Callers say which.
"""

from __future__ import annotations

from enum import Enum
from typing import Iterable, Literal, Sequence

__all__ = ["Relation", "Codes", "CODES", "LETTERS", "only_letters", "parse_relations", "encode_relations"]

LETTERS = frozenset("ANT")

Codes = Literal["sec", "maniac"]

#: numeric code -> letter, per convention
CODES: dict[str, dict[int, str]] = {
    "sec": {9: "A", 0: "N", 2: "T"},
    "maniac": {9: "A", 0: "N", 1: "T"},
}


class Relation(str, Enum):
    """A spatial relation between two nodes at one key event."""

    ABSENT = "A"
    NOT_TOUCHING = "N"
    TOUCHING = "T"

    @property
    def code(self) -> int:
        """The 2011 numeric code (9/0/2)."""
        return {"A": 9, "N": 0, "T": 2}[self.value]

    def __str__(self) -> str:
        return self.value


def _letter(value: object, codes: Codes) -> str:
    if isinstance(value, Relation):
        return value.value
    if isinstance(value, bool):
        raise ValueError(f"relation {value!r} is not a letter A/N/T or a numeric code")
    if isinstance(value, int) or (isinstance(value, str) and value.isdigit()):
        num = int(value)
        table = CODES[codes]
        if num in table:
            return table[num]
        if codes == "sec" and num == 1:
            raise ValueError("code 1 (O, overlapping) is a 2-D image relation that SECs in 3-D do not use")
        raise ValueError(f"numeric relation code {num} is not one of {sorted(table)} ({codes} codes)")
    if isinstance(value, str) and len(value) == 1:
        letter = value.upper()
        if letter in LETTERS:
            return letter
        if letter == "O":
            raise ValueError("relation O (overlapping) is a 2-D image relation that SECs in 3-D do not use")
    raise ValueError(f"relation {value!r} is not one of A, N, T")


def only_letters(text: str) -> bool:
    """Whether ``text`` holds nothing but A, N and T (fast on long strings)."""
    try:
        return not text.encode("ascii").translate(None, b"ANT")
    except UnicodeEncodeError:
        return False


def parse_relations(value: str | Sequence[object], codes: Codes = "sec") -> str:
    """Relations given as ``"NTN"``, ``["N","T","N"]``, ``[0,2,0]`` or ``"020"`` as a letter string.

    Raises ``ValueError`` naming the first bad entry (0-based index in the message).
    """
    if isinstance(value, str):
        if value and only_letters(value):
            return value
        if value.isdigit():
            items: Iterable[object] = list(value)
        else:
            items = list(value)
    else:
        items = value
    out = []
    for i, item in enumerate(items):
        try:
            out.append(_letter(item, codes))
        except ValueError as exc:
            raise ValueError(f"key event {i}: {exc}") from None
    return "".join(out)


def encode_relations(relations: str, codes: Codes = "sec") -> list[int]:
    """Letters as numeric codes of the given convention."""
    inverse = {letter: num for num, letter in CODES[codes].items()}
    return [inverse[c] for c in relations]
