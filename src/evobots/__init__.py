"""evobots: evolutionary robotics with genetic algorithms and CGP, tested in physics simulation.

The Python API (see docs/api.md)::

    import evobots
    def sphere(x): return -(x ** 2).sum(axis=1)        # fitness of a whole batch
    run = evobots.evolve(sphere, evobots.RealSpace.box(-5, 5, 10), population=50,
                         generations=100, seed=1, out="runs/sphere", workers=2)
    print(run.best.fitness, run.best.genome)

Importing evobots has no side effects: it changes neither ``os.environ`` nor matplotlib's
backend, and loads neither MuJoCo nor matplotlib. The OpenGL backend for headless videos
is chosen just before MuJoCo is first imported (see :mod:`evobots._gl`).
"""

from __future__ import annotations

from .algorithms import Optimizer, OptimizerSettings
from .api import Best, Run, evolve, make, open_run, report, run, sweep
from .controllers.base import Controller, ControllerIO, Encoding
from .errors import UserError
from .evaluation.base import Evaluator, Serial
from .evaluation.pool import ProcessPool
from .evaluation.ray import RayEvaluator
from .genomes import BitSpace, ExpressedGenes, GenomeSpace, IntSpace, RealSpace
from .genomes.cgp import CGPSpace
from .problem import Champion, Environment, EvalResult
from .registry import (
    CONTROLLERS,
    ENGINES,
    ENVIRONMENTS,
    EVALUATORS,
    EXECUTORS,
    OPTIMIZERS,
    STORES,
    decorator,
)
from .runs.executors import LocalExecutor
from .runs.experiment import Experiment
from .runs.ray_executor import RayExecutor
from .settings import Section as Settings

__version__ = "0.1.0"

#: Class decorators registering a part of your own under a name, e.g.
#: ``@evobots.register_environment("my-env")``; the config then picks it by that name.
register_environment = decorator("environment")
register_controller = decorator("controller")
register_optimizer = decorator("optimizer")
register_evaluator = decorator("evaluator")
register_store = decorator("store")
register_engine = decorator("engine")
register_executor = decorator("executor")

__all__ = [
    "CONTROLLERS", "ENGINES", "ENVIRONMENTS", "EVALUATORS", "EXECUTORS", "OPTIMIZERS", "STORES",
    "Best", "BitSpace", "CGPSpace", "Champion", "Controller", "ControllerIO", "Encoding",
    "Environment", "EvalResult", "Evaluator", "Experiment", "ExpressedGenes", "GenomeSpace",
    "IntSpace", "LocalExecutor", "Optimizer", "OptimizerSettings", "ProcessPool",
    "RayEvaluator", "RayExecutor", "RealSpace", "Run", "Serial", "Settings", "UserError",
    "evolve", "make", "open_run", "register_controller", "register_engine",
    "register_environment", "register_evaluator", "register_executor", "register_optimizer",
    "register_store", "report", "run", "sweep",
]
