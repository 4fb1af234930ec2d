"""Helpers shared by the MCAP tests."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parent.parent


def make_log_module() -> ModuleType:
    """bench/make_log.py, imported by path (bench/ is not a package)."""
    name = "sec_bench_make_log"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "bench" / "make_log.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


#: where the Chunk record of :func:`one_chunk_log` begins: the magic (8) and the Header (9 + 4 + 4 + 7)
ONE_CHUNK_AT = 32


def one_chunk_log(data: bytes, compression: str, uncompressed_size: int, uncompressed_crc: int = 0) -> bytes:
    """An MCAP log of a Header, one Chunk record holding ``data`` as given, DataEnd and Footer.

    The chunk is written by hand (the mcap library's record classes, not its
    Writer), so it may declare what its data does not hold: hostile logs.
    The Chunk record starts at byte :data:`ONE_CHUNK_AT`.
    """
    from mcap.data_stream import RecordBuilder
    from mcap.records import Chunk, DataEnd, Footer, Header
    from mcap.writer import MCAP0_MAGIC

    out = RecordBuilder()
    Header(profile="", library="hostile").write(out)
    Chunk(compression=compression, data=data, message_start_time=0, message_end_time=0,
          uncompressed_size=uncompressed_size, uncompressed_crc=uncompressed_crc).write(out)
    DataEnd(0).write(out)
    Footer(0, 0, 0).write(out)
    return MCAP0_MAGIC + out.end() + MCAP0_MAGIC


def zeros_compressed(compression: str, n: int, store_size: bool = True) -> bytes:
    """``n`` zero bytes compressed as one zstd or lz4 frame, compressed 1 MiB at a time (little memory)."""
    piece = bytes(1 << 20)
    parts = []
    if compression == "zstd":
        import zstandard

        cobj = zstandard.ZstdCompressor(write_content_size=store_size).compressobj(size=n if store_size else -1)
        for i in range(0, n, len(piece)):
            parts.append(cobj.compress(piece[:min(len(piece), n - i)]))
        parts.append(cobj.flush())
    else:
        import lz4.frame

        comp = lz4.frame.LZ4FrameCompressor()
        parts.append(comp.begin(source_size=n if store_size else 0))
        for i in range(0, n, len(piece)):
            parts.append(comp.compress(piece[:min(len(piece), n - i)]))
        parts.append(comp.flush())
    return b"".join(parts)
