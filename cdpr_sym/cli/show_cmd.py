"""``cdpr-sym show ROBOT``: a summary of one robot."""

from __future__ import annotations

import argparse

from cdpr_sym.cli.common import add_json_argument, add_robot_argument, print_json


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``show`` subcommand."""
    p = sub.add_parser(
        "show",
        help="summarise a robot: cables, mass, limits, home pose",
        description="Print a summary of a robot: cables, mass, inertia, limits, home pose.",
    )
    add_robot_argument(p)
    add_json_argument(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the robot's summary (or its normalised content as JSON)."""
    from cdpr_sym.robot import load_robot

    spec = load_robot(args.robot)
    if args.json:
        doc = {"robot": spec.name, **spec.to_dict()}  # the name under `robot`, as everywhere
        del doc["name"]
        doc["source"] = spec.source
        doc["digest"] = spec.digest()
        print_json(doc)
    else:
        print(spec.summary())
    return 0
