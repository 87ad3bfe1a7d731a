"""Ask/tell optimisers over genome spaces; they know nothing of robots."""

from .ga import GA, GASettings
from .selection import linear_scaling, ranks, roulette_weights, sanitise, select

__all__ = ["GA", "GASettings", "linear_scaling", "ranks", "roulette_weights", "sanitise",
           "select"]
