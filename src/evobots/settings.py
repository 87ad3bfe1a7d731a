"""Base class for validated config sections (pydantic): unknown keys are errors."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Section(BaseModel):
    """A config section: typed, validated, and strict about unknown keys."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class NoSettings(Section):
    """An environment without settings of its own."""
