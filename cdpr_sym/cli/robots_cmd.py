"""``cdpr-sym robots``: list the built-in robots."""

from __future__ import annotations

import argparse

from cdpr_sym.cli.common import add_json_argument, print_json


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``robots`` subcommand."""
    p = sub.add_parser(
        "robots",
        help="list the built-in robots",
        description="List the built-in robots (ROBOT names every command accepts).",
    )
    add_json_argument(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """List built-in robots with cable count and description."""
    from cdpr_sym.robot import DEFAULT_ROBOT, builtin_names, load_robot

    specs = [load_robot(name) for name in builtin_names()]
    if args.json:
        print_json(
            {
                "default": DEFAULT_ROBOT,
                "robots": [
                    {"name": s.name, "cables": s.num_cables, "description": s.description}
                    for s in specs
                ],
            }
        )
        return 0
    width = max(len(s.name) for s in specs)
    for s in specs:
        mark = " (default)" if s.name == DEFAULT_ROBOT else ""
        print(f"{s.name:{width}s}  {s.num_cables:2d} cables  {s.description}{mark}")
    return 0
