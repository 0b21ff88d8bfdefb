"""Run storage: the SQLite run database and atomic file writes."""

from .rundb import DB_NAME, RunDatabase, design_hash

__all__ = ["DB_NAME", "RunDatabase", "design_hash"]
