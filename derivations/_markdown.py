"""Shared helpers of the derivation scripts: SymPy expressions to Markdown, LaTeX and Python.

Every quantity is printed two ways: LaTeX (common subexpressions named u_0, u_1, ... by
``sympy.cse``, numbers rounded to 6 significant digits for reading), and a Python block with
the same expressions at full precision that runs as it is (``from math import ...``), so a
reader or a test can evaluate what was printed.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import sympy as sp

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:  # running from a clone without installing
    sys.path.insert(0, str(ROOT))

from cdpr_sym.errors import InputError  # noqa: E402
from cdpr_sym.robot import load_robot  # noqa: E402
from verification.sympy_model import _reduce_trig, derive, derive_for  # noqa: E402

LATEX_NAMES = {
    "theta": r"\theta",
    "phi": r"\phi",
    "psi": r"\psi",
    "thetad": r"\dot{\theta}",
    "phid": r"\dot{\phi}",
    "psid": r"\dot{\psi}",
    "xd": r"\dot{x}",
    "yd": r"\dot{y}",
    "zd": r"\dot{z}",
}


def robot_parser(description: str) -> argparse.ArgumentParser:
    """An argument parser with ``--robot ROBOT`` (a built-in name or a TOML file)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument(
        "--robot", default="ipanema1", help="built-in robot name or TOML file (default ipanema1)"
    )
    return parser


def load(ref: str):  # noqa: ANN201 - a RobotSpec
    """Load a robot, or exit with status 2 and a one-line message."""
    try:
        return load_robot(ref)
    except InputError as exc:
        print(f"{Path(sys.argv[0]).name}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def shorten(expr: sp.Expr, angles: Sequence[sp.Symbol]) -> sp.Expr:
    """sin^2 = 1 - cos^2 on the angles (exact; shortens M, G and the paper's case)."""
    return _reduce_trig(expr, list(angles))


def _rounded(expr: sp.Expr, digits: int = 6) -> sp.Expr:
    floats = expr.atoms(sp.Float)
    return expr.xreplace({f: sp.Float(f, digits) for f in floats})


def _latex_symbols(expr: sp.Expr) -> str:
    names = {s: LATEX_NAMES[s.name] for s in expr.free_symbols if s.name in LATEX_NAMES}
    return sp.latex(_rounded(expr), symbol_names=names)


def matrix_section(
    title: str,
    symbol: str,
    matrix: sp.Matrix,
    python_name: str,
    *,
    inputs: str,
    note: str = "",
    entries: bool = False,
    cse: bool = True,
    preamble: Sequence[tuple[sp.Symbol, sp.Expr]] = (),
) -> str:
    """Markdown for one matrix: CSE'd LaTeX, then a runnable Python block.

    Parameters
    ----------
    title : str
        Section title (with the paper's equation number).
    symbol : str
        LaTeX name of the quantity (``M``, ``C\\dot q``).
    matrix : sympy.Matrix
        The expressions.
    python_name : str
        Variable name in the Python block.
    inputs : str
        What the Python block expects to be defined (a comment line).
    note : str
        Markdown text under the title.
    entries : bool
        Print the non-zero entries one by one (upper triangle of a symmetric matrix) instead of
        the whole matrix.
    cse : bool
        Name common subexpressions (off for expressions that are short already).
    preamble : sequence of (symbol, expression)
        Definitions the Python block needs first (shown in LaTeX elsewhere).
    """
    flat = list(matrix)
    if cse:
        replacements, reduced = sp.cse(flat, symbols=sp.numbered_symbols("u"))
    else:
        replacements, reduced = [], flat
    cse_matrix = sp.Matrix(matrix.rows, matrix.cols, reduced)
    lines = [f"### {title}", ""]
    if note:
        lines += [note, ""]
    if replacements:
        lines.append("Common subexpressions:")
        lines.append("")
        lines.append("$$")
        lines.append(r"\begin{aligned}")
        lines += [
            f"{sp.latex(name)} &= {_latex_symbols(value)} \\\\" for name, value in replacements
        ]
        lines.append(r"\end{aligned}")
        lines.append("$$")
        lines.append("")
    symmetric = matrix.is_square and matrix.rows > 1 and (matrix - matrix.T).is_zero_matrix
    if entries:
        lines.append(
            f"Non-zero entries of ${symbol}$"
            + (" (upper triangle; the matrix is symmetric)" if symmetric else "")
            + ", rows and columns numbered from 1:"
        )
        lines.append("")
        lines.append("$$")
        lines.append(r"\begin{aligned}")
        for i in range(matrix.rows):
            for j in range(matrix.cols):
                if symmetric and j < i:
                    continue
                value = cse_matrix[i, j]
                if value != 0:
                    index = f"{i + 1}{j + 1}" if matrix.cols > 1 else f"{i + 1}"
                    lines.append(f"{symbol}_{{{index}}} &= {_latex_symbols(value)} \\\\")
        lines.append(r"\end{aligned}")
        lines.append("$$")
    else:
        lines.append("$$")
        lines.append(f"{symbol} = {_latex_symbols(cse_matrix)}")
        lines.append("$$")
    lines.append("")
    lines.append("```python")
    lines.append("from math import cos, exp, sin, sqrt")
    lines.append(f"# inputs: {inputs}")
    for name, value in preamble:
        lines.append(f"{name} = {sp.pycode(value, fully_qualified_modules=False)}")
    for name, value in replacements:
        lines.append(f"{name} = {sp.pycode(value, fully_qualified_modules=False)}")
    rows = [
        "["
        + ", ".join(
            sp.pycode(cse_matrix[i, j], fully_qualified_modules=False) for j in range(matrix.cols)
        )
        + "]"
        for i in range(matrix.rows)
    ]
    lines.append(f"{python_name} = [")
    lines += [f"    {row}," for row in rows]
    lines.append("]")
    lines.append("```")
    lines.append("")
    return "\n".join(lines)


POSE_INPUTS = "theta, phi, psi [rad] (and x, y, z [m] where they appear)"
RATE_INPUTS = "theta, phi, psi [rad]; xd, yd, zd [m/s]; thetad, phid, psid [rad/s]"


def kinematics_sections(spec, cable: int = 1) -> str:  # noqa: ANN001 - a RobotSpec
    """R (eq 4), P (eq 21), the general J row and cable ``cable``'s row (eqs 3, 7-10)."""
    s = derive()
    out = [
        "## Kinematics",
        "",
        matrix_section(
            "R, the platform orientation (paper eq 4, as eq 21 implies)",
            "R",
            s.R,
            "R",
            inputs=POSE_INPUTS,
            note=r"$R = R_z(\psi)\,R_y(\phi)\,R_x(\theta)$, from the three elementary rotations.",
        ),
        matrix_section(
            "P, the Euler-rate map (paper eq 21)",
            "P",
            s.P,
            "P",
            inputs=POSE_INPUTS,
            note=(
                r"Derived, not typed: $[\omega]_\times = \dot R R^T$ with "
                r"$\dot R = \sum_k \partial R/\partial \alpha_k\,\dot\alpha_k$, then "
                r"$P = \partial\omega/\partial[\dot\theta, \dot\phi, \dot\psi]$, so that "
                r"$\omega = P\,[\dot\theta, \dot\phi, \dot\psi]^T$ in the base frame. "
                r"$\det P = \cos\phi$: singular at $\phi = \pm\pi/2$."
            ),
        ),
        matrix_section(
            "A row of J, general (paper eqs 3, 7-10)",
            "J_i",
            s.jacobian_row,
            "J_row",
            inputs=POSE_INPUTS + "; anchor a_x, a_y, a_z; attachment b_x, b_y, b_z [m]",
            note=(
                r"With $l_i = c - a_i + R b_i$ (eq 3) and $S_i = l_i/|l_i|$ (eq 8), the length "
                r"rate is $\dot l_i = S_i\cdot(\dot c + \omega\times R b_i)$ (eq 7); the row is "
                r"its gradient with respect to the twist $t = [\dot c; \omega]$, which is "
                r"$[S_i^T, ((R b_i)\times S_i)^T]$ (eq 10), so $\dot L = J t$ (eq 9)."
            ),
        ),
    ]
    k = cable - 1
    numbers = {
        **dict(zip(s.anchor, map(float, spec.anchors[k]), strict=True)),
        **dict(zip(s.attachment, map(float, spec.attachments[k]), strict=True)),
    }
    row = s.jacobian_row.xreplace(
        {sym: sp.Float(v) if v else sp.Integer(0) for sym, v in numbers.items()}
    )
    out.append(
        matrix_section(
            f"Row {cable} of J for {spec.name} (paper eq 10)",
            f"J_{{{cable}}}",
            row,
            f"J_{cable}",
            inputs="x, y, z [m]; theta, phi, psi [rad]",
            note=(
                f"Cable {cable}: anchor $a_{{{cable}}} = {list(map(float, spec.anchors[k]))}$ m"
                f" (base frame), attachment $b_{{{cable}}} = "
                f"{list(map(float, spec.attachments[k]))}$ m (platform frame)."
            ),
            entries=True,
        )
    )
    return "\n".join(out)


def dynamics_sections(spec) -> str:  # noqa: ANN001 - a RobotSpec
    """M (eqs 24-25), C q' (eq 26) and G (eq 23) of one robot, from its energy."""
    s = derive_for(spec)
    angles = list(s.q[3:6])
    paper_case = not any(spec.com)
    mass = s.M.applyfunc(lambda e: shorten(e, angles))
    grav = s.G.applyfunc(lambda e: shorten(e, angles))
    cqd = s.C_qd.applyfunc(lambda e: shorten(e, angles)) if paper_case else s.C_qd
    energy = (
        r"From the energy of the rigid body with its centre of mass at $R r_c$ from $c$: "
        r"$T = \tfrac12 m\,|\dot c + \omega\times R r_c|^2 + \tfrac12\,\omega^T R I_c R^T \omega$, "
        r"$V = -m\,g\cdot(c + R r_c)$, $\omega = P\dot\theta$ "
        f"(here $m = {spec.mass:g}$ kg, $r_c = {list(map(float, spec.com))}$ m, "
        f"$g = {list(map(float, spec.gravity))}$ m/s$^2$)."
    )
    return "\n".join(
        [
            "## Dynamics",
            "",
            energy,
            "",
            matrix_section(
                "M, the mass matrix (paper eqs 24-25, general CoM)",
                "M",
                mass,
                "M",
                inputs=POSE_INPUTS,
                note=(
                    r"$M = \partial^2 T/\partial\dot q^2$. With the CoM at $c$ (the paper's case) "
                    r"this is $\mathrm{blkdiag}(m I_3, P^T I_P P)$, $I_P = R I R^T$ (eqs 24-25)."
                ),
                entries=True,
            ),
            matrix_section(
                "C q', the Coriolis and centrifugal vector (paper eq 26, general CoM)",
                r"C\dot q",
                cqd,
                "C_qd",
                inputs=RATE_INPUTS,
                note=(
                    r"From Lagrange's equations: $C\dot q = "
                    r"\frac{\partial(\partial T/\partial\dot q)}{\partial q}\dot q"
                    r" - \frac{\partial T}{\partial q}$. With the CoM at $c$ it reduces to eq 26, "
                    r"$[0;\ P^T(I_P \dot P\dot\theta + (P\dot\theta)\times I_P P\dot\theta)]$."
                    + (
                        ""
                        if paper_case
                        else " Printed as derived (not shortened): the CoM offset makes it long."
                    )
                ),
                entries=True,
            ),
            matrix_section(
                "G, the gravity vector (paper eq 23's gravity term)",
                "G",
                grav,
                "G",
                inputs=POSE_INPUTS,
                note=(
                    r"$G = \partial V/\partial q$; the paper's $M G = [0, 0, m g, 0, 0, 0]$ is the "
                    r"case $r_c = 0$."
                ),
                entries=True,
            ),
        ]
    )


def rbf_sections(n: int = 2, l: int = 2) -> str:  # noqa: E741 - the paper's l
    """Phi, y and the partials A = dPhi/dm, B = dPhi/ds for n inputs and l neurons (eqs 30-42),
    derived in SymPy and checked against the closed forms of eqs 41-42."""
    x = sp.Matrix(sp.symbols(f"x1:{n + 1}", real=True))
    m = sp.Matrix([sp.Symbol(f"m_{i + 1}_{k + 1}", real=True) for k in range(l) for i in range(n)])
    s = sp.Matrix([sp.Symbol(f"s_{i + 1}_{k + 1}", real=True) for k in range(l) for i in range(n)])
    w = sp.Matrix(sp.symbols(f"w1:{l + 1}", real=True))
    net = [sum(s[k * n + i] ** 2 * (x[i] - m[k * n + i]) ** 2 for i in range(n)) for k in range(l)]
    phi = sp.Matrix([sp.exp(-e) for e in net])
    y = (w.T * phi)[0]
    a_mat = sp.Matrix.hstack(*[phi[k : k + 1, :].jacobian(m).T for k in range(l)])
    b_mat = sp.Matrix.hstack(*[phi[k : k + 1, :].jacobian(s).T for k in range(l)])
    # closed forms (eqs 41-42): non-zero only in neuron k's block
    ok = True
    for k in range(l):
        for r in range(n * l):
            i, block = r % n, r // n
            a_ref = 2 * s[r] ** 2 * (x[i] - m[r]) * phi[k] if block == k else 0
            b_ref = -2 * s[r] * (x[i] - m[r]) ** 2 * phi[k] if block == k else 0
            ok &= sp.simplify(a_mat[r, k] - a_ref) == 0 and sp.simplify(b_mat[r, k] - b_ref) == 0
    names = sp.Matrix(sp.symbols(f"Phi1:{l + 1}", positive=True))
    shown = {phi[k]: names[k] for k in range(l)}
    inputs = f"x1..x{n}; centres m_i_k and inverse widths s_i_k (input i, neuron k)"
    defs = [(names[k], phi[k]) for k in range(l)]
    verdict = (
        "**Checked:** every entry of A and B equals the closed form of eqs 41-42 "
        "(`sympy.simplify` of the difference is 0), and is zero outside neuron k's block."
        if ok
        else "**MISMATCH** with the closed forms of eqs 41-42."
    )
    stacking = ", ".join(sp.latex(v) for v in m)
    return "\n".join(
        [
            f"## RBF network partials (paper eqs 30-42), n = {n} inputs, l = {l} neurons",
            "",
            r"$\mathrm{net}_k = \sum_i s_{ik}^2 (x_i - m_{ik})^2$ (eq 32), "
            r"$\Phi_k = e^{-\mathrm{net}_k}$ (eq 31), $y = w^T\Phi$ (eqs 30, 35); "
            "centres and inverse widths stacked neuron by neuron (eqs 33-34): "
            f"$m = [{stacking}]^T$. "
            r"$A = [\partial\Phi_1/\partial m\ \cdots\ \partial\Phi_l/\partial m]$ and "
            r"$B = [\partial\Phi_1/\partial s\ \cdots\ \partial\Phi_l/\partial s]$, each "
            f"$(n l)\\times l = {n * l}\\times{l}$ (eqs 39-42), "
            r"derived by differentiating $\Phi$.",
            "",
            "$$",
            r"y = "
            + sp.latex(y.xreplace(shown))
            + r",\qquad "
            + r",\ ".join(f"{sp.latex(names[k])} = {sp.latex(phi[k])}" for k in range(l)),
            "$$",
            "",
            "Neuron k's block (rows (k-1)n+1 ... kn of column k; everything else is 0):",
            "",
            "$$",
            r"\frac{\partial\Phi_k}{\partial m_{ik}} = 2 s_{ik}^2 (x_i - m_{ik})\,\Phi_k,"
            r"\qquad \frac{\partial\Phi_k}{\partial s_{ik}} = -2 s_{ik} (x_i - m_{ik})^2\,\Phi_k",
            "$$",
            "",
            matrix_section(
                "A = dPhi/dm (eqs 39, 41)",
                "A",
                a_mat.xreplace(shown),
                "A",
                inputs=inputs,
                cse=False,
                preamble=defs,
            ),
            matrix_section(
                "B = dPhi/ds (eqs 40, 42)",
                "B",
                b_mat.xreplace(shown),
                "B",
                inputs=inputs,
                cse=False,
                preamble=defs,
            ),
            verdict,
            "",
        ]
    )


def python_blocks(markdown: str) -> list[str]:
    """The ```python blocks of a Markdown text."""
    blocks, current, inside = [], [], False
    for line in markdown.splitlines():
        if line.strip() == "```python":
            inside, current = True, []
        elif inside and line.strip() == "```":
            inside = False
            blocks.append("\n".join(current))
        elif inside:
            current.append(line)
    return blocks


def evaluate(block: str, values: dict[str, float]) -> dict[str, object]:
    """Run one printed Python block with the given inputs; returns its variables."""
    namespace: dict[str, object] = dict(values)
    exec(compile(block, "<derivation>", "exec"), namespace)  # noqa: S102 - our own output
    return namespace
