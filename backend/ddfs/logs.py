"""The log format of every ddfs process: each command, and each HTTP worker ``ddfs serve`` starts."""

from __future__ import annotations

import logging


def configure_logging(level: str) -> None:
    logging.basicConfig(level=level.upper(), format="%(levelname)s %(name)s: %(message)s")
    # Alembic announces each of its autogenerate plugins at INFO on every start (seven lines
    # that say nothing about this database); its migration lines stay.
    logging.getLogger("alembic.runtime.plugins").setLevel(max(logging.WARNING, logging.getLogger().level))
