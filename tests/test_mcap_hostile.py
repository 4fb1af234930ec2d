"""Damaged and hostile MCAP logs: clear ReadErrors naming file and record or channel, non-zero exits, --recover."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mcap_helpers as ml_helpers
from mcap_helpers import make_log_module
from sec_format.cli import cli
from sec_format.converters import mcap_messages as mm
from sec_format.converters.mcap import RecoveryWarning, read_mcap
from sec_format.converters.mcap_extract import extract
from sec_format.converters.mcap_records import RecordReader
from sec_format.converters.mcap_streams import LogWriter
from sec_format.core.errors import InvalidSEC, ReadError

ml = make_log_module()
DATA = Path(__file__).parent / "data" / "mcap"


@pytest.fixture(scope="module")
def log_bytes(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("hostile") / "c.mcap"
    ml.write_contact_log(path, frames=2000, seed=1, chunk_size=4096)
    return path.read_bytes()


def _summary(data: bytes):  # noqa: ANN202 - an mcap.summary.Summary
    """The summary section of an intact log, as the mcap library's seeking reader reads it (CRCs checked)."""
    import io

    from mcap.reader import make_reader

    summary = make_reader(io.BytesIO(data), validate_crcs=True).get_summary()
    assert summary is not None
    return summary


def _chunk_offsets(data: bytes) -> list[int]:
    """Byte offsets of the Chunk records, from the log's chunk index."""
    return sorted(c.chunk_start_offset for c in _summary(data).chunk_indexes)


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "sec_format.cli", *args], capture_output=True, text=True, timeout=120)


def _error(exc: pytest.ExceptionInfo[ReadError]) -> str:
    return str(exc.value)


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    path.write_bytes(b"")
    for fn in (extract, read_mcap):
        with pytest.raises(ReadError, match="empty file") as exc:
            fn(path)
        assert str(path) in _error(exc)
    out = _cli("extract", str(path), "-o", str(tmp_path / "o.json"))
    assert out.returncode == 2 and "empty file" in out.stderr and str(path) in out.stderr
    assert "Traceback" not in out.stderr and not (tmp_path / "o.json").exists()
    out = _cli("convert", str(path), str(tmp_path / "o.json"))
    assert out.returncode == 2 and "empty file" in out.stderr and "Traceback" not in out.stderr


def test_not_mcap(tmp_path: Path) -> None:
    path = tmp_path / "notes.mcap"
    path.write_text('{"format": "sec"}\n')
    with pytest.raises(ReadError, match="not an MCAP file") as exc:
        extract(path)
    assert exc.value.diagnostics[0].code == "not-mcap" and exc.value.location.file == str(path)
    out = _cli("extract", str(path), "-o", str(tmp_path / "o.json"))
    assert out.returncode == 2 and "not an MCAP file" in out.stderr and "Traceback" not in out.stderr
    with pytest.raises(ReadError, match="no such file"):
        extract(tmp_path / "missing.mcap")


def test_truncated_log_and_recover(tmp_path: Path, log_bytes: bytes) -> None:
    chunks = _chunk_offsets(log_bytes)
    cut_at = chunks[len(chunks) // 2] + 100  # inside a chunk in the middle of the log
    path = tmp_path / "cut.mcap"
    path.write_bytes(log_bytes[:cut_at])
    with pytest.raises(ReadError, match="truncated MCAP file") as exc:
        extract(path)
    assert exc.value.location.record == f"Chunk record at byte {chunks[len(chunks) // 2]}"
    assert "--recover" in _error(exc)
    out = _cli("extract", str(path), "-o", str(tmp_path / "o.json"))
    assert out.returncode == 2 and "truncated" in out.stderr and "Traceback" not in out.stderr
    # --recover: the SEC of the complete part, and how much was lost
    out = _cli("extract", str(path), "-o", str(tmp_path / "o.json"), "--recover")
    assert out.returncode == 0, out.stderr
    assert "recovered the complete part" in out.stderr and f"the last 100 of {cut_at} bytes" in out.stderr
    part = json.loads((tmp_path / "o.json").read_text())
    lost = part["meta"]["source"]["lost"]
    assert lost["bytes_lost"] == 100 and lost["incomplete_record"].startswith("Chunk record at byte")
    assert "lost" not in extract(DATA / "contacts.mcap").meta["source"]  # a whole log loses nothing
    recovered = extract(path, recover=True)
    frames = recovered.meta["source"]["frames"]
    assert 0 < frames < 2000 and frames == lost["messages"]
    # the recovered chain is the beginning of the whole chain
    full_log = tmp_path / "whole.mcap"
    full_log.write_bytes(log_bytes)
    entire = extract(full_log)
    for row in recovered.rows:
        assert entire.row(*row.pair).startswith(row.relations)


def test_truncated_in_summary_and_in_magic(tmp_path: Path, log_bytes: bytes) -> None:
    path = tmp_path / "t.mcap"
    path.write_bytes(log_bytes[:-4])  # the closing magic is cut
    with pytest.raises(ReadError, match="closing magic"):
        extract(path)
    assert extract(path, recover=True).same_chain(ml.expected_sec())
    path.write_bytes(log_bytes[:5])
    with pytest.raises(ReadError, match="truncated MCAP file: only 5 bytes"):
        extract(path)


def test_corrupted_chunk_crc(tmp_path: Path) -> None:
    """An uncompressed chunk with one flipped byte in a message: only the CRC can tell."""
    path = tmp_path / "raw.mcap"
    with LogWriter(path, compression="none", chunk_size=2048) as log:
        ch = log.channel("/contacts", mm.CONTACT_FRAME)
        for k in range(200):
            log.contact(ch, k * 10_000_000, ["hand", "cup"], [["hand", "cup"]] if 50 <= k < 120 else [])
    data = bytearray(path.read_bytes())
    chunk = _chunk_offsets(bytes(data))[1]
    i = data.index(b'"hand"', chunk)
    data[i + 2] = ord("A")  # "hAnd": still valid JSON, a different entity
    path.write_bytes(bytes(data))
    with pytest.raises(ReadError, match="corrupted chunk: CRC mismatch") as exc:
        extract(path)
    assert exc.value.location.record == f"Chunk record at byte {chunk}"
    assert exc.value.diagnostics[0].code == "corrupt-chunk"
    out = _cli("extract", str(path), "-o", str(tmp_path / "o.json"))
    assert out.returncode == 2 and f"Chunk record at byte {chunk}" in out.stderr and "CRC" in out.stderr
    # recover skips the damaged chunk and says so
    sec = extract(path, recover=True)
    assert "corrupt_chunks" in sec.meta["source"]["lost"]


def test_corrupted_compressed_chunk(tmp_path: Path, log_bytes: bytes) -> None:
    data = bytearray(log_bytes)
    chunk = _chunk_offsets(log_bytes)[2]
    data[chunk + 120] ^= 0xFF
    path = tmp_path / "z.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(ReadError, match="corrupted chunk") as exc:
        extract(path)
    assert exc.value.location.record == f"Chunk record at byte {chunk}"


def test_corrupted_attachment_and_data_section(tmp_path: Path) -> None:
    data = bytearray((DATA / "stir.mcap").read_bytes())
    att = _summary(bytes(data)).attachment_indexes[0].offset
    i = data.index(b'"stirring tea"', att)
    data[i + 1] = ord("S")
    path = tmp_path / "a.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(ReadError, match="corrupted Attachment record: CRC mismatch") as exc:
        read_mcap(path)
    assert exc.value.location.record == f"Attachment record at byte {att}"
    # a flipped byte in a metadata record is caught by the data-section CRC
    data = bytearray((DATA / "stir.mcap").read_bytes())
    meta = next(m.offset for m in _summary(bytes(data)).metadata_indexes if m.name == "sec.header")
    i = data.index(b"stirring tea", meta)
    data[i] = ord("S")
    path.write_bytes(bytes(data))
    with pytest.raises(ReadError, match="data section CRC mismatch"):
        read_mcap(path)


def test_field_running_past_its_record(tmp_path: Path) -> None:
    """A Metadata record whose name claims more bytes than the record holds (the library would read on)."""
    data = bytearray((DATA / "stir.mcap").read_bytes())
    meta = next(m.offset for m in _summary(bytes(data)).metadata_indexes if m.name == "sec.header")
    data[meta + 9:meta + 13] = (1000).to_bytes(4, "little")  # the name's length prefix
    path = tmp_path / "m.mcap"
    path.write_bytes(bytes(data))
    for recover in (False, True):
        with pytest.raises(ReadError, match="corrupted Metadata record: a field of 1000 bytes") as exc:
            read_mcap(path, recover=recover)
        assert exc.value.location.record == f"Metadata record at byte {meta}"
        assert exc.value.diagnostics[0].code == "corrupt-record"


def test_unknown_chunk_compression(tmp_path: Path, log_bytes: bytes) -> None:
    """The library would take an unknown compression for none; we name it and the chunk."""
    chunk = _chunk_offsets(log_bytes)[1]
    data = bytearray(log_bytes)
    i = data.index(b"zstd", chunk)
    data[i:i + 4] = b"zstx"
    path = tmp_path / "u.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(ReadError, match="corrupted chunk: unknown compression 'zstx'") as exc:
        extract(path)
    assert exc.value.location.record == f"Chunk record at byte {chunk}"
    lost = extract(path, recover=True).meta["source"]["lost"]
    assert lost["corrupt_chunks"] == [f"Chunk record at byte {chunk}: unknown compression 'zstx'"]


def test_zstd_frame_declaring_another_size(tmp_path: Path) -> None:
    """A chunk whose zstd frame declares a huge size is refused before zstandard allocates it."""
    import zstandard
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    src = tmp_path / "src.mcap"
    ml.write_contact_log(src, frames=300, seed=2)
    raw = src.read_bytes()
    chunk_at = _chunk_offsets(raw)[0]
    chunk = next(r for r in StreamReader(io.BytesIO(raw), emit_chunks=True).records if isinstance(r, Chunk))
    bomb = zstandard.ZstdCompressor().compress(b"\0" * 5_000_000)  # declares 5 MB, the chunk says less
    head = raw[chunk_at + 9:chunk_at + 9 + 32 + len(chunk.compression)]  # start, end, size, crc, compression
    body = head + len(bomb).to_bytes(8, "little") + bomb
    data = raw[:chunk_at] + bytes([raw[chunk_at]]) + len(body).to_bytes(8, "little") + body
    path = tmp_path / "bomb.mcap"
    path.write_bytes(data)  # the rest of the log is dropped: the chunk error comes first
    with pytest.raises(ReadError, match="zstd frame declares 5000000 bytes") as exc:
        extract(path)
    assert exc.value.location.record == f"Chunk record at byte {chunk_at}"


def test_record_size_limit(tmp_path: Path, log_bytes: bytes) -> None:
    path = tmp_path / "c.mcap"
    path.write_bytes(log_bytes)
    first = _chunk_offsets(log_bytes)[0]
    with pytest.raises(ReadError, match="Chunk record of .* bytes exceeds the limit of 100 bytes") as exc:
        list(RecordReader(path, max_record=100))
    assert exc.value.location.record == f"Chunk record at byte {first}"
    assert exc.value.diagnostics[0].code == "too-large"


def test_reader_yields_what_the_library_indexes(tmp_path: Path, log_bytes: bytes) -> None:
    """The stream walk sees the same messages as the library's indexed reader, and names chunks at their offsets."""
    from mcap.records import Channel, Message
    from mcap.reader import make_reader

    path = tmp_path / "c.mcap"
    path.write_bytes(log_bytes)
    reader = RecordReader(path)
    walked, places = [], set()
    channels = {}
    for record in reader:
        if isinstance(record, Message):
            walked.append((record.channel_id, record.log_time, record.data))
            places.add(reader.offset)
        elif isinstance(record, Channel):
            channels.setdefault(record.id, record.topic)
    with open(path, "rb") as f:
        indexed = [(m.channel_id, m.log_time, m.data) for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert walked == indexed and reader.messages == len(indexed) and channels == {1: "/contacts"}
    assert places == set(_chunk_offsets(log_bytes))
    assert reader.where == f"Footer record at byte {len(log_bytes) - 8 - 29}"  # Footer: 9 + 20 bytes, then the magic
    assert reader.loss is not None and not reader.loss.any


def _contact_log(path: Path, bad: object, at: int = 5, schema_encoding: str = "jsonschema",
                 message_encoding: str = "json") -> None:
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(mm.CONTACT_FRAME, schema_encoding, mm.schema_bytes(mm.CONTACT_FRAME))
        cid = w.register_channel("/contacts", message_encoding, sid)
        for k in range(10):
            msg = {"timestamp": {"sec": 1, "nsec": k}, "present": ["hand", "cup"], "touching": []}
            body = bad if k == at else msg
            raw = body if isinstance(body, bytes) else json.dumps(body).encode()
            w.add_message(cid, 10**9 + k, raw, 10**9 + k)
        w.finish()


@pytest.mark.parametrize("bad, reason", [
    ({"timestamp": {"sec": 1, "nsec": 5}, "present": "hand", "touching": []}, "present is not a list"),
    ({"timestamp": {"sec": 1, "nsec": 5}, "present": ["hand"], "touching": [["hand", "cup"]]},
     "touching names 'cup', which is not in present"),
    ({"present": ["hand"], "touching": []}, "'timestamp' is missing"),
    ({"timestamp": {"sec": 1.5, "nsec": 0}, "present": ["hand"], "touching": []}, "integer sec"),
    ({"timestamp": {"sec": 0, "nsec": 0}, "present": ["hand"], "touching": []}, "earlier than the previous"),
    ({"timestamp": {"sec": 1, "nsec": 5}, "present": ["hand", "cup"], "touching": [["hand", "hand"]]}, "with itself"),
    (b'{"timestamp": {"sec": 1, "nsec": 5}, "present": [NaN]', "NaN is not a JSON number"),
    (b'{"timestamp": {"sec": 1, "nsec": 5}, "pres', "not JSON"),
    (b"\xff\xfe", "not UTF-8"),
    (b"[" * 100_000 + b"]" * 100_000, "JSON nested too deeply"),
    ([1, 2], "not a JSON object"),
])
def test_message_not_matching_schema(tmp_path: Path, bad: object, reason: str) -> None:
    path = tmp_path / "bad.mcap"
    _contact_log(path, bad)
    with pytest.raises(ReadError) as exc:
        extract(path)
    text = _error(exc)
    assert reason in text and "does not match its schema" in text
    assert "'/contacts' (sec.ContactFrame), message 5 (log time 1.000000005 s)" in text and str(path) in text
    res = CliRunner().invoke(cli, ["extract", str(path), "-o", str(tmp_path / "o.json")])
    assert res.exit_code == 2 and "message 5" in res.output and "Traceback" not in res.output


@pytest.mark.parametrize("schema_encoding, message_encoding, reason", [
    ("protobuf", "json", "unknown schema encoding 'protobuf'"),
    ("jsonschema", "cbor", "unsupported message encoding 'cbor'"),
])
def test_unknown_encodings(tmp_path: Path, schema_encoding: str, message_encoding: str, reason: str) -> None:
    path = tmp_path / "enc.mcap"
    _contact_log(path, {"x": 1}, schema_encoding=schema_encoding, message_encoding=message_encoding)
    with pytest.raises(ReadError, match=reason) as exc:
        extract(path)
    assert "'/contacts'" in (exc.value.location.record or "")
    res = CliRunner().invoke(cli, ["extract", str(path), "-o", str(tmp_path / "o.json")])
    assert res.exit_code == 2 and reason in res.output and "/contacts" in res.output


def test_invalid_channel_schema(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "s.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(mm.CONTACT_FRAME, "jsonschema", b'{"type": 12}')
        w.register_channel("/contacts", "json", sid)
        w.finish()
    with pytest.raises(ReadError, match="not a valid JSON Schema"):
        extract(path)


def test_edited_key_event_in_sec_log(tmp_path: Path) -> None:
    from sec_format import loads
    from sec_format.converters.mcap import write_mcap

    sec = loads((DATA / "stir.json").read_text())
    path = tmp_path / "s.mcap"
    write_mcap(sec, path, compression="none")
    raw = bytearray(path.read_bytes())
    i = raw.index(b'"index":1')
    raw[i:i + 9] = b'"index":X'
    path.write_bytes(bytes(raw))
    with pytest.raises(ReadError) as exc:
        read_mcap(path)  # the chunk CRC catches the edit first
    assert "CRC mismatch" in _error(exc)


def test_bad_key_event_message(tmp_path: Path) -> None:
    """A key-event message that breaks sec.KeyEvent (CRCs intact): named by channel and index."""
    from mcap.writer import Writer

    path = tmp_path / "k.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(mm.KEY_EVENT, "jsonschema", mm.schema_bytes(mm.KEY_EVENT))
        cid = w.register_channel("/sec/key_events", "json", sid)
        w.add_message(cid, 0, json.dumps({"timestamp": {"sec": 0, "nsec": 0}, "index": 0, "present": ["a", "b"],
                                          "touching": [], "changed": [{"pair": ["a", "b"], "to": "Q"}]}).encode(), 0)
        w.finish()
    with pytest.raises(ReadError, match=r"'/sec/key_events' \(sec.KeyEvent\), message 0.*changed holds"):
        read_mcap(path)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.floats(0, 1), flips=st.lists(st.tuples(st.floats(0, 1), st.integers(1, 255)), max_size=3))
def test_fuzz_only_clean_errors(tmp_path: Path, log_bytes: bytes, cut: float, flips: list[tuple[float, int]]) -> None:
    """Any truncation or byte flips: a SEC or a ReadError/InvalidSEC, never another exception."""
    data = bytearray(log_bytes[: max(1, int(len(log_bytes) * cut))] if cut < 0.999 else log_bytes)
    for where, x in flips:
        data[int(where * (len(data) - 1))] ^= x
    path = tmp_path / "f.mcap"
    path.write_bytes(bytes(data))
    for recover in (False, True):
        try:
            extract(path, recover=recover)
        except (ReadError, InvalidSEC):
            pass
        try:
            with _nowarn():
                read_mcap(path, recover=recover)
        except (ReadError, InvalidSEC):
            pass


class _nowarn:
    def __enter__(self) -> None:
        import warnings

        self._cm = warnings.catch_warnings()
        self._cm.__enter__()
        warnings.simplefilter("ignore", RecoveryWarning)

    def __exit__(self, *exc: object) -> None:
        self._cm.__exit__(*exc)


# ----------------------------------------------------------------- decompression bombs (issue 22, item 4)
_GIB = 1 << 30


def _cli_bounded(*args: str, env: dict[str, str] | None = None, memory: int = _GIB) -> subprocess.CompletedProcess[str]:
    """The CLI in a process whose address space is capped at ``memory`` bytes: a bomb cannot pass by swapping."""
    import os
    import resource

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    return subprocess.run([sys.executable, "-m", "sec_format.cli", *args], capture_output=True, text=True,
                          timeout=120, preexec_fn=cap, env={**os.environ, **(env or {})})


@pytest.mark.parametrize("store_size, reason", [
    (True, "lz4 frame declares 1073741824 bytes, the chunk 1000"),          # refused before decompressing
    (False, "the lz4 data inflates past the 1000 bytes the chunk declares"),  # stopped while decompressing
])
def test_lz4_chunk_inflating_past_its_declared_size(tmp_path: Path, store_size: bool, reason: str) -> None:
    """A 4 MB lz4 chunk declaring 1,000 bytes holds 1 GiB of zeros: refused by the size check within 1 GiB of memory.

    ``lz4.frame.decompress`` inflates what the data says, whatever the chunk
    declares (before: 1 GiB decompressed, 2.1 GB resident, minutes of parsing zeros).
    """
    path = tmp_path / "lz4-bomb.mcap"
    path.write_bytes(ml_helpers.one_chunk_log(ml_helpers.zeros_compressed("lz4", _GIB, store_size), "lz4", 1000))
    assert path.stat().st_size < 5_000_000
    res = _cli_bounded("validate", str(path))
    assert res.returncode == 2, res.stderr
    assert f"{path}, Chunk record at byte {ml_helpers.ONE_CHUNK_AT}: error: corrupted chunk: {reason} [corrupt-chunk]" in res.stderr
    assert "Traceback" not in res.stderr and "MemoryError" not in res.stderr


def test_zstd_chunk_of_zeros(tmp_path: Path) -> None:
    """A few-KB zstd chunk honestly declaring 32 MiB of zeros: refused at its first record header.

    Zeros parse as records of opcode 0x00 and length 0, 9 bytes each: the
    library's loop took > 120 s over 256 MiB of them (3.7 million here); the
    opcode is reserved, so the first header ends the walk.
    """
    n = 32 << 20
    path = tmp_path / "zstd-zeros.mcap"
    path.write_bytes(ml_helpers.one_chunk_log(ml_helpers.zeros_compressed("zstd", n), "zstd", n))
    assert path.stat().st_size < 10_000
    res = _cli_bounded("validate", str(path))
    assert res.returncode == 2, res.stderr
    assert (f"{path}, Chunk record at byte {ml_helpers.ONE_CHUNK_AT}: error: corrupted chunk: the record at byte 0 of its records has the "
            "reserved opcode 0x00 [corrupt-chunk]") in res.stderr
    with pytest.raises(ReadError, match="reserved opcode 0x00"):
        read_mcap(path)
    # recover mode skips the chunk like any corrupted one
    lost = RecordReader(path, recover=True)
    assert list(lost) == [] and lost.loss is not None and len(lost.loss.corrupt_chunks) == 1


def test_zstd_frame_without_size_inflating_past_the_chunk(tmp_path: Path) -> None:
    """A zstd frame that does not declare its size is stopped at the size its chunk declares."""
    path = tmp_path / "zstd-nosize.mcap"
    path.write_bytes(ml_helpers.one_chunk_log(ml_helpers.zeros_compressed("zstd", 64 << 20, store_size=False),
                                              "zstd", 1000))
    with pytest.raises(ReadError, match="the zstd data does not decompress to the 1000 bytes the chunk declares") \
            as exc:
        read_mcap(path)
    assert exc.value.location.record == f"Chunk record at byte {ml_helpers.ONE_CHUNK_AT}"


def test_decompressed_total_is_capped(tmp_path: Path) -> None:
    """The compressed chunks of one log decompress to at most SEC_MAX_BYTES in all (each chunk below it)."""
    path = tmp_path / "c.mcap"
    ml.write_contact_log(path, frames=3000, seed=3, chunk_size=8192)
    chunks = _summary(path.read_bytes()).chunk_indexes
    total = sum(c.uncompressed_size for c in chunks)
    limit = max(path.stat().st_size, max(c.uncompressed_size for c in chunks)) + 1
    assert total > limit  # the file and every chunk are within the limit, their sum is not
    res = _cli_bounded("extract", str(path), "-o", str(tmp_path / "out.json"), env={"SEC_MAX_BYTES": str(limit)})
    assert res.returncode == 2, res.stderr
    assert f"{path}, Chunk record at byte " in res.stderr
    assert (f"error: chunk would bring the compressed chunks of the log to more than {limit} bytes decompressed"
            in res.stderr)
    assert "(set SEC_MAX_BYTES to raise it) [too-large]" in res.stderr
    assert not (tmp_path / "out.json").exists()
    assert _cli("extract", str(path), "-o", str(tmp_path / "out.json")).returncode == 0  # within the default


def test_records_per_chunk_are_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    """One chunk may hold at most SEC_MAX_ROWS records: the library keeps a chunk's records in memory."""
    path = DATA / "contacts.mcap"  # one chunk of 1,200 messages and their schema and channel
    chunk_at = _chunk_offsets(path.read_bytes())[0]
    assert extract(path).n_events > 0
    monkeypatch.setenv("SEC_MAX_ROWS", "1000")
    for recover in (False, True):  # a limit, not damage: --recover does not skip it
        with pytest.raises(ReadError, match=r"chunk holds more than 1000 records \(set SEC_MAX_ROWS to raise it\)") \
                as exc:
            extract(path, recover=recover)
        assert exc.value.location.record == f"Chunk record at byte {chunk_at}"
        assert exc.value.diagnostics[0].code == "too-large"
