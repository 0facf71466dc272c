"""``mass_identify`` view: the equivalent mass per axis (eq. 21) with its uncertainty, the mass
of every constant-acceleration phase against it, and the stage share when a rig is known."""

from __future__ import annotations

from ddfs.jobs.kinds.mass_identify import AxisMassOut, MassIdentifyResult
from ddfs.pages.figures.spec import Column, Table, ViewJob, Views, axis, colour, column, figure

POINT_COLOUR = {"y1": "measured", "y2": "axis_y2"}


def build(job: ViewJob) -> Views:
    r: MassIdentifyResult = job.result
    rows = [{"axis": name, "mass": a.mass, "stderr": a.stderr, "lo": a.ci95[0], "hi": a.ci95[1], "offset": a.offset, "rmse": a.rmse,
             "n_samples": a.n_samples, "n_phases": a.n_phases,
             "implied_nut_mass": getattr(r.implied_nut_mass, f"m_{name}") if r.implied_nut_mass else None,
             "stage_share": getattr(r.stage_share, f"m_{name}") if r.stage_share else None}
            for name, a in r.axes.items()]
    table = Table(id="masses", title="Equivalent masses (eq. 21)", rows=rows, columns=[
        Column(key="axis", label="Axis"), column("mass", "Mass", model=AxisMassOut, digits=5),
        column("stderr", "Std. error", model=AxisMassOut, digits=3), Column(key="lo", label="95 % low", unit="kg", digits=5),
        Column(key="hi", label="95 % high", unit="kg", digits=5), column("offset", "Force offset", model=AxisMassOut, digits=4),
        column("rmse", "RMS residual", model=AxisMassOut, digits=4), column("n_samples", "Samples"), column("n_phases", "Phases"),
        Column(key="stage_share", label="Stage share", unit="kg", digits=4),
        Column(key="implied_nut_mass", label="Implied nut mass", unit="kg", digits=4)])
    traces = []
    for name, a in r.axes.items():
        phases = list(range(1, len(a.phase_masses) + 1))
        traces.append({"type": "scatter", "mode": "markers", "name": f"per phase, {name}", "x": phases, "y": a.phase_masses,
                       "marker": {"size": 7, "color": colour(POINT_COLOUR[name])}})
        traces.append({"type": "scatter", "mode": "lines", "name": f"identified, {name}", "x": [phases[0], phases[-1]] if phases else [],
                       "y": [a.mass, a.mass] if phases else [], "line": {"color": colour(POINT_COLOUR[name]), "dash": "dash"}})
    fig = figure("phases", "Mass of each constant-acceleration phase", traces, height=380, x=axis("phase", ""),
                 y=axis("equivalent mass", model=AxisMassOut, field="mass"),
                 note="A spread between phases larger than the standard error says the friction model misses something.")
    return Views(figures=[fig], tables=[table], notes=list(r.warnings))
