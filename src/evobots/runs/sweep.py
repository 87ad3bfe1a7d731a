"""Sweeps: a grid of configs × seeds, run by an executor (one after the other here, or on a
Ray cluster), recorded in a results database and summarised as the thesis's tables (seed
002, chapter 4) and one overlaid fitness plot.

This module gathers the sweep's public names from where they live: the sweep file and its
runs in :mod:`.sweep_spec`, the sweep folder's records and checks in :mod:`.sweep_folder`,
the driver in :mod:`.sweep_driver` and the tables and plots in :mod:`.sweep_tables`.
"""

from __future__ import annotations

from .sweep_driver import Report, SweepDriver, SweepResult, execute_sweep, run_sweep
from .sweep_folder import (
    SWEEP_ID_FILE,
    SweepDatabase,
    check_out,
    check_runs,
    config_change,
    read_record,
    read_sweep_id,
    sweep_database,
    sweep_identity,
    sweep_record,
)
from .sweep_spec import (
    MAX_RUNS,
    METRICS,
    NAME_BYTES,
    PICTURE_SUFFIXES,
    PROGRESS_RUNS,
    SWEEP_FILES,
    Cell,
    Overrides,
    PlotSpec,
    Sweep,
    SweepFile,
    check_name_template,
    default_out,
    load_sweep,
    sweep_names,
)
from .sweep_tables import (
    UNFINISHED,
    Group,
    cell_groups,
    cells_csv,
    cells_markdown,
    plot_against,
    plot_sweep,
    table_csv,
    table_markdown,
    write_outputs,
)

__all__ = [
    "MAX_RUNS", "METRICS", "NAME_BYTES", "PICTURE_SUFFIXES", "PROGRESS_RUNS", "SWEEP_FILES",
    "SWEEP_ID_FILE", "UNFINISHED", "Cell", "Group", "Overrides", "PlotSpec", "Report",
    "Sweep", "SweepDatabase", "SweepDriver", "SweepFile", "SweepResult", "cell_groups",
    "cells_csv", "cells_markdown", "check_name_template", "check_out", "check_runs",
    "config_change", "default_out", "execute_sweep", "load_sweep", "plot_against",
    "plot_sweep", "read_record", "read_sweep_id", "run_sweep", "sweep_database",
    "sweep_identity", "sweep_names", "sweep_record", "table_csv", "table_markdown",
    "write_outputs",
]
