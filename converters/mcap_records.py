"""The records of an MCAP log, read front to back through the ``mcap`` library, with errors that say where.

:class:`RecordReader` walks a file once with
``mcap.stream_reader.StreamReader(f, skip_magic=False, emit_chunks=True,
validate_crcs=True)`` and breaks each chunk up with the library's
``breakup_chunk``: the library parses every record and checks the
data-section CRC; the chunks are decompressed (bounded, below) and their CRCs
checked here, then handed to ``breakup_chunk`` as plain bytes. Chunks
are emitted by the stream reader and broken up here, one at a time, so that
a damaged chunk can be named and, in ``recover`` mode, skipped while the walk
goes on (with ``emit_chunks=False`` the first bad chunk ends the walk). What
the library does not do, this module adds on top of its records:

* **where**: the file object handed to the library is wrapped
  (:class:`_Tracked`), so the byte offset and record type of the record the
  library is reading are known when it raises; every error names them
  (``Chunk record at byte 41771``);
* **truncation**: a record whose declared length runs past the end of the
  file is reported as such (before the library reads it), and in
  ``recover`` mode the walk stops there cleanly, recording the loss in
  :attr:`RecordReader.loss`; chunks that fail their CRC are skipped in that
  mode (one chunk is the unit the library decodes);
* **the attachment CRC**, which ``mcap.records.Attachment.read`` skips: the
  CRC-32 of the bytes the library read for the record is compared with the
  stored one;
* **limits** before memory is allocated: a record's fields may not run past
  its declared length (the library would read into the next records), a
  chunk may not declare more than ``SEC_MAX_BYTES`` uncompressed, a zstd or
  lz4 frame must declare the size its chunk declares (``zstandard.decompress``
  trusts the frame's size), and no codec is let to inflate past the chunk's
  size (``lz4.frame.decompress`` inflates whatever the data says);
* **bounds on the whole log**: its compressed chunks may not decompress to
  more than ``SEC_MAX_BYTES`` in all, and one chunk may not hold more than
  ``SEC_MAX_ROWS`` records; the record headers of a chunk are checked in one
  pass before the library parses them (opcode 0x00 is reserved: a chunk of
  zeros is refused at its first byte, not parsed as millions of empty
  records). Time and memory so grow with the file, plus at most
  ``SEC_MAX_BYTES`` of decompressed data.

Only the library's record objects are yielded (``mcap.records.Schema``,
``Channel``, ``Message``, ``Metadata``, ``Attachment``); one chunk's records
are in memory at a time.
"""

from __future__ import annotations

import operator
import os
import struct
import zlib
from dataclasses import dataclass, field
from typing import IO, Callable, Iterator, Union

from mcap.exceptions import EndOfFile, McapError, RecordLengthLimitExceeded, UnsupportedCompressionError
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap.writer import MCAP0_MAGIC as _MAGIC

from ..core.document import MAX_BYTES
from ..core.limits import max_bytes, max_rows
from ..core.errors import Location, ReadError

__all__ = ["RecordReader", "Loss", "LogRecord", "record_name"]

#: what :class:`RecordReader` yields
LogRecord = Union[Schema, Channel, Message, Metadata, Attachment]

_COMPRESSIONS = ("", "zstd", "lz4")
_YIELDED = (Schema, Channel, Message, Metadata, Attachment)
_KNOWN = frozenset(int(op) for op in Opcode)


def record_name(opcode: int) -> str:
    """The MCAP name of a record type (``Chunk``, ``MessageIndex``), or ``opcode 0x42`` for an unknown one."""
    try:
        return "".join(w.capitalize() for w in Opcode(opcode).name.split("_"))
    except ValueError:
        return f"opcode 0x{opcode:02x}"


@dataclass
class Loss:
    """What a ``recover`` read had to leave out of a damaged log."""

    file_size: int
    offset: int | None = None          # byte where the incomplete tail begins (None: nothing truncated)
    record: str | None = None          # the incomplete record, e.g. "Chunk record at byte 1234"
    corrupt_chunks: list[str] = field(default_factory=list)
    messages: int = 0                  # complete messages read

    @property
    def bytes_lost(self) -> int:
        return 0 if self.offset is None else self.file_size - self.offset

    @property
    def any(self) -> bool:
        return self.offset is not None or bool(self.corrupt_chunks)

    def __str__(self) -> str:
        parts = []
        if self.offset is not None:
            parts.append(f"truncated: the last {self.bytes_lost} of {self.file_size} bytes "
                         f"({self.record}) were incomplete and dropped")
        if self.corrupt_chunks:
            parts.append(f"{len(self.corrupt_chunks)} corrupted chunk(s) skipped ({', '.join(self.corrupt_chunks)})")
        parts.append(f"{self.messages} complete message(s) read")
        return "; ".join(parts)

    def to_dict(self) -> dict[str, object]:
        d: dict[str, object] = {"file_size": self.file_size, "bytes_lost": self.bytes_lost, "messages": self.messages}
        if self.record:
            d["incomplete_record"] = self.record
        if self.corrupt_chunks:
            d["corrupt_chunks"] = list(self.corrupt_chunks)
        return d


class _Truncated(Exception):
    """The file ends inside what the library is reading: (offset, record, detail)."""


class _Corrupt(Exception):
    """A record the library is reading is inconsistent with its declared length."""


class _TooLarge(Exception):
    """A chunk beyond a limit: (what, the environment variable that raises it)."""


class _Tracked:
    """The file as the library reads it: knows the offset, type and length of the record being read.

    ``StreamReader`` reads each top-level record as ``read(1)`` (opcode),
    ``read(8)`` (length), then its fields, and yields it; so a read at the
    end of the previous record, once that record was delivered
    (:attr:`delivered`, set by the consumer) or skipped as unknown, is a record
    header, and any other read is a field of the current record, refused
    before it is read if it would run past the record's declared length.
    """

    __slots__ = ("fh", "size", "pos", "next", "start", "opcode", "length", "in_header", "delivered", "plain", "head",
                 "att_crc", "att_crc_at", "att_words")

    def __init__(self, fh: IO[bytes], size: int) -> None:
        self.fh = fh
        self.size = size
        self.pos = 0
        self.next = 8            # where the next record (or the closing magic) begins
        self.start = 0           # offset of the record being read
        self.opcode: int | None = None
        self.length = 0
        self.in_header = False   # the opcode was read, the length comes next
        self.delivered = True    # the current record is complete (the next read at `next` is a header)
        self.plain = False       # reading the fields of a record other than an Attachment (the fast path)
        self.head = b""          # the magic bytes as read
        self.att_crc = 0         # running CRC-32 of the Attachment record being read
        self.att_crc_at: dict[int, int] = {}   # offset -> CRC-32 of the record's bytes before it
        self.att_words: dict[int, bytes] = {}  # offset -> the 4-byte fields read there

    @property
    def where(self) -> str:
        return "file header" if self.opcode is None else f"{record_name(self.opcode)} record at byte {self.start}"

    def deliver(self) -> None:
        """The library yielded the current record: the next read at its end is a record header."""
        self.delivered = True
        self.plain = False

    def read(self, n: int = -1) -> bytes:
        pos = self.pos
        if self.plain and 0 <= n and pos + n <= self.next:  # a field inside the record (most reads)
            self.pos = pos + n  # cannot come short: the record ends within the file
            return self.fh.read(n)
        if self.in_header:  # the record's length
            data = self.fh.read(n)
            self.pos = pos + len(data)
            self.in_header = False
            if len(data) < 8:
                raise _Truncated(self.start, f"record header at byte {self.start}",
                                 f"the file ends inside a record header at byte {self.start}")
            self.length = length = int.from_bytes(data, "little")
            self.next = self.pos + length
            if self.next > self.size:
                name = record_name(self.opcode or 0)
                raise _Truncated(self.start, self.where, f"the file ends inside a {name} record at byte "
                                 f"{self.start} ({self.size - self.pos} of its {length} body bytes present)")
            if self.opcode == Opcode.ATTACHMENT:
                self.att_crc, self.att_crc_at, self.att_words = 0, {}, {}
            elif self.opcode not in _KNOWN:  # the library skips its body in one read and yields nothing
                self.delivered = True
            else:
                self.plain = True
            return data
        if pos == 0:  # the opening magic
            data = self.fh.read(n)
            self.pos = len(data)
            self.head = data
            return data
        if pos == self.next and self.delivered:
            data = self.fh.read(n)
            self.pos = pos + len(data)
            if self.opcode == Opcode.FOOTER:  # the closing magic
                if len(data) < n:
                    raise _Truncated(pos, "closing magic bytes", "the file ends without the closing magic bytes")
                return data
            if not data:
                raise _Truncated(pos, f"end of file at byte {pos}", f"the file ends at byte {pos} without a Footer record")
            self.start, self.opcode, self.in_header, self.delivered = pos, data[0], True, False
            return data
        if n < 0 or pos + n > self.next:
            raise _Corrupt(f"a field of {n} bytes at byte {pos} runs past the end of the record "
                           f"({self.next - pos} bytes left)")
        data = self.fh.read(n)
        self.pos = pos + len(data)
        if self.opcode == Opcode.ATTACHMENT:
            # the CRC sits right after the data, and trailing bytes may follow it (the MCAP spec lets records
            # grow new fields): keep the running CRC at each read's start and the 4-byte reads, so the check
            # can find the CRC field from the record's own field lengths
            self.att_crc_at[pos] = self.att_crc
            if n == 4:
                self.att_words[pos] = data
            self.att_crc = zlib.crc32(data, self.att_crc)
        return data


class RecordReader:
    """One pass over the records of an MCAP file, through ``mcap.stream_reader.StreamReader``.

    Iterating yields the library's ``Schema``, ``Channel``, ``Message``,
    ``Metadata`` and ``Attachment`` records in file order (schemas and channels
    of the summary section too: a channel without messages may be recorded
    only there; consumers keep the first record of each id). ``where`` names
    the top-level record being read and ``offset`` its first byte, for the
    callers' error messages.
    """

    def __init__(self, path: str | os.PathLike[str], *, recover: bool = False, validate_crcs: bool = True,
                 progress: Callable[[int, int], None] | None = None, max_record: int | None = None) -> None:
        self.path = str(path)
        self.recover = recover
        self.validate_crcs = validate_crcs
        self.progress = progress
        self.max_record = MAX_BYTES if max_record is None else max_record
        self.where = "file header"
        self.offset = 0
        self.size = 0
        self.loss: Loss | None = None
        self.messages = 0
        self.chunks = 0
        self.inflated = 0  # bytes the compressed chunks declared so far (capped by SEC_MAX_BYTES)

    # ------------------------------------------------------------- errors
    def error(self, message: str, record: str | None = None, code: str = "bad-mcap") -> ReadError:
        return ReadError(message, Location(file=self.path, record=record or self.where), code)

    def _truncated(self, pos: int, what: str, detail: str) -> None:
        """Raise, or in recover mode note the loss (the walk then ends)."""
        if self.recover:
            assert self.loss is not None
            self.loss.offset, self.loss.record = pos, what
            return
        raise self.error(f"truncated MCAP file: {detail}; use --recover (recover=True) to read the complete part",
                         what, "truncated")

    def _failed(self, tracked: _Tracked, exc: Exception, in_summary: bool) -> None:
        """Translate what the library raised while reading a top-level record (or the magic bytes)."""
        if tracked.opcode is None and tracked.pos <= 8:  # the opening magic bytes
            head = tracked.head
            if not head:
                raise self.error("empty file, not an MCAP log", "file header", "not-mcap") from None
            if len(head) < 8 and _MAGIC.startswith(head):
                if self.recover:
                    self._truncated(0, "file header", "")
                    return
                raise self.error(f"truncated MCAP file: only {len(head)} bytes", "file header", "truncated") from None
            raise self.error("not an MCAP file (the file does not start with the MCAP magic bytes)",
                             "file header", "not-mcap") from None
        where = tracked.where
        if isinstance(exc, RecordLengthLimitExceeded):
            raise self.error(f"{record_name(tracked.opcode or 0)} record of {tracked.length} bytes exceeds the limit "
                             f"of {self.max_record} bytes (set SEC_MAX_BYTES to raise it)", where, "too-large") from None
        if isinstance(exc, CRCValidationError) and isinstance(exc.record, DataEnd):
            if self.recover:
                assert self.loss is not None
                if not self.loss.corrupt_chunks:  # damage outside the chunks: cannot say where
                    self.loss.corrupt_chunks.append(f"{where}: data section CRC mismatch")
                return
            raise self.error(f"data section CRC mismatch (stored 0x{exc.expected:08x}, computed 0x{exc.actual:08x}): "
                             "the file is corrupted", where, "crc") from None
        if tracked.opcode == Opcode.FOOTER and tracked.pos >= tracked.next:  # closing magic present but wrong
            self._truncated(tracked.next, "closing magic bytes", "the file does not end with the closing magic bytes")
            return
        if in_summary and self.recover:  # the data section was read whole; a damaged index loses nothing
            return
        raise self.error(f"corrupted {record_name(tracked.opcode or 0)} record: {_reason(exc)}", where,
                         "corrupt-record") from None

    # ------------------------------------------------------------- walking
    def __iter__(self) -> Iterator[LogRecord]:
        try:
            fh = open(self.path, "rb")
        except IsADirectoryError:
            raise ReadError("is a directory, not an MCAP file", Location(file=self.path), "unreadable") from None
        except FileNotFoundError:
            raise ReadError("no such file", Location(file=self.path), "unreadable") from None
        except OSError as exc:
            raise ReadError(f"cannot read: {exc.strerror or exc}", Location(file=self.path), "unreadable") from None
        with fh:
            yield from self._walk(fh)

    def _walk(self, fh: IO[bytes]) -> Iterator[LogRecord]:
        self.size = size = os.fstat(fh.fileno()).st_size
        self.loss = loss = Loss(size)
        tracked = _Tracked(fh, size)
        reader = StreamReader(tracked, skip_magic=False, emit_chunks=True,  # type: ignore[arg-type]
                              validate_crcs=self.validate_crcs, record_size_limit=self.max_record)
        records = reader.records
        report = self.progress
        in_summary = False
        while True:
            try:
                record = next(records)
            except StopIteration:
                if report is not None:
                    report(size, size)
                return
            except _Truncated as exc:
                self._truncated(*exc.args)
                return
            except _Corrupt as exc:
                if in_summary and self.recover:
                    return
                raise self.error(f"corrupted {record_name(tracked.opcode or 0)} record: {exc}", tracked.where,
                                 "corrupt-record") from None
            except Exception as exc:  # noqa: BLE001 - whatever the library raised on these bytes, said with the place
                self._failed(tracked, exc, in_summary)
                return
            tracked.deliver()
            self.offset, self.where = tracked.start, tracked.where
            cls = type(record)
            if cls is Chunk:
                if in_summary:
                    continue
                chunk_records = self._chunk(record)  # type: ignore[arg-type]
                n = operator.countOf(map(type, chunk_records), Message)
                self.messages += n
                loss.messages = self.messages
                self.chunks += 1
                yield from chunk_records
                if report is not None:
                    report(tracked.next, size)
            elif cls in _YIELDED:
                if in_summary and cls is not Schema and cls is not Channel:
                    continue
                if cls is Message:
                    self.messages += 1
                    loss.messages = self.messages
                elif cls is Attachment and self.validate_crcs:
                    self._check_attachment(tracked, record)  # type: ignore[arg-type]
                yield record  # type: ignore[misc]
            elif cls is DataEnd:
                in_summary = True
            elif cls is Footer:
                in_summary = True

    def _check_attachment(self, tracked: _Tracked, record: Attachment) -> None:
        """The Attachment CRC (of the fields before it), which the library reads past unchecked.

        The CRC field follows the data; bytes after it are fields of a later
        MCAP version, which readers skip (the spec's rule for every record).
        """
        fields = 8 + 8 + 4 + len(record.name.encode()) + 4 + len(record.media_type.encode()) + 8 + len(record.data)
        at = tracked.start + 9 + fields
        stored_bytes = tracked.att_words.get(at)
        computed = tracked.att_crc_at.get(at)
        if stored_bytes is None or computed is None:
            raise self.error("corrupted Attachment record: its fields do not end with a CRC", code="corrupt-record")
        (stored,) = struct.unpack("<I", stored_bytes)
        if stored != 0 and stored != computed:
            raise self.error(f"corrupted Attachment record: CRC mismatch (stored 0x{stored:08x}, "
                             f"computed 0x{computed:08x})", code="corrupt-record")

    def _chunk(self, chunk: Chunk) -> list[LogRecord]:
        """The records inside one chunk; a damaged chunk raises (or is skipped in recover mode).

        The chunk is decompressed here, never past the size it declares, and its
        records are counted before the library parses them (:func:`_scan_records`);
        the library then breaks up the plain bytes.
        """
        try:
            self._check_chunk(chunk)
            data = self._inflate(chunk)
            _scan_records(data, max_rows())
            plain = Chunk(compression="", data=data, message_start_time=chunk.message_start_time,
                          message_end_time=chunk.message_end_time, uncompressed_crc=0, uncompressed_size=len(data))
            records = breakup_chunk(plain, validate_crc=False)
        except _Corrupt as exc:
            reason = str(exc)
        except _TooLarge as exc:
            raise self.error(f"chunk {exc.args[0]} (set {exc.args[1]} to raise it)", code="too-large") from None
        except Exception as exc:  # noqa: BLE001 - the decompressors and the library's record parsing, said with the place
            reason = _reason(exc, chunk.compression)
        else:
            return records  # type: ignore[return-value]
        if self.recover:
            assert self.loss is not None
            self.loss.corrupt_chunks.append(f"{self.where}: {reason}")
            return []
        raise self.error(f"corrupted chunk: {reason}", code="corrupt-chunk")

    def _check_chunk(self, chunk: Chunk) -> None:
        """Refuse what would make the library allocate unbounded memory or misread the chunk."""
        if chunk.compression not in _COMPRESSIONS:  # the library would take an unknown one for uncompressed
            raise _Corrupt(f"unknown compression {chunk.compression!r}")
        if chunk.uncompressed_size > self.max_record:
            raise _Corrupt(f"uncompressed size {chunk.uncompressed_size} exceeds the limit of {self.max_record} bytes")
        if chunk.compression == "":
            if len(chunk.data) != chunk.uncompressed_size:
                raise _Corrupt(f"holds {len(chunk.data)} bytes, declares {chunk.uncompressed_size}")
            return
        cap = max_bytes()
        if self.inflated + chunk.uncompressed_size > cap:  # time, not only memory: a log of small bombs
            raise _TooLarge(f"would bring the compressed chunks of the log to more than {cap} bytes decompressed "
                            f"({self.inflated} before it, {chunk.uncompressed_size} declared here)", "SEC_MAX_BYTES")
        self.inflated += chunk.uncompressed_size

    def _inflate(self, chunk: Chunk) -> bytes:
        """The chunk's records as bytes, decompressed no further than the size the chunk declares.

        Each codec's own declared size (the zstd frame's, the lz4 frame's) must
        agree with the chunk's before decompressing, and the decompressor is
        stopped one byte past the chunk's size: a frame that inflates further is
        refused, whatever its header says (``lz4.frame.decompress`` trusts the data).
        """
        size, data, compression = chunk.uncompressed_size, chunk.data, chunk.compression
        if compression == "zstd":
            try:
                import zstandard
            except ImportError:
                raise UnsupportedCompressionError("zstandard") from None
            try:
                declared = zstandard.frame_content_size(data)
            except zstandard.ZstdError as exc:
                raise _Corrupt(f"not zstd data ({exc})") from None
            if declared not in (-1, size):
                raise _Corrupt(f"zstd frame declares {declared} bytes, the chunk {size}")
            try:  # the frame's size (checked above) or at most `size` bytes; more is an error
                out = zstandard.ZstdDecompressor().decompress(data, max_output_size=max(size, 1))
            except zstandard.ZstdError as exc:
                if declared == -1:
                    raise _Corrupt(f"the zstd data does not decompress to the {size} bytes the chunk declares "
                                   f"({exc})") from None
                raise
        elif compression == "lz4":
            try:
                import lz4.frame
            except ImportError:
                raise UnsupportedCompressionError("lz4") from None
            try:
                declared = lz4.frame.get_frame_info(data)["content_size"]
            except RuntimeError as exc:
                raise _Corrupt(f"not lz4 frame data ({exc})") from None
            if declared not in (0, size):  # 0: the frame does not say
                raise _Corrupt(f"lz4 frame declares {declared} bytes, the chunk {size}")
            decompressor = lz4.frame.LZ4FrameDecompressor()
            out = decompressor.decompress(data, max_length=size + 1)
            if len(out) > size:
                raise _Corrupt(f"the lz4 data inflates past the {size} bytes the chunk declares")
            if not decompressor.eof:
                raise _Corrupt(f"the lz4 frame ends early ({len(out)} of {size} bytes)")
        else:
            out = data
        if len(out) != size:
            raise _Corrupt(f"decompresses to {len(out)} bytes, declares {size}")
        if self.validate_crcs and chunk.uncompressed_crc != 0:
            crc = zlib.crc32(out)
            if crc != chunk.uncompressed_crc:
                raise CRCValidationError(expected=chunk.uncompressed_crc, actual=crc, record=chunk)
        return out


_HEADER = struct.Struct("<BQ")


def _scan_records(data: bytes, cap: int) -> int:
    """The number of records in a chunk's bytes, their framing checked before the library parses them.

    One header read per record: a record may not run past the chunk, opcode
    0x00 is reserved (a chunk of zeros would otherwise be hundreds of millions
    of empty records), and more than ``cap`` records (``SEC_MAX_ROWS``) is a
    ``too-large`` chunk, since the library holds one chunk's records at a time.
    """
    pos, n, end = 0, 0, len(data)
    unpack = _HEADER.unpack_from
    while pos < end:
        if end - pos < 9:
            raise _Corrupt(f"the record header at byte {pos} of its records runs past their end")
        opcode, length = unpack(data, pos)
        if opcode == 0:
            raise _Corrupt(f"the record at byte {pos} of its records has the reserved opcode 0x00")
        if length > end - pos - 9:
            raise _Corrupt(f"the {record_name(opcode)} record at byte {pos} of its records runs past their end")
        pos += 9 + length
        n += 1
        if n > cap:
            raise _TooLarge(f"holds more than {cap} records", "SEC_MAX_ROWS")
    return n


def _reason(exc: BaseException, compression: str = "") -> str:
    """What went wrong, in words, for an exception raised by the mcap library or a decompressor."""
    if isinstance(exc, CRCValidationError):
        return f"CRC mismatch (stored 0x{exc.expected:08x}, computed 0x{exc.actual:08x})"
    if isinstance(exc, UnsupportedCompressionError):
        return f"{exc} (pip install lz4 or zstandard)"
    if isinstance(exc, (EndOfFile, struct.error)):
        return "a record runs past the end of its data"
    if isinstance(exc, UnicodeDecodeError):
        return "a string is not UTF-8"
    name = type(exc).__name__
    if name == "ZstdError":
        return f"cannot decompress zstd data ({exc})"
    if isinstance(exc, RuntimeError) and compression:  # lz4.frame raises RuntimeError on bad data
        return f"cannot decompress {compression} data ({exc})"
    if isinstance(exc, McapError):
        return str(exc)
    return f"{name}: {exc}"
