"""Run directories: checkpoints, exact resume, history and results."""

from .experiment import Experiment
from .run_loop import RunLoop, RunResult, default_run_dir
from .store import HISTORY_COLUMNS, WALL_COLUMNS, RunStore

__all__ = ["HISTORY_COLUMNS", "WALL_COLUMNS", "Experiment", "RunResult", "RunStore", "RunLoop",
           "default_run_dir"]
