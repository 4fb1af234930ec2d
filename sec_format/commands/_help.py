"""What every command's help shares: the exit codes and the epilog that lists them after the examples.

Kept free of heavy imports: ``sec --help`` and ``sec --version`` load it.
"""

from __future__ import annotations

EXIT_OK, EXIT_INVALID, EXIT_UNREADABLE = 0, 1, 2
#: a command line that asks for something impossible (sysexits EX_USAGE)
EXIT_USAGE = 64
#: a bug in the toolkit, never an input problem (EX_SOFTWARE)
EXIT_INTERNAL = 70
#: an output that cannot be written; what was there is kept (EX_CANTCREAT)
EXIT_CANTWRITE = 73
EXIT_INTERRUPTED = 130
#: the reader of standard output went away (``sec ... | head``): 128 + SIGPIPE, as coreutils end
EXIT_BROKEN_PIPE = 141

#: The documented exit codes (README "Exit codes", ``sec --help``); nothing else is ever returned.
EXIT_CODES: dict[int, str] = {
    EXIT_OK: "success; every input valid",
    EXIT_INVALID: "an input was read but is not a valid SEC (or --strict and it has warnings)",
    EXIT_UNREADABLE: "an input cannot be read: missing, not the format, damaged, too large",
    EXIT_USAGE: "usage error: unknown option or format, bad option value, output is an input (see --force)",
    EXIT_INTERNAL: "internal error: a bug in sec, please report it (--debug shows the traceback)",
    EXIT_CANTWRITE: "an output cannot be written (no space, no permission, too large); nothing was replaced",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C)",
    EXIT_BROKEN_PIPE: "the reader of standard output went away (`sec ... | head`); nothing more is printed",
}


def epilog(*examples: str, notes: str = "") -> str:
    r"""The end of a command's ``--help``: its examples, ``notes`` (a paragraph), then the shared exit codes.

    Every command passes its own examples (``click.command(epilog=epilog("sec validate a.json"))``);
    the exit-code table is the same everywhere, from :data:`EXIT_CODES`. ``\b`` keeps click from
    rewrapping the lists.
    """
    parts = []
    if examples:
        parts.append("\b\nExamples:\n" + "\n".join(f"  {e}" for e in examples))
    if notes:
        parts.append(notes)
    parts.append("\b\nExit codes:\n" + "\n".join(f"  {code:<4} {text}" for code, text in EXIT_CODES.items()))
    return "\n\n".join(parts)
