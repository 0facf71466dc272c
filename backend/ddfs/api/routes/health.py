from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from sqlalchemy import text

from ddfs import __version__
from ddfs.api.schemas import Health
from ddfs.storage.migrate import current_revision

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health)
def health(request: Request):
    """Liveness and database reachability; 503 when the database does not answer."""
    engine = request.app.state.engine
    try:
        with engine.connect() as conn:
            conn.execute(text("SELECT 1"))
        migration = current_revision(engine)
    except Exception as exc:  # any failure to reach the database is "unavailable", not a 500
        return JSONResponse(
            {"status": "unavailable", "database": engine.dialect.name, "version": __version__, "detail": str(exc).splitlines()[0]},
            status_code=503,
            headers={"Retry-After": "5"},
        )
    return Health(status="ok", database=engine.dialect.name, version=__version__, migration=migration)
