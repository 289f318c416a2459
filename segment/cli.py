"""The ``routekit`` command line.

One parser, one sub-command group per package. Packages contribute their
commands through the ``routekit.commands`` entry-point group (see
``pyproject.toml``), each a ``register(subparsers)`` function, so this module
never imports ``backend`` or ``follow``.

Errors in the user's input (:class:`segment.errors.RoutekitError`) print one
line, ``routekit: error: FILE:LINE: problem``, and exit with status 1; usage
errors exit with 2; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import json
import sys
from importlib.metadata import entry_points

from .errors import RoutekitError

__all__ = ["main", "register", "print_json"]


def print_json(obj) -> None:
    """Print a result as JSON on stdout: sorted keys are not used, so fields keep the documented order."""
    print(json.dumps(obj, indent=2, ensure_ascii=False))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="routekit",
        description="Natural-language route directions to motion through a building.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks instead of one-line errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for ep in sorted(entry_points(group="routekit.commands"), key=lambda e: e.name):
        ep.load()(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = args.func(args)
    except RoutekitError as exc:
        if args.debug:
            raise
        print(f"routekit: error: {exc.location_message()}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("routekit: interrupted", file=sys.stderr)
        return 130
    return int(status or 0)


def register(sub) -> None:
    """Add the ``segment`` command group (filled in by the front-end work)."""
    # The segment group's sub-commands are added by the front-end issue.
    return None


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
