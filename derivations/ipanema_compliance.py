"""IPAnema 1's measured compliance against the elastic-cable model, with one fitted EA.

Pott et al. 2013 (the IPAnema family paper, Mechanism and Machine Science 12, Table 3) measured
the diagonal compliances of IPAnema 1 (1.5 mm Dyneema cables, a 10 kg load) at seven
positions: x 6.4-10.9, y 9.3-15.9, z 20.1-24.7 um/N. The paper's positions are not used here:
the seven positions below are ASSUMED (plausible points of IPAnema 1's workspace, centre,
off-centre in x and y, low and high). The model: the robot file's geometry
(cdpr_sym/robots/ipanema1.toml), a 10 kg platform, the tension solver's tensions (midpoint
objective, the file's limits 0-720 N), straight elastic cables with one EA for all, and
C = K^-1 with K = K_elastic + K_geometric (cdpr_sym.cables.stiffness). EA is fitted by least
squares of the relative errors of the per-axis smallest and largest compliance against the
measured ranges (the only figures available without the positions).

Left out by the model: the drives' compliance (winch, gearbox, motor control loop), the frame's
and the platform's deformation, the pulleys and the cable length between pulley and drum
(which the real cable stretches over: the model's cable ends at the pulley), and the
dependence of Dyneema's EA on load and time (creep).

Usage: ``python derivations/ipanema_compliance.py`` (prints Markdown)
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

from cdpr_sym.cables.stiffness import Stiffness
from cdpr_sym.robot import load_robot
from cdpr_sym.tension.solver import TensionSolver

#: The assumed measurement positions [m] (orientation zero).
POSITIONS = np.array(
    [
        [0.0, 0.0, 1.0],
        [0.5, 0.0, 1.0],
        [0.0, 0.5, 1.0],
        [0.5, 0.4, 1.0],
        [0.0, 0.0, 0.6],
        [0.0, 0.0, 1.4],
        [-0.5, -0.4, 0.8],
    ]
)
#: Pott et al. 2013, Table 3: range of the measured diagonal compliances [um/N] per axis.
MEASURED = {"x": (6.4, 10.9), "y": (9.3, 15.9), "z": (20.1, 24.7)}
LOAD = 10.0  # kg
DIAMETER = 1.5e-3  # m


def compliances(stiff: Stiffness, poses: np.ndarray, tensions: np.ndarray, ea: float) -> np.ndarray:
    """Diagonal translational compliances [um/N] at each pose, shape (7, 3)."""
    K = stiff.with_EA(ea).matrices(poses, tensions)[0]
    return 1e6 * np.array([np.diag(np.linalg.inv(k))[0:3] for k in K])


def fit() -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(EA, poses, tensions, compliances) of the least-squares fit."""
    spec = load_robot("ipanema1")
    spec = spec.replace(mass=LOAD, com=np.zeros(3))
    poses = np.hstack([POSITIONS, np.zeros((len(POSITIONS), 3))])
    result = TensionSolver(spec).solve(poses)
    if not np.all(result.optimal):
        raise SystemExit("an assumed position is not wrench-feasible")
    tensions = result.tensions
    stiff = Stiffness(spec, 1e5)
    target = np.array([v for pair in MEASURED.values() for v in pair])

    def residual(log_ea: float) -> float:
        c = compliances(stiff, poses, tensions, float(np.exp(log_ea)))
        model = np.array([f(c[:, k]) for k in range(3) for f in (np.min, np.max)])
        return float(np.sum(((model - target) / target) ** 2))

    best = optimize.minimize_scalar(residual, bounds=(np.log(1e3), np.log(1e7)), method="bounded")
    ea = float(np.exp(best.x))
    return ea, poses, tensions, compliances(stiff, poses, tensions, ea)


def main() -> int:
    """Print the comparison as Markdown."""
    ea, poses, tensions, c = fit()
    area = np.pi * (DIAMETER / 2) ** 2
    print("# IPAnema 1: measured and modelled compliance\n")
    print(
        f"Fitted EA = {ea:.4g} N (one value for all eight cables; for a 1.5 mm cable, "
        f"E A / (pi d^2 / 4) = {ea / area / 1e9:.3g} GPa). Platform {LOAD:g} kg, tensions from "
        "the tension solver (midpoint of 0-720 N). The positions are assumed, not the "
        "paper's.\n"
    )
    print("| position | x [m] | y [m] | z [m] | tensions [N] | C_xx [um/N] | C_yy | C_zz |")
    print("|---|---|---|---|---|---|---|---|")
    for i, (q, f, ci) in enumerate(zip(poses, tensions, c, strict=True), start=1):
        print(
            f"| P{i} | {q[0]:g} | {q[1]:g} | {q[2]:g} | {f.min():.0f}-{f.max():.0f} | "
            f"{ci[0]:.2f} | {ci[1]:.2f} | {ci[2]:.2f} |"
        )
    print("\n| axis | measured (Pott et al. 2013) [um/N] | model [um/N] |")
    print("|---|---|---|")
    for k, (axis, (lo, hi)) in enumerate(MEASURED.items()):
        print(f"| {axis} | {lo:g}-{hi:g} | {c[:, k].min():.2f}-{c[:, k].max():.2f} |")
    print(
        "\nNot in the model: the drives (winch, gearbox, motor control), the frame and "
        "platform deformation, the pulleys and the cable between pulley and drum, and the "
        "load and time dependence of Dyneema's stiffness. The fitted EA therefore lumps these "
        "compliances into the cables: it is an effective stiffness of this robot, lower than "
        "the cable's own."
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
