"""A sweep's run statuses as the results database it recorded keeps them, read leniently:
what says a run failed where its run directory cannot."""

from __future__ import annotations

from pathlib import Path

from ..errors import UserError


def db_status(folder: Path) -> dict[str, tuple[str, str]]:
    """Run name -> (status, error's first line) of the sweep in ``folder``, from the
    results database the sweep recorded in its sweep-id.json (as ``evobots sweep --status``
    finds it: a PostgreSQL ``--db`` too), through the database layer.

    Read leniently: a folder without that record, a database that cannot be opened (a
    server out of reach, a password the record hides, a newer evobots's schema) or that
    holds no record of this sweep gives nothing, and the run directories alone say which
    runs finished.
    """
    from ..runs.db import ResultsDB
    from ..runs.sweep_folder import sweep_database

    try:
        where = sweep_database(Path(folder), flag="report")
        results = ResultsDB(where.url, origin=where.origin)
    except UserError:
        return {}
    try:
        sweep_id = results.sweep_id(where.ident)
        states = [] if sweep_id is None else results.states(sweep_id)
    except UserError:
        return {}
    finally:
        results.close()
    return {s.name: (s.status, s.error.splitlines()[0] if s.error else "") for s in states}
