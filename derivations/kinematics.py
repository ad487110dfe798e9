"""Print R (eq 4), P (eq 21) and a row of J (eqs 3, 7-10) of a robot as Markdown.

Usage: ``python derivations/kinematics.py --robot ROBOT [--cable K]``
"""

from __future__ import annotations

import _markdown


def main() -> int:
    """Parse the arguments and print the kinematics derivation."""
    parser = _markdown.robot_parser(__doc__.splitlines()[0])
    parser.add_argument("--cable", type=int, default=1, help="cable whose J row is printed")
    args = parser.parse_args()
    spec = _markdown.load(args.robot)
    if not 1 <= args.cable <= spec.num_cables:
        parser.error(f"--cable: expected 1..{spec.num_cables}, got {args.cable}")
    print(f"# Kinematics of {spec.name}\n")
    print(_markdown.kinematics_sections(spec, args.cable))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
