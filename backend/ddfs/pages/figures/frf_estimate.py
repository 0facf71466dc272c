"""``frf_estimate`` view: the FRFs are a new ``frf`` dataset (its page draws the Bode plot with
coherence); here the link to it, the estimate's summary, the coherence per channel and the hits."""

from __future__ import annotations

from ddfs.jobs.kinds.frf_estimate import FrfEstimateResult, HitOut
from ddfs.pages.figures import summary
from ddfs.pages.figures.spec import Column, Link, Table, ViewJob, Views, column


def build(job: ViewJob) -> Views:
    r: FrfEstimateResult = job.result
    links = [Link(href=f"/datasets/{d}", text=f"Estimated FRFs: dataset {d} (Bode plot and coherence)") for d in job.output_dataset_ids]
    tables = [summary.fields_table(r, id="estimate", title="Estimate")]
    tables.append(Table(id="coherence", title="Mean multiple coherence per response",
                        columns=[Column(key="channel", label="Response"), Column(key="coherence", label="Mean coherence", unit="", digits=4)],
                        rows=[{"channel": c, "coherence": v} for c, v in r.mean_coherence.items()]))
    if r.hits:
        tables.append(Table(id="hits", title=f"Hits ({r.n_accepted} of {len(r.hits)} accepted)",
                            columns=[column("record_index", "Record"), column("trigger_time_s", "Trigger time", model=HitOut, digits=6),
                                     column("peak_force_n", "Peak force", model=HitOut, digits=4), column("accepted", "Accepted"),
                                     column("reason", "Reason")],
                            rows=[h.model_dump() for h in r.hits]))
    return Views(tables=[t for t in tables if t], links=links)
