"""Ask/tell optimisers over genome spaces; they know nothing of robots."""

from .base import Optimizer, OptimizerSettings
from .ga import GA, GASettings
from .selection import linear_scaling, rank_values, ranks, roulette_weights, select

__all__ = ["GA", "GASettings", "Optimizer", "OptimizerSettings", "linear_scaling",
           "rank_values", "ranks", "roulette_weights", "select"]
