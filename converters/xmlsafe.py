"""The one hardened XML parser every XML reader of the toolkit uses.

SEC files never need a DTD, entities or XInclude, so all of them are off:
entities are not resolved, no DTD is loaded or validated, the network is
never touched, huge trees are refused (libxml2's own limits stay on) and any
``<!DOCTYPE`` is rejected outright, before parsing, with the file and line.
XInclude is never processed (lxml only does that when asked). Every syntax
error becomes a :class:`ReadError` naming the file and the XML line, so the
CLI reports it in one line and exits non-zero.
"""

from __future__ import annotations

import os
import re
from typing import IO, Iterator, Sequence

from lxml import etree

from ..core.errors import Location, ReadError

__all__ = ["PARSER_OPTIONS", "make_parser", "parse", "parse_bytes", "iterparse", "check_no_doctype", "xml_error"]

#: the options of every parser the toolkit builds
PARSER_OPTIONS: dict[str, bool] = dict(
    resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False, huge_tree=False,
)

_PROLOG_LIMIT = 1 << 20  # how far to look for a DOCTYPE before the root element
_TOKEN = re.compile(rb"\s+|<\?.*?\?>|<!--.*?-->|<!DOCTYPE|<!|<", re.S)


def make_parser(*, remove_comments: bool = False, remove_pis: bool = False) -> etree.XMLParser:
    """A fresh hardened parser (parsers are not thread-safe, so one per use).

    ``remove_comments``/``remove_pis`` drop comments and processing instructions
    while parsing, so the text around them is one text node; the hardened
    options cannot be changed.
    """
    return etree.XMLParser(remove_comments=remove_comments, remove_pis=remove_pis, **PARSER_OPTIONS)


def _name(source: object, name: str | None) -> str | None:
    if name is not None:
        return name
    if isinstance(source, (str, os.PathLike)):
        return os.fspath(source)
    return None


def _head(data: bytes) -> bytes:
    """The prolog as ASCII-compatible bytes (UTF-16/32 files are decoded first)."""
    for bom, enc in ((b"\xff\xfe\x00\x00", "utf-32-le"), (b"\x00\x00\xfe\xff", "utf-32-be"),
                     (b"\xff\xfe", "utf-16-le"), (b"\xfe\xff", "utf-16-be")):
        if data.startswith(bom):
            return data[len(bom):].decode(enc, "replace").encode("utf-8", "replace")
    if data.startswith(b"\xef\xbb\xbf"):
        return data[3:]
    if data[:4] in (b"<\x00?\x00", b"\x00<\x00?"):
        return data.decode("utf-16-le" if data[0] == 0x3C else "utf-16-be", "replace").encode("utf-8", "replace")
    return data


def check_no_doctype(head: bytes, file: str | None) -> None:
    """Raise :class:`ReadError` if the prolog in ``head`` holds a ``<!DOCTYPE`` (GraphML needs none)."""
    data = _head(head)
    pos = 0
    while pos < len(data):
        m = _TOKEN.match(data, pos)
        if m is None:
            return  # text before the root: the parser will complain with a line number
        tok = m.group()
        if tok == b"<!DOCTYPE":
            line = data.count(b"\n", 0, pos) + 1
            raise ReadError("refusing a document type declaration (<!DOCTYPE>): SEC files need no DTD, "
                            "and DTDs are how entity expansion and external-entity attacks get in",
                            Location(file=file, line=line), "xml-doctype")
        if tok in (b"<", b"<!"):
            return  # the root element (or a CDATA/garbage the parser rejects)
        pos = m.end()


def xml_error(exc: etree.XMLSyntaxError | etree.ParseError, file: str | None) -> ReadError:
    """A parser error as a ReadError carrying the XML line and column."""
    line, column = getattr(exc, "position", (None, None)) or (None, None)
    line = getattr(exc, "lineno", None) or line
    msg = getattr(exc, "msg", None) or str(exc)
    msg = re.sub(r",? \(<string>, line \d+\)$", "", msg)
    msg = re.sub(r",? line \d+, column \d+$", "", msg)
    return ReadError(f"not well-formed XML: {msg}", Location(file=file, line=line or None, column=column or None),
                     "xml-syntax")


_BLOCK = 1 << 16  # bytes fed to the pull parser at a time (64 KB measured fastest of 16 KB ... 4 MB)


def _blocks(source: "str | os.PathLike[str] | bytes") -> Iterator[bytes]:
    """The document in blocks, from memory or from the file."""
    if isinstance(source, (bytes, bytearray, memoryview)):
        data = bytes(source)
        for at in range(0, len(data), _BLOCK):
            yield data[at:at + _BLOCK]
        return
    with open(source, "rb") as fh:  # type: ignore[arg-type]
        while block := fh.read(_BLOCK):
            yield block


def _read_head(source: "str | os.PathLike[str] | bytes | IO[bytes]") -> bytes:
    if isinstance(source, (bytes, bytearray, memoryview)):
        return bytes(source[:_PROLOG_LIMIT])
    if hasattr(source, "read"):
        raise TypeError("pass a path or bytes")
    with open(source, "rb") as fh:  # type: ignore[arg-type]
        return fh.read(_PROLOG_LIMIT)


def _refuse_dtd_seen(tree: "etree._ElementTree", file: str | None, line: int | None) -> None:
    """Backstop for a DOCTYPE the prolog scan missed (e.g. after a 1 MB comment)."""
    info = tree.docinfo
    if info.internalDTD is not None or info.externalDTD is not None or info.system_url or info.public_id:
        raise ReadError("refusing a document type declaration (<!DOCTYPE>): SEC files need no DTD",
                        Location(file=file, line=line), "xml-doctype")


def check_size(source: "str | os.PathLike[str] | bytes", file: str | None) -> None:
    """Refuse a document larger than ``SEC_MAX_BYTES`` before parsing it (every XML input goes through here)."""
    from ..core.limits import check_size as _check

    if isinstance(source, (bytes, bytearray, memoryview)):
        size = len(source)
    else:
        try:
            size = os.path.getsize(source)
        except OSError:
            return  # the parse reports the unreadable file
    _check(size, file)


def parse(source: "str | os.PathLike[str] | bytes", name: str | None = None, *,
          remove_comments: bool = False, remove_pis: bool = False) -> "etree._ElementTree":
    """The whole document as a tree, parsed safely; errors as ReadError with the line."""
    file = _name(source, name)
    check_size(source, file)
    try:
        check_no_doctype(_read_head(source), file)
        parser = make_parser(remove_comments=remove_comments, remove_pis=remove_pis)
        if isinstance(source, (bytes, bytearray, memoryview)):
            tree = etree.ElementTree(etree.fromstring(bytes(source), parser))
        else:
            tree = etree.parse(os.fspath(source), parser)
    except (etree.XMLSyntaxError, etree.ParseError) as exc:
        raise xml_error(exc, file) from None
    except OSError as exc:
        raise ReadError(f"cannot read: {exc.strerror or exc}", Location(file=file), "io") from None
    _refuse_dtd_seen(tree, file, 1)
    return tree


def parse_bytes(data: bytes, name: str | None = None) -> "etree._ElementTree":
    return parse(data, name)


def iterparse(source: "str | os.PathLike[str] | bytes", events: Sequence[str] = ("end",), *,
              tag: str | Sequence[str] | None = None, name: str | None = None,
              remove_comments: bool = False, remove_pis: bool = False) -> Iterator[tuple[str, "etree._Element"]]:
    """Stream ``(event, element)`` pairs with the hardened options; errors as ReadError with the line.

    The caller should ``clear()`` elements it is done with so memory stays flat.
    ``remove_comments``/``remove_pis`` as for :func:`make_parser`.
    """
    file = _name(source, name)
    check_size(source, file)
    try:
        check_no_doctype(_read_head(source), file)
    except OSError as exc:
        raise ReadError(f"cannot read: {exc.strerror or exc}", Location(file=file), "io") from None
    want = tuple(events)
    ev = want if "start" in want else ("start",) + want
    try:
        # a pull parser fed in blocks: the same libxml2 parser as iterparse with fewer round trips
        # (measured about a fifth faster on a 55 MB file)
        parser = etree.XMLPullParser(events=ev, tag=tag, remove_comments=remove_comments, remove_pis=remove_pis,
                                     **PARSER_OPTIONS)
        first = True
        for block in _blocks(source):
            parser.feed(block)
            for event, elem in parser.read_events():
                if first and event == "start":
                    _refuse_dtd_seen(elem.getroottree(), file, elem.sourceline)
                    first = False
                if event in want:
                    yield event, elem
        parser.close()
        for event, elem in parser.read_events():
            if event in want:
                yield event, elem
    except (etree.XMLSyntaxError, etree.ParseError) as exc:
        raise xml_error(exc, file) from None
    except OSError as exc:
        raise ReadError(f"cannot read: {exc.strerror or exc}", Location(file=file), "io") from None
