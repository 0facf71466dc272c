"""A Python client for DDFS Lab's REST API (httpx, typed by the server's OpenAPI schemas)::

    from ddfs.client import Client

    with Client("http://127.0.0.1:8000", token=None) as lab:
        ds = lab.upload("run.tdms", kind="sweep_sine", meta={"inputs": ["force_y1"], "Z_g": 0.15})
        job = lab.run("frf_estimate", dataset_ids=[ds.id], progress=lambda j: print(j.progress))
        frf = lab.channels(job.output_dataset_ids[0])          # {name: numpy array}, full resolution

It imports none of the server's layers: only httpx, pydantic, numpy, and pyarrow / pandas for
channels. See :class:`Client`.
"""

from ddfs.client import models
from ddfs.client.client import CALLS, ApiError, Client, JobFailed

__all__ = ["Client", "ApiError", "JobFailed", "CALLS", "models"]
