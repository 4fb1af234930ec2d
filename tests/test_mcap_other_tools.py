"""Issue 10: MCAP files as other tools write them (trailing record bytes, protobuf channels) and Foxglove's view."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from sec_format import loads
from sec_format.cli import cli
from sec_format.converters.mcap import read_mcap, write_mcap
from sec_format.errors import ReadError

DATA = Path(__file__).parent / "data"


def _attachment_with_trailing_bytes(trailing: bytes, bad_crc: bool = False) -> Any:
    """A replacement for ``Attachment.write`` that appends bytes after the CRC field, as a later MCAP version may."""

    def write(self: Any, stream: Any) -> None:
        def prefixed(s: str) -> bytes:
            b = s.encode()
            return struct.pack("<I", len(b)) + b

        fields = (struct.pack("<QQ", self.log_time, self.create_time) + prefixed(self.name)
                  + prefixed(self.media_type) + struct.pack("<Q", len(self.data)) + self.data)
        crc = zlib.crc32(fields) ^ (1 if bad_crc else 0)
        body = fields + struct.pack("<I", crc) + trailing
        stream.write(bytes([0x09]) + struct.pack("<Q", len(body)) + body)

    return write


@pytest.mark.parametrize("trailing", [b"\x01", b"extra fields of a later MCAP version"])
def test_attachment_with_trailing_bytes_is_valid(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                 trailing: bytes) -> None:
    from mcap.reader import make_reader
    from mcap.records import Attachment

    sec = loads((DATA / "mcap" / "stir.json").read_text())
    path = tmp_path / "trailing.mcap"
    with monkeypatch.context() as m:
        m.setattr(Attachment, "write", _attachment_with_trailing_bytes(trailing))
        write_mcap(sec, path)
    with open(path, "rb") as fh:  # the mcap library reads the file, trailing bytes and all
        atts = list(make_reader(fh).iter_attachments())
    assert [a.name for a in atts] == ["sec.json"]
    assert read_mcap(path) == sec
    res = CliRunner().invoke(cli, ["validate", str(path)])
    assert res.exit_code == 0, res.output


def test_attachment_crc_is_still_checked_with_trailing_bytes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from mcap.records import Attachment

    sec = loads((DATA / "mcap" / "stir.json").read_text())
    path = tmp_path / "badcrc.mcap"
    with monkeypatch.context() as m:
        m.setattr(Attachment, "write", _attachment_with_trailing_bytes(b"xyz", bad_crc=True))
        write_mcap(sec, path)
    with pytest.raises(ReadError, match="corrupted Attachment record: CRC mismatch"):
        read_mcap(path)
    res = CliRunner().invoke(cli, ["validate", str(path)])
    assert res.exit_code != 0 and str(path) in res.output and "Traceback" not in res.output
