"""The report's figures, drawn with matplotlib's Agg canvas (no display, no pyplot state).

Every function takes the numbers to draw (computed by the stages) and a PNG path, and returns
the path. Closed-loop figures follow the paper's Figs 6-11 (desired and operated motion per
coordinate) and Fig 13 (cable tensions).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

DPI = 100
COORDINATES = ("x", "y", "z", "theta", "phi", "psi")
UNITS = ("m", "m", "m", "rad", "rad", "rad")
#: Line colour and style of each controller, the same in every figure (dashed styles keep
#: overlapping responses visible).
CONTROLLER_STYLES = {
    "rnac": {"color": "C0", "ls": "-", "lw": 1.6},
    "pd": {"color": "C1", "ls": "-", "lw": 1.1},
    "ctc": {"color": "C2", "ls": "-", "lw": 1.1},
    "rnac-frozen": {"color": "C3", "ls": (0, (4, 2)), "lw": 1.3},
}


def _style(controller: str) -> dict[str, Any]:
    return CONTROLLER_STYLES.get(controller, {"lw": 1.1})


def _shared_legend(fig: Any, ax: Any, ncol: int) -> None:
    """One legend for the whole figure, below the panels."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)


def _figure(width: float, height: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    return path


def _box_edges(lo: np.ndarray, hi: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The 12 edges of the axis-aligned box [lo, hi] as point pairs."""
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    pts = lo + corners * (hi - lo)
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(corners[i] != corners[j]) == 1:
                edges.append((pts[i], pts[j]))
    return edges


def robot_figure(
    path: Path,
    anchors: np.ndarray,
    attachments_base: np.ndarray,
    attachments_platform: np.ndarray,
    rotation: np.ndarray,
    centre: np.ndarray,
    title: str,
) -> Path:
    """3D view of the frame (the bounding box of the anchors and the platform), the platform
    and the cables.

    Parameters
    ----------
    path : pathlib.Path
        PNG to write.
    anchors : numpy.ndarray
        (m, 3) anchors a_i, base frame.
    attachments_base : numpy.ndarray
        (m, 3) attachment points c + R b_i at the pose drawn, base frame.
    attachments_platform : numpy.ndarray
        (m, 3) attachments b_i in the platform frame (for the platform's outline).
    rotation : numpy.ndarray
        (3, 3) R of the pose drawn.
    centre : numpy.ndarray
        (3,) reference point c of the pose drawn.
    title : str
        Figure title.
    """
    fig = _figure(7.5, 6.0)
    ax = fig.add_subplot(projection="3d")
    every = np.vstack([anchors, attachments_base])
    frame_lo, frame_hi = every.min(axis=0), every.max(axis=0)
    for p, q in _box_edges(frame_lo, frame_hi):
        ax.plot(*np.column_stack([p, q]), color="0.75", lw=0.8)
    ax.scatter(*anchors.T, color="k", s=18, depthshade=False, label="anchors a_i")
    for i, (a, b) in enumerate(zip(anchors, attachments_base, strict=True)):
        ax.plot(*np.column_stack([a, b]), color=f"C{i % 10}", lw=1.2)
        ax.text(*a, f" {i + 1}", fontsize=8)
    lo, hi = attachments_platform.min(axis=0), attachments_platform.max(axis=0)
    for p, q in _box_edges(lo, hi):
        ends = centre + np.vstack([p, q]) @ rotation.T
        ax.plot(*ends.T, color="#7a3db8", lw=1.5)
    ax.scatter(
        *attachments_base.T, color="#7a3db8", s=14, depthshade=False, label="platform, c + R b_i"
    )
    ax.scatter(*centre, color="r", marker="+", s=60, label="c (home)")
    span = frame_hi - frame_lo
    ax.set_box_aspect(np.maximum(span, 0.05 * span.max()))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def workspace_figure(
    path: Path,
    slices: Sequence[Mapping[str, Any]],
    title: str,
) -> Path:
    """Wrench-feasible slices side by side.

    Parameters
    ----------
    path : pathlib.Path
        PNG to write.
    slices : sequence of dict
        Each with ``u``, ``v`` (grid axes), ``inside`` (bool array shaped (len(u), len(v))),
        ``labels`` (axis names), ``title``, ``anchors`` ((k, 2) projected anchors) and
        ``home`` ((2,) projected home position).
    title : str
        Figure title.
    """
    from matplotlib.colors import ListedColormap

    fig = _figure(5.2 * len(slices), 4.8)
    cmap = ListedColormap(["#f4d6d2", "#9fd39a"])
    for k, sl in enumerate(slices):
        ax = fig.add_subplot(1, len(slices), k + 1)
        u, v = np.asarray(sl["u"]), np.asarray(sl["v"])
        ax.pcolormesh(
            u,
            v,
            np.asarray(sl["inside"], dtype=float).T,
            cmap=cmap,
            vmin=0,
            vmax=1,
            shading="nearest",
        )
        anchors = np.asarray(sl["anchors"])
        ax.plot(anchors[:, 0], anchors[:, 1], "ks", ms=5, label="anchors (projected)")
        ax.plot(*sl["home"], "r*", ms=12, label="home")
        ax.set_xlabel(sl["labels"][0])
        ax.set_ylabel(sl["labels"][1])
        ax.set_aspect("equal")
        ax.set_title(sl["title"], fontsize=9)
    from matplotlib.patches import Patch

    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Patch(color=cmap(1), label="wrench-feasible"),
        Patch(color=cmap(0), label="not feasible"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return _save(fig, path)


def tension_figure(
    path: Path,
    t: np.ndarray,
    tensions: np.ndarray,
    fmin: np.ndarray,
    fmax: np.ndarray,
    title: str,
) -> Path:
    """Cable tensions against time with the limits (the paper's Fig 13).

    NaN samples (no feasible tension) leave gaps. The limit lines are the smallest fmin and
    the largest fmax of the cables.
    """
    fig = _figure(10, 4.3)
    ax = fig.add_subplot()
    for i in range(tensions.shape[1]):
        ax.plot(t, tensions[:, i], lw=1, label=f"f{i + 1}")
    ax.axhline(float(np.min(fmin)), color="r", ls=":", label="fmin")
    ax.axhline(float(np.max(fmax)), color="r", ls="--", label="fmax")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tension [N]")
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=10)
    _shared_legend(fig, ax, min(tensions.shape[1] + 2, 12))
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return _save(fig, path)


def steps_figure(
    path: Path,
    panels: Sequence[Mapping[str, Any]],
    title: str,
) -> Path:
    """Step responses, one panel per scenario (the paper's Figs 8-11).

    Parameters
    ----------
    panels : sequence of dict
        Each with ``scenario``, ``coordinate`` (index 0-5), ``t``, ``reference`` and
        ``runs``: a dict controller -> (t, values) of the stepped coordinate.
    """
    cols = min(3, len(panels))
    rows = int(np.ceil(len(panels) / cols))
    fig = _figure(4.6 * cols, 3.3 * rows)
    for k, panel in enumerate(panels):
        ax = fig.add_subplot(rows, cols, k + 1)
        j = panel["coordinate"]
        ax.plot(panel["t"], panel["reference"], "k--", lw=1.2, label="desired")
        for name, (t, values) in panel["runs"].items():
            ax.plot(t, values, label=name, **_style(name))
        ax.set_title(panel["scenario"], fontsize=9)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{COORDINATES[j]} [{UNITS[j]}]")
        ax.grid(alpha=0.3)
    _shared_legend(fig, fig.axes[0], 6)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.07 / rows, 1, 1))
    return _save(fig, path)


def track_figure(
    path: Path,
    t_ref: np.ndarray,
    q_ref: np.ndarray,
    runs: Mapping[str, tuple[np.ndarray, np.ndarray]],
    title: str,
) -> Path:
    """The x-y path: x(t) and y(t) desired and operated (the paper's Figs 6-7), and the path
    in the x-y plane.

    Parameters
    ----------
    t_ref, q_ref : numpy.ndarray
        Times and (N, 6) desired poses.
    runs : dict
        controller -> (t, q) with q of shape (K, 6).
    """
    fig = _figure(14, 4.2)
    for k, j in enumerate((0, 1)):
        ax = fig.add_subplot(1, 3, k + 1)
        ax.plot(t_ref, q_ref[:, j], "k--", lw=1.2, label="desired")
        for name, (t, q) in runs.items():
            ax.plot(t, q[:, j], label=name, **_style(name))
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{COORDINATES[j]} [m]")
        ax.set_title(f"{COORDINATES[j]}: desired and operated", fontsize=9)
        ax.grid(alpha=0.3)
    ax = fig.add_subplot(1, 3, 3)
    ax.plot(q_ref[:, 0], q_ref[:, 1], "k--", lw=1.2, label="desired")
    for name, (_t, q) in runs.items():
        ax.plot(q[:, 0], q[:, 1], label=name, **_style(name))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("path in the x-y plane", fontsize=9)
    ax.grid(alpha=0.3)
    _shared_legend(fig, ax, 6)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return _save(fig, path)
