"""``mass_identify`` view: the fit of eq. 21 drawn as it was made (drive force minus friction
against acceleration, with the fitted line m a + offset), the mass of every constant-acceleration
phase against the identified one, and one table of the masses rounded to their uncertainty."""

from __future__ import annotations

import math

from ddfs.jobs.kinds.mass_identify import AxisMassOut, MassIdentifyResult, MassPoints
from ddfs.pages.figures.numbers import cell, interval, significant, uncertain
from ddfs.pages.figures.spec import Column, Figure, Table, ViewJob, Views, axis, colour, figure

POINT_COLOUR = {"y1": "measured", "y2": "axis_y2"}


def spread(a: AxisMassOut) -> float | None:
    """The standard error to trust: the larger of the fit's and the spread between phases
    (``ddfs.science.identification.mass``: residuals of one phase are correlated)."""
    values = [s for s in (a.stderr, a.stderr_between_phases) if s is not None and math.isfinite(s)]
    return max(values) if values else None


def _masses_table(r: MassIdentifyResult) -> Table:
    rows = []
    for name, a in r.axes.items():
        u = spread(a)
        share = getattr(r.stage_share, f"m_{name}") if r.stage_share else None
        reflected = getattr(r.reflected_drive_mass, f"m_{name}") if r.reflected_drive_mass else None
        nut = getattr(r.implied_nut_mass, f"m_{name}") if r.implied_nut_mass else None
        rows.append({
            "axis": name, "mass": cell(a.mass, uncertain(a.mass, u)), "ci95": interval(*a.ci95, uncertainty=u),
            "stderr": cell(a.stderr, significant(a.stderr, 2)) if a.stderr is not None else None,
            "between": cell(a.stderr_between_phases, significant(a.stderr_between_phases, 2)) if a.stderr_between_phases is not None else None,
            "offset": cell(a.offset, significant(a.offset, 3)), "rmse": cell(a.rmse, significant(a.rmse, 3)),
            "n_samples": a.n_samples, "n_phases": a.n_phases,
            "stage_share": cell(share, significant(share, 4)) if share is not None else None,
            "reflected": cell(reflected, significant(reflected, 4)) if reflected is not None else None,
            "implied_nut_mass": cell(nut, uncertain(nut, u)) if nut is not None else None})
    where = "" if r.X_g is None else f" (stage share at X_g = {significant(1000 * r.X_g, 4)} mm, from the {r.X_g_source})"
    return Table(id="masses", title="Equivalent masses (eq. 21)" + where, rows=rows, columns=[
        Column(key="axis", label="Axis"), Column(key="mass", label="Mass ± std. error", unit="kg"),
        Column(key="ci95", label="95 % interval", unit="kg"), Column(key="stderr", label="Std. error of the fit", unit="kg"),
        Column(key="between", label="Std. error between phases", unit="kg"), Column(key="offset", label="Force offset", unit="N"),
        Column(key="rmse", label="RMS residual", unit="N"), Column(key="n_samples", label="Samples"), Column(key="n_phases", label="Phases"),
        Column(key="stage_share", label="Stage share", unit="kg"), Column(key="reflected", label="Reflected drive mass", unit="kg"),
        Column(key="implied_nut_mass", label="Implied nut mass", unit="kg")],
        note="The mass is given with the larger of the two standard errors (residuals within a phase are correlated). "
             "Implied nut mass = mass - reflected drive mass - stage share: the rig's m_y of eq. 14.")


def _fit_figure(r: MassIdentifyResult) -> Figure | None:
    traces = []
    for name, a in r.axes.items():
        if a.points is None or not a.points.acceleration:
            continue
        acc = a.points.acceleration
        traces.append({"type": "scatter", "mode": "markers", "name": f"samples fitted, {name}", "legendgroup": name,
                       "x": acc, "y": a.points.net_force,
                       "marker": {"size": 4, "opacity": 0.5, "color": colour(POINT_COLOUR[name])}})
        lo, hi = min(acc), max(acc)
        traces.append({"type": "scatter", "mode": "lines", "name": f"fitted m a + offset, {name}: m = {uncertain(a.mass, spread(a))} kg",
                       "legendgroup": name, "x": [lo, hi], "y": [a.mass * lo + a.offset, a.mass * hi + a.offset],
                       "line": {"color": colour(POINT_COLOUR[name]), "width": 2.5}})
    if not traces:
        return None
    return figure("fit", "Eq. 21 fitted: drive force minus friction against acceleration", traces, height=440,
                  x=axis("acceleration", model=MassPoints), y=axis("drive force minus friction", model=MassPoints, field="net_force"),
                  note="The samples of the constant-acceleration phases the fit used (reversals excluded); the slope of the line is the mass.")


def _phase_figure(r: MassIdentifyResult) -> Figure:
    traces = []
    for name, a in r.axes.items():
        phases = list(range(1, len(a.phase_masses) + 1))
        traces.append({"type": "scatter", "mode": "markers", "name": f"per phase, {name}", "x": phases, "y": a.phase_masses,
                       "marker": {"size": 8, "color": colour(POINT_COLOUR[name])}})
        if phases:
            traces.append({"type": "scatter", "mode": "lines", "name": f"identified, {name}", "x": [phases[0], phases[-1]],
                           "y": [a.mass, a.mass], "line": {"color": colour(POINT_COLOUR[name]), "dash": "dash"}})
    return figure("phases", "Mass of each constant-acceleration phase", traces, height=360,
                  x=axis("phase", "", dtick=1), y=axis("equivalent mass", model=AxisMassOut, field="mass"),
                  note="A spread between phases larger than the standard error says the friction model misses something.")


def build(job: ViewJob) -> Views:
    r: MassIdentifyResult = job.result
    figures = [f for f in (_fit_figure(r), _phase_figure(r)) if f is not None]
    return Views(figures=figures, tables=[_masses_table(r)], notes=list(r.warnings))
