"""Motion segments: what a plan asks the hand to do, and what the simulator executes.

A :class:`Motion` is one straight segment of the hand from a start point S to
an end point E (scene frame, metres) in a given time, with the palm turned to
``yaw``. Its ``kind`` says what it is for, following the model SEC's
transitions (Section VI-B of the paper): ``approach`` (free motion to just
before the touch), ``touch`` (slowly into contact: the hand's N->T), ``move``
(with the touched object: pushed, or held when ``grasp``), ``release`` (the
hand lets go: T->N) and ``retreat`` (free motion away). ``hand`` names the
hand that moves (None: the scene's hand; a bimanual plan also moves the
scene's ``second_hand``, whose segments run at the same time, :mod:`.bimanual`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

__all__ = ["Motion", "MOTION_KINDS"]

MOTION_KINDS = ("approach", "touch", "move", "release", "retreat")

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Motion:
    """One hand segment S -> E (scene frame) of ``duration`` seconds."""

    kind: str
    start: Vec3
    end: Vec3
    duration: float
    yaw: float = 0.0
    object: str | None = None
    grasp: bool = False
    anchor: int | None = None
    note: str = ""
    hand: str | None = None

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": self.kind, "start": [round(v, 6) for v in self.start],
                             "end": [round(v, 6) for v in self.end], "duration": round(self.duration, 6),
                             "yaw": round(self.yaw, 6), "grasp": self.grasp}
        if self.object is not None:
            d["object"] = self.object
        if self.anchor is not None:
            d["anchor"] = self.anchor
        if self.note:
            d["note"] = self.note
        if self.hand is not None:
            d["hand"] = self.hand
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Motion":
        return cls(kind=d["kind"], start=tuple(float(x) for x in d["start"]),  # type: ignore[arg-type]
                   end=tuple(float(x) for x in d["end"]), duration=float(d["duration"]),  # type: ignore[arg-type]
                   yaw=float(d.get("yaw", 0.0)), object=d.get("object"), grasp=bool(d.get("grasp", False)),
                   anchor=d.get("anchor"), note=d.get("note", ""), hand=d.get("hand"))
