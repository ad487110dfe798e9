"""Print M (eqs 24-25), C q' (eq 26) and G (eq 23) of a robot as Markdown, from its energy.

Usage: ``python derivations/dynamics.py --robot ROBOT``
"""

from __future__ import annotations

import _markdown


def main() -> int:
    """Parse the arguments and print the dynamics derivation."""
    args = _markdown.robot_parser(__doc__.splitlines()[0]).parse_args()
    spec = _markdown.load(args.robot)
    print(f"# Dynamics of {spec.name}\n")
    print(_markdown.dynamics_sections(spec))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
