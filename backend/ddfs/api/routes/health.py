from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from ddfs import __version__
from ddfs.api.schemas import Health
from ddfs.api.request_body import BoundedRoute
from ddfs.services.store import database_health

router = APIRouter(tags=["health"], route_class=BoundedRoute)


@router.get("/health", response_model=Health)
def health(request: Request):
    """Liveness and database reachability; 503 when the database does not answer."""
    db = database_health(request.app.state.engine)
    if not db["ok"]:  # any failure to reach the database is "unavailable", not a 500
        return JSONResponse({"status": "unavailable", "database": db["database"], "version": __version__, "detail": db["detail"]},
                            status_code=503, headers={"Retry-After": "5"})
    return Health(status="ok", database=db["database"], version=__version__, migration=db["migration"])
