"""The report's figures, as matplotlib Figures (Agg canvas, no pyplot, no backend switch).

Every function takes the numbers to draw (computed by the stages) and returns a
:class:`matplotlib.figure.Figure`; :func:`save` writes it as PNG. Closed-loop figures follow
the paper's Figs 6-11 (desired and operated motion) and Fig 13 (cable tensions), and add the
position and orientation error norms so that an error in a coordinate the scenario holds (a z
offset during a step in x) shows. Units: positions in m, position errors in mm, orientation
errors in mrad (never m and rad on one axis), tensions in N.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cdpr_sym.plotting import (
    COORDINATES,
    ORIENTATION_UNIT,
    POSITION_UNIT,
    cable_colours,
    error_norms,
    new_figure,
    plot_tensions,
)

DPI = 100
UNITS = ("m", "m", "m", "rad", "rad", "rad")
PLATFORM = "#7a3db8"
#: Line colour and style of each controller, the same in every figure (dashed styles keep
#: overlapping responses visible).
CONTROLLER_STYLES = {
    "rnac": {"color": "C0", "ls": "-", "lw": 1.8},
    "pd": {"color": "C1", "ls": "-", "lw": 1.1},
    "ctc": {"color": "C2", "ls": "-", "lw": 1.1},
    "rnac-frozen": {"color": "C3", "ls": (0, (4, 2)), "lw": 1.3},
    "pid": {"color": "C4", "ls": "-", "lw": 1.1},
    "pid-ff": {"color": "C5", "ls": (0, (6, 2)), "lw": 1.5},
    "ctc-exact": {"color": "0.35", "ls": ":", "lw": 1.5},
    "rnac-const": {"color": "C6", "ls": (0, (2, 1)), "lw": 1.3},
}
POSITION_NORM = f"|e_xyz| [{POSITION_UNIT[0]}]"
ORIENTATION_NORM = f"|e_angles| [{ORIENTATION_UNIT[0]}]"


def _style(controller: str) -> dict[str, Any]:
    return CONTROLLER_STYLES.get(controller, {"lw": 1.1})


def _shared_legend(fig: Any, ax: Any, ncol: int) -> None:
    """One legend for the whole figure, below the panels."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)


def _figure(width: float, height: float) -> Any:
    return new_figure(width, height, DPI)


def save(fig: Any, path: Path) -> Path:
    """Write ``fig`` as PNG (the report's resolution) and return ``path``."""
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


def floor_height(anchors: np.ndarray, points: np.ndarray) -> float:
    """The floor drawn under the robot: z = 0 of the base frame, or lower when an anchor or
    the platform is below it."""
    return float(min(0.0, anchors[:, 2].min(), points[:, 2].min()))


def robot_figure(
    anchors: np.ndarray,
    attachments_base: np.ndarray,
    attachments_platform: np.ndarray,
    rotation: np.ndarray,
    centre: np.ndarray,
    title: str,
) -> Any:
    """3D view of the frame (the bounding box of the anchors and the platform), the floor,
    the platform and the cables, with an inset of the platform enlarged.

    Parameters
    ----------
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

    Returns
    -------
    matplotlib.figure.Figure
        Two 3D axes: the robot, and the inset (title "platform, enlarged") with the platform
        at its own scale, its attachments numbered and each cable's first stretch. The floor
        is the artist with gid ``"floor"``.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = _figure(9.6, 6.4)
    ax = fig.add_axes((0.0, 0.03, 0.6, 0.9), projection="3d")
    colours = cable_colours(len(anchors))
    every = np.vstack([anchors, attachments_base])
    frame_lo, frame_hi = every.min(axis=0), every.max(axis=0)
    floor = floor_height(anchors, attachments_base)
    span = frame_hi - frame_lo
    pad = 0.08 * max(float(span[:2].max()), 1e-3)
    x0, x1 = frame_lo[0] - pad, frame_hi[0] + pad
    y0, y1 = frame_lo[1] - pad, frame_hi[1] + pad
    ax.add_collection3d(
        Poly3DCollection(
            [[(x0, y0, floor), (x1, y0, floor), (x1, y1, floor), (x0, y1, floor)]],
            facecolor="#c8b89a",
            edgecolor="#8a7a5c",
            alpha=0.35,
            gid="floor",
            label=f"floor, z = {floor:g} m",
        )
    )
    for p, q in _box_edges(frame_lo, frame_hi):
        ax.plot(*np.column_stack([p, q]), color="0.75", lw=0.8)
    ax.scatter(*anchors.T, color="k", s=18, depthshade=False, label="anchors a_i")
    for i, (a, b) in enumerate(zip(anchors, attachments_base, strict=True)):
        ax.plot(*np.column_stack([a, b]), color=colours[i], lw=1.2)
        ax.text(*a, f" {i + 1}", fontsize=8)
    lo, hi = attachments_platform.min(axis=0), attachments_platform.max(axis=0)
    faces = _box_faces(lo, hi, centre, rotation)
    ax.add_collection3d(
        Poly3DCollection(faces, facecolor=PLATFORM, edgecolor=PLATFORM, alpha=0.6, lw=1.0)
    )
    ax.scatter(*centre, color=PLATFORM, marker="s", s=70, depthshade=False, label="platform")
    ax.scatter(*centre, color="r", marker="+", s=60, label="c (home)")
    low = np.minimum(frame_lo, [x0, y0, floor])
    high = np.maximum(frame_hi, [x1, y1, frame_hi[2]])
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    box = high - low
    ax.set_box_aspect(np.maximum(box, 0.05 * box.max()))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    _platform_inset(fig, anchors, attachments_base, attachments_platform, rotation, centre)
    return fig


def _box_faces(
    lo: np.ndarray, hi: np.ndarray, centre: np.ndarray, rotation: np.ndarray
) -> list[np.ndarray]:
    """The six faces of the box [lo, hi] of the platform frame, placed at (centre, R)."""
    thick = np.maximum(hi - lo, 1e-3 * max(float(np.max(hi - lo)), 1e-3))
    mid = 0.5 * (lo + hi)
    lo, hi = mid - thick / 2, mid + thick / 2
    faces = []
    for axis in range(3):
        for side in (lo[axis], hi[axis]):
            u, v = [k for k in range(3) if k != axis]
            square = []
            for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
                p = np.empty(3)
                p[axis], p[u], p[v] = side, (lo[u], hi[u])[a], (lo[v], hi[v])[b]
                square.append(centre + rotation @ p)
            faces.append(np.array(square))
    return faces


def _platform_inset(
    fig: Any,
    anchors: np.ndarray,
    attachments_base: np.ndarray,
    attachments_platform: np.ndarray,
    rotation: np.ndarray,
    centre: np.ndarray,
) -> Any:
    """The platform at its own scale: its box, the attachments numbered and each cable's
    first stretch toward its anchor (as long as the platform is wide)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    inset = fig.add_axes((0.64, 0.28, 0.34, 0.5), projection="3d")
    lo, hi = attachments_platform.min(axis=0), attachments_platform.max(axis=0)
    size = max(float(np.max(hi - lo)), 1e-3)
    inset.add_collection3d(
        Poly3DCollection(
            _box_faces(lo, hi, centre, rotation),
            facecolor=PLATFORM,
            edgecolor=PLATFORM,
            alpha=0.35,
            lw=1.0,
        )
    )
    colours = cable_colours(len(anchors))
    for i, (a, b) in enumerate(zip(anchors, attachments_base, strict=True)):
        d = a - b
        d = d / max(float(np.linalg.norm(d)), 1e-12)
        inset.plot(*np.column_stack([b, b + 0.6 * size * d]), color=colours[i], lw=1.4)
        inset.text(*b, f"{i + 1}", fontsize=7)
    inset.scatter(*attachments_base.T, color=PLATFORM, s=12, depthshade=False)
    reach = 0.5 * size + 0.6 * size
    for setter, k in ((inset.set_xlim, 0), (inset.set_ylim, 1), (inset.set_zlim, 2)):
        setter(centre[k] - reach, centre[k] + reach)
    inset.set_box_aspect((1, 1, 1))
    inset.tick_params(labelsize=6)
    inset.set_title(f"platform, enlarged ({size:.3g} m wide)", fontsize=8)
    return inset


def workspace_figure(
    slices: Sequence[Mapping[str, Any]],
    title: str,
) -> Path:
    """Wrench-feasible slices side by side.

    Parameters
    ----------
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
    return fig


def tension_figure(
    t: np.ndarray,
    tensions: np.ndarray,
    fmin: np.ndarray,
    fmax: np.ndarray,
    title: str,
) -> Any:
    """Cable tensions against time (the paper's Fig 13): one colour and legend entry per
    cable, the axis scaled to the tensions, fmin and fmax marked as lines when near and as
    labelled arrows at the axis edge when far (:func:`cdpr_sym.plotting.plot_tensions`).

    NaN samples (no feasible tension) leave gaps.
    """
    fig = _figure(10, 4.3)
    ax = fig.add_subplot()
    plot_tensions(ax, t, tensions, fmin, fmax)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def _norm_axes(ax_pos: Any, ax_rot: Any, runs: Mapping[str, tuple]) -> None:
    """|e_xyz| and |e_angles| of each controller's run (t, q, q_ref)."""
    for name, (t, q, q_ref) in runs.items():
        pos, rot = error_norms(np.asarray(q_ref) - np.asarray(q))
        ax_pos.plot(t, pos, label=name, **_style(name))
        ax_rot.plot(t, rot, label=name, **_style(name))
    for ax, label in ((ax_pos, POSITION_NORM), (ax_rot, ORIENTATION_NORM)):
        ax.set_ylabel(label)
        ax.set_ylim(bottom=0.0)
        ax.grid(alpha=0.3)


def steps_figure(panels: Sequence[Mapping[str, Any]], title: str) -> Any:
    """Step responses (the paper's Figs 8-11): per scenario the stepped coordinate desired and
    operated, and below it the position and orientation error norms of every controller (all
    six coordinates count, so an offset in a held coordinate shows).

    Parameters
    ----------
    panels : sequence of dict
        Each with ``scenario``, ``coordinate`` (index 0-5), ``t``, ``reference`` (the stepped
        coordinate's desired values) and ``runs``: a dict controller -> (t, q, q_ref) with q
        and q_ref of shape (K, 6).

    Returns
    -------
    matplotlib.figure.Figure
        Three axes per scenario: response [m or rad], |e_xyz| [mm], |e_angles| [mrad].
    """
    cols = min(3, len(panels))
    rows = int(np.ceil(len(panels) / cols))
    fig = _figure(4.8 * cols, 6.6 * rows)
    grid = fig.add_gridspec(3 * rows, cols, height_ratios=[1.3, 1.0, 1.0] * rows)
    for k, panel in enumerate(panels):
        r, c = divmod(k, cols)
        ax = fig.add_subplot(grid[3 * r, c])
        ax_pos = fig.add_subplot(grid[3 * r + 1, c], sharex=ax)
        ax_rot = fig.add_subplot(grid[3 * r + 2, c], sharex=ax)
        j = panel["coordinate"]
        ax.plot(panel["t"], panel["reference"], "k--", lw=1.2, label="desired")
        for name, (t, q, _q_ref) in panel["runs"].items():
            ax.plot(t, np.asarray(q)[:, j], label=name, **_style(name))
        ax.set_title(panel["scenario"], fontsize=9)
        ax.set_ylabel(f"{COORDINATES[j]} [{UNITS[j]}]")
        ax.grid(alpha=0.3)
        _norm_axes(ax_pos, ax_rot, panel["runs"])
        ax_rot.set_xlabel("t [s]")
    _shared_legend(fig, fig.axes[0], 6)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.04 / rows, 1, 1))
    return fig


def track_figure(
    t_ref: np.ndarray,
    q_ref: np.ndarray,
    runs: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
    title: str,
) -> Any:
    """The x-y path (the paper's Figs 6-7): x(t) and y(t) desired and operated and the path
    in the x-y plane; below, the errors: |e_xyz|, |e_angles| and e_z (the height the path
    holds).

    Parameters
    ----------
    t_ref, q_ref : numpy.ndarray
        Times and (N, 6) desired poses.
    runs : dict
        controller -> (t, q, q_ref) with q and q_ref of shape (K, 6).

    Returns
    -------
    matplotlib.figure.Figure
        Six axes: x [m], y [m], the path, |e_xyz| [mm], |e_angles| [mrad], e_z [mm].
    """
    fig = _figure(14, 7.6)
    for k, j in enumerate((0, 1)):
        ax = fig.add_subplot(2, 3, k + 1)
        ax.plot(t_ref, q_ref[:, j], "k--", lw=1.2, label="desired")
        for name, (t, q, _qr) in runs.items():
            ax.plot(t, q[:, j], label=name, **_style(name))
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{COORDINATES[j]} [m]")
        ax.set_title(f"{COORDINATES[j]}: desired and operated", fontsize=9)
        ax.grid(alpha=0.3)
    ax = fig.add_subplot(2, 3, 3)
    ax.plot(q_ref[:, 0], q_ref[:, 1], "k--", lw=1.2, label="desired")
    for name, (_t, q, _qr) in runs.items():
        ax.plot(q[:, 0], q[:, 1], label=name, **_style(name))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("path in the x-y plane", fontsize=9)
    ax.grid(alpha=0.3)
    legend_axes = ax
    ax_pos, ax_rot, ax_z = (fig.add_subplot(2, 3, k) for k in (4, 5, 6))
    _norm_axes(ax_pos, ax_rot, runs)
    ax_pos.set_title("position error norm", fontsize=9)
    ax_rot.set_title("orientation error norm", fontsize=9)
    unit, scale = POSITION_UNIT
    for name, (t, q, qr) in runs.items():
        ax_z.plot(
            t, scale * (np.asarray(qr)[:, 2] - np.asarray(q)[:, 2]), label=name, **_style(name)
        )
    ax_z.axhline(0.0, color="0.5", lw=0.6)
    ax_z.set_ylabel(f"e_z [{unit}]")
    ax_z.set_title("height error (z is held)", fontsize=9)
    ax_z.grid(alpha=0.3)
    for a in (ax_pos, ax_rot, ax_z):
        a.set_xlabel("t [s]")
    _shared_legend(fig, legend_axes, 6)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig


def cdf_figure(
    runs: Mapping[str, Mapping[str, Mapping[str, np.ndarray]]],
    metrics: Sequence[tuple[str, str, float]],
    labels: Mapping[str, str],
    title: str,
) -> Any:
    """Empirical CDFs of Monte Carlo metrics: one row per scenario, one column per metric.

    Parameters
    ----------
    runs : mapping
        scenario -> controller -> metric -> values over the draws (NaN: the run did not end
        ok; left out, so a curve that stops below 1 shows the share of such runs).
    metrics : sequence of (name, axis label, scale)
        The metrics drawn, each scaled (e.g. 1e3 for mm).
    labels : mapping
        controller -> legend label.
    title : str
        Figure title.
    """
    rows, cols = len(runs), len(metrics)
    fig = _figure(5.2 * cols, 3.4 * rows + 0.8)
    axes = np.atleast_2d(fig.subplots(rows, cols, squeeze=False))
    for i, (scenario, by) in enumerate(runs.items()):
        for j, (name, label, scale) in enumerate(metrics):
            ax = axes[i, j]
            for c, values in by.items():
                v = np.asarray(values[name], dtype=float)
                n = v.size
                v = np.sort(scale * v[np.isfinite(v)])
                if v.size == 0 or n == 0:
                    continue
                y = np.arange(1, v.size + 1) / n
                ax.step(v, y, where="post", label=labels.get(c, c), **_style(c))
            ax.set_xscale("log")
            ax.set_ylim(0, 1.02)
            ax.set_xlabel(label)
            ax.set_ylabel(f"{scenario}: share of draws")
            ax.grid(alpha=0.3, which="both")
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    _shared_legend(fig, axes[0, 0], ncol=min(4, max(1, len(labels))))
    return fig
