"""Print the RBF network's Taylor-linearisation partials A and B (eqs 30-42) as Markdown.

Usage: ``python derivations/rbf.py [--robot ROBOT] [--inputs N] [--neurons L]``. The network
does not depend on the robot; ``--robot`` is accepted like in the other scripts.
"""

from __future__ import annotations

import _markdown


def main() -> int:
    """Parse the arguments and print the RBF derivation."""
    parser = _markdown.robot_parser(__doc__.splitlines()[0])
    parser.add_argument("--inputs", type=int, default=2, help="number of inputs n (default 2)")
    parser.add_argument("--neurons", type=int, default=2, help="number of neurons l (default 2)")
    args = parser.parse_args()
    if not (1 <= args.inputs <= 4 and 1 <= args.neurons <= 4):
        parser.error("expected 1 <= --inputs, --neurons <= 4 (the printout grows as (n l)^2)")
    _markdown.load(args.robot)
    print("# RBF network\n")
    print(_markdown.rbf_sections(args.inputs, args.neurons))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
