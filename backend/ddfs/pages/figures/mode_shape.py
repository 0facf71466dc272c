"""Plotly figures built on the server, as plain figure dictionaries (``{"data", "layout", "frames"}``).

Only figures whose data lives on the server are built here: the animated mode-shape view needs
the rig geometry and the corner kinematics of the science core (eq. 5, 8, 9). Plots of stored
channels are drawn in the browser from ``GET /api/v1/datasets/{id}/data`` so that zooming can
fetch decimated data for the visible range.

Colours come from :mod:`ddfs.pages.theme`, the same values the pages' CSS and JavaScript use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddfs.pages.theme import COLOURS, MODEL_MEANING
from ddfs.science.dynamics import corner_displacements, default_corners, modes, point_matrix
from ddfs.science.rig import RigParameters

# Largest drawn displacement as a share of the screw distance L: big enough to read the shape,
# small enough that small-rotation kinematics still looks like a rigid stage.
DISPLAY_AMPLITUDE = 0.12
FRAMES_PER_CYCLE = 24
# The screws are drawn this many slider-block spacings long, centred on the stage.
SCREW_LENGTH_IN_A = 2.0
CORNER_ORDER = ("c1", "c2", "c3", "c4")


@dataclass(frozen=True)
class ModeShapeGeometry:
    """Undeformed points of the stage view and their displacement per unit modal coordinate.

    Attributes
    ----------
    stage : numpy.ndarray
        Shape (5, 3): corners c1..c4 and c1 again (closed outline), m about the geometric centre.
    stage_shape : numpy.ndarray
        Shape (5, 3): corner displacements (u_x, u_y, u_z) for the mode, m per unit q.
    nuts : numpy.ndarray
        Shape (2, 3): the nuts of screws 1 and 2 at (-/+L/2, 0, 0).
    nut_shape : numpy.ndarray
        Shape (2, 3): nut displacements; along y only (the nut DOFs y1, y2 of the 5-DOF model,
        or the stage attachment point in the 2-DOF model, whose nuts are rigid to the stage).
    attach_shape : numpy.ndarray
        Shape (2, 3): displacement of the stage point each nut drives (the screw springs k_e
        connect nut and attachment; their stretch is what the mode strains).
    """

    stage: np.ndarray
    stage_shape: np.ndarray
    nuts: np.ndarray
    nut_shape: np.ndarray
    attach_shape: np.ndarray


def mode_shape_geometry(params: RigParameters, shape: dict[str, float], *, model: str = "paper",
                        X_g: float | None = None, Z_g: float | None = None) -> ModeShapeGeometry:
    """Geometry of one mode for drawing (rigid stage, eq. 8-9 at the corners).

    Parameters
    ----------
    params : RigParameters
    shape : dict of str to float
        The mode shape per DOF of ``model`` (as in ``Mode.shape``).
    model : {"paper", "two_dof"}
    X_g, Z_g : float, optional
        Centre-of-gravity offset and height (m) replacing the rig's.
    """
    corners = default_corners(params)
    dofs = list(shape)
    q = np.array([shape[d] for d in dofs], dtype=float)
    disp = corner_displacements(params, q, model=model, X_g=X_g, Z_g=Z_g)
    stage = np.array([corners[c] for c in CORNER_ORDER + CORNER_ORDER[:1]], dtype=float)
    stage_shape = np.array([disp[c] for c in CORNER_ORDER + CORNER_ORDER[:1]], dtype=float)
    half_L = params.L / 2.0
    nuts = np.array([[-half_L, 0.0, 0.0], [half_L, 0.0, 0.0]])
    attach = np.array([point_matrix(params, p, model=model, X_g=X_g, Z_g=Z_g) @ q for p in nuts])
    nut_shape = np.zeros((2, 3))
    for row, dof in enumerate(("y1", "y2")):
        nut_shape[row, 1] = shape[dof] if dof in shape else attach[row, 1]
    return ModeShapeGeometry(stage=stage, stage_shape=stage_shape, nuts=nuts, nut_shape=nut_shape, attach_shape=attach)


def _traces(g: ModeShapeGeometry, amplitude: float, scale: float, colour: str) -> list[dict]:
    s = amplitude * scale
    stage = g.stage + s * g.stage_shape
    nuts = g.nuts + s * g.nut_shape
    attach = g.nuts + s * g.attach_shape
    springs_x, springs_y, springs_z = [], [], []
    for n, a in zip(nuts, attach):
        springs_x += [n[0], a[0], None]
        springs_y += [n[1], a[1], None]
        springs_z += [n[2], a[2], None]
    return [
        {"type": "scatter3d", "mode": "lines+markers", "name": "stage (corners c1-c4)",
         "x": stage[:, 0].tolist(), "y": stage[:, 1].tolist(), "z": stage[:, 2].tolist(),
         "text": list(CORNER_ORDER + CORNER_ORDER[:1]), "hovertemplate": "%{text}<extra></extra>",
         "line": {"color": colour, "width": 6}, "marker": {"size": 4, "color": colour}},
        {"type": "scatter3d", "mode": "markers", "name": "nuts y1, y2",
         "x": nuts[:, 0].tolist(), "y": nuts[:, 1].tolist(), "z": nuts[:, 2].tolist(),
         "text": ["nut y1", "nut y2"], "hovertemplate": "%{text}<extra></extra>",
         "marker": {"size": 6, "color": COLOURS["stage"], "symbol": "diamond"}},
        {"type": "scatter3d", "mode": "lines", "name": "screw springs k_e",
         "x": springs_x, "y": springs_y, "z": springs_z, "hoverinfo": "skip",
         "line": {"color": COLOURS["neutral"], "width": 3, "dash": "dot"}},
    ]


def mode_shape_figure(params: RigParameters, *, mode_index: int, model: str = "paper",
                      X_g: float | None = None, Z_g: float | None = None,
                      frames: int = FRAMES_PER_CYCLE) -> dict:
    """Animated 3-D view of one mode of the stage, the two screws and their nuts.

    The modal coordinate runs through one cycle, ``q(t) = phi sin(2 pi k / frames)``; a slider
    steps through the frames and Play/Pause buttons animate them. Displacements are scaled so
    the largest one is :data:`DISPLAY_AMPLITUDE` times L (the title says so: the picture is a
    shape, not an amplitude).

    Parameters
    ----------
    params : RigParameters
    mode_index : int
        0-based index in order of frequency (as in the modes table).
    model : {"paper", "two_dof"}
    X_g, Z_g : float, optional
        Centre-of-gravity offset and height, m.
    frames : int
        Frames per cycle (>= 4).

    Returns
    -------
    dict
        Plotly figure with ``data``, ``layout`` and ``frames``; ``layout.meta`` holds the mode
        (index, name, frequency_hz).
    """
    if frames < 4:
        raise ValueError(f"frames must be >= 4, got {frames}")
    result = modes(params, model=model, X_g=X_g, Z_g=Z_g)
    if not 0 <= mode_index < len(result.modes):
        raise ValueError(f"mode_index must be in 0..{len(result.modes) - 1} for model {model!r}, got {mode_index}")
    mode = result.modes[mode_index]
    g = mode_shape_geometry(params, mode.shape, model=model, X_g=X_g, Z_g=Z_g)
    largest = float(max(np.abs(g.stage_shape).max(), np.abs(g.nut_shape).max(), np.abs(g.attach_shape).max()))
    scale = DISPLAY_AMPLITUDE * params.L / largest if largest > 0 else 0.0
    colour = COLOURS[MODEL_MEANING.get(model, "model")]
    phases = np.sin(2 * np.pi * np.arange(frames) / frames)
    names = [f"{k}" for k in range(frames)]
    figure_frames = [{"name": n, "data": _traces(g, float(a), scale, colour)} for n, a in zip(names, phases)]

    half_L, half_screw = params.L / 2.0, SCREW_LENGTH_IN_A * params.a / 2.0
    screws = {"type": "scatter3d", "mode": "lines", "name": "ball screws",
              "x": [-half_L, -half_L, None, half_L, half_L], "y": [-half_screw, half_screw, None, -half_screw, half_screw],
              "z": [0, 0, None, 0, 0], "hoverinfo": "skip", "line": {"color": COLOURS["neutral"], "width": 2}}
    undeformed = {"type": "scatter3d", "mode": "lines", "name": "undeformed stage",
                  "x": g.stage[:, 0].tolist(), "y": g.stage[:, 1].tolist(), "z": g.stage[:, 2].tolist(),
                  "hoverinfo": "skip", "line": {"color": COLOURS["neutral"], "width": 1, "dash": "dash"}}
    reach = max(half_L, half_screw) * (1 + DISPLAY_AMPLITUDE * 2)
    axis = {"range": [-reach, reach], "zeroline": False, "showspikes": False}
    animate = {"frame": {"duration": 60, "redraw": True}, "transition": {"duration": 0}, "mode": "immediate"}
    layout = {
        "title": {"text": f"Mode {mode.index + 1}: {mode.name}, {mode.frequency_hz:.1f} Hz ({model} model)<br>"
                          f"<sub>shape scaled: largest displacement {DISPLAY_AMPLITUDE:g} L</sub>", "font": {"size": 14}},
        "scene": {"xaxis": {**axis, "title": {"text": "x (m)"}}, "yaxis": {**axis, "title": {"text": "y (m)"}},
                  "zaxis": {**axis, "title": {"text": "z (m)"}}, "aspectmode": "cube",
                  "camera": {"eye": {"x": 1.3, "y": -1.5, "z": 0.9}}},
        "margin": {"l": 0, "r": 0, "t": 90, "b": 70},
        "showlegend": True, "legend": {"orientation": "h", "x": 0, "y": 1.0, "yanchor": "bottom", "font": {"size": 11}},
        "meta": {"index": mode.index, "name": mode.name, "frequency_hz": mode.frequency_hz, "model": model},
        "updatemenus": [{
            "type": "buttons", "direction": "left", "showactive": False, "x": 0.0, "y": 0.0, "xanchor": "left", "yanchor": "top",
            "pad": {"t": 30, "r": 10},
            "buttons": [
                {"label": "Play", "method": "animate", "args": [None, {**animate, "fromcurrent": True}]},
                {"label": "Pause", "method": "animate", "args": [[None], {**animate, "frame": {"duration": 0, "redraw": False}}]},
            ],
        }],
        "sliders": [{
            "active": 0, "x": 0.2, "len": 0.8, "y": 0.0, "yanchor": "top", "pad": {"t": 20},
            "currentvalue": {"prefix": "phase step ", "font": {"size": 11}},
            "steps": [{"label": n, "method": "animate", "args": [[n], {**animate, "frame": {"duration": 0, "redraw": True}}]}
                      for n in names],
        }],
    }
    return {"data": [screws, undeformed, *figure_frames[0]["data"]], "layout": layout,
            "frames": [{"name": f["name"], "data": f["data"], "traces": [2, 3, 4]} for f in figure_frames]}
