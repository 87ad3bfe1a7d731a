"""evobots: evolutionary robotics with genetic algorithms and CGP, tested in physics simulation."""

__version__ = "0.1.0"
