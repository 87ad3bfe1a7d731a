"""Argument types for the CLI: numbers with bounds, refused in one line by argparse."""

from __future__ import annotations

import argparse
from collections.abc import Callable


def whole(low: int, high: int | None = None) -> Callable[[str], int]:
    """A whole number >= ``low`` (and <= ``high`` when given)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if high is not None and not low <= v <= high:
            raise argparse.ArgumentTypeError(f"{v}: must be in [{low}, {high}]")
        if v < low:
            raise argparse.ArgumentTypeError(f"{v}: must be >= {low}")
        return v

    return parse


def above(low: float, high: float) -> Callable[[str], float]:
    """A number in (``low``, ``high``]."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not low < v <= high:
            raise argparse.ArgumentTypeError(f"{text}: must be in ({low:g}, {high:g}]")
        return v

    return parse


def seconds(high: float) -> Callable[[str], float]:
    """A duration in seconds, in (0, ``high``]."""
    return above(0.0, high)
