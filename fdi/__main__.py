"""``python -m fdi COMMAND [ARGS]``: the console scripts without their installed names
(``python -m fdi sim --robot configs/reyes_kelly.yaml`` is ``fdi-sim --robot ...``)."""

from __future__ import annotations

import sys

from .cli import entry

COMMANDS = ("sim", "diagnose", "init", "robots", "campaign")


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    usage = f"usage: python -m fdi {{{','.join(COMMANDS)}}} [ARGS] (each: fdi-COMMAND)"
    if args and args[0] in ("-h", "--help"):
        print(usage)
        return 0
    if args and args[0] == "--version":
        from ._version import __version__

        print(f"fdi {__version__}")
        return 0
    if not args or args[0] not in COMMANDS:
        what = f"unknown command {args[0]!r}" if args else "a command is required"
        sys.stderr.write(f"{usage}\nfdi: error: {what}\n")
        return 2
    # each command parses sys.argv as its console script would
    sys.argv = [f"fdi-{args[0]}", *args[1:]]
    return int(getattr(entry, args[0])())


if __name__ == "__main__":
    sys.exit(main())
