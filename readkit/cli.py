"""`readkit` command line: one module per subcommand under readkit/commands (add_arguments, run).

Only the invoked command's module is imported (`readkit audit` need not import what `readkit items`
or `readkit bench` use); `readkit --help`, or options before the command, import them all for their
help lines.

Exit codes (ARCHITECTURE.md): 0 nothing failed, 1 a check failed, 2 bad input or usage.
Bad input prints one line naming the file and key; tracebacks only with --debug (an unexpected
exception also prints one "readkit: error: internal error (...)" line and exits 2).
"""
from __future__ import annotations

import argparse
import importlib
import sys

from readkit import __version__
from readkit.messages import one_line

COMMANDS = {
    "render": "readkit.commands.render",
    "audit": "readkit.commands.audit",
    "bench": "readkit.commands.bench",
    "init": "readkit.commands.init",
    "items": "readkit.commands.items",
}


def main(argv=None) -> int:
    from reference_shading.memory import command_allocator

    command_allocator()        # freed temporaries reused, no madvise(MADV_HUGEPAGE) stalls (benchmarks/README.md)
    parser = argparse.ArgumentParser(prog="readkit", description="Does the roster read? Team, class, weapon, style.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    parser.add_argument("--version", action="version", version=f"readkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    argv = sys.argv[1:] if argv is None else list(argv)
    invoked = _invoked(argv)
    modules = {}
    for name, module_name in COMMANDS.items():
        if invoked is not None and name != invoked:
            sub.add_parser(name)               # a choice argparse knows; its arguments are not needed here
            continue
        module = modules[name] = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks on errors")
        module.add_arguments(p)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:          # argparse exits 2 on usage errors, 0 on --help
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(modules[args.command].run(args) or 0)
    except KeyboardInterrupt:
        print("readkit: interrupted; nothing was overwritten", file=sys.stderr)
        return 130
    except (ValueError, OSError) as exc:
        if args.debug:
            raise
        print(f"readkit: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:           # a bug, not bad input: still one line, the traceback with --debug
        if args.debug:
            raise
        print(f"readkit: error: internal error ({type(exc).__name__}: {one_line(exc)}); "
              "run with --debug for the traceback", file=sys.stderr)
        return 2


def _invoked(argv: list[str]) -> str | None:
    """The command named in argv when nothing but --debug comes before it, else None."""
    for a in argv:
        if a == "--debug":
            continue
        return a if a in COMMANDS else None
    return None


if __name__ == "__main__":
    sys.exit(main())
