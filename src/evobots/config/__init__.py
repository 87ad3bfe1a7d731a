"""Run configuration: presets and TOML files, ``--set`` overrides, pydantic validation.

A config is one TOML document that assembles an experiment from parts, each picked the same
way: a section whose ``kind`` names a registered part (see :mod:`evobots.registry`), holding
that part's own keys.

- ``[environment] kind = "quadruped"``: where genomes are scored; its own sections
  (``[physics]``, ``[terrain]``, ``[light]``...) sit beside it;
- ``[optimizer] kind = "ga"`` (the default) with ``population``, ``generations``...;
- ``[controller] kind = "cgp"``, for an environment that drives a controller;
- ``[evaluator] kind = "auto"`` (serial for one worker, a pool for more, or ``ray`` with
  its ``address``) and ``[store] kind = "dir"``;
- ``[run]``: ``workers`` and ``video``; top-level ``seed`` and ``description``.

``--set optimizer.kind=cma-es`` swaps a part: the keys the file gave the old kind that the
new one does not have are dropped (keys given on the command line never are). The model is
assembled from the parts' settings for each combination (:func:`config_model`).

Configs and run directories of the earlier form (``environment = "quadruped"``,
``optimizer = "es"`` with its keys in ``[es]``, ``run.evaluator``, ``run.store``, an
environment's renamed sections) are translated on read (:func:`upgrade`), ``--set
ga.population=50`` included; a run's ``config.toml`` is always written in the form above.

Every error becomes one line naming where it came from, the key, the value and what is
allowed, e.g. ``--set: optimizer.crossover_rate = 1.7: must be in [0, 1]``. List items are
named with their position in brackets (``light.positions[0]``). An error is blamed on
``--set`` (``--seed``, ``--workers``) when the key it set is the error's key, a parent of it
or a child of it (a check across the keys of a section), else on the preset or file.

A run directory's ``config.toml`` starts with :func:`run_config_header`, which keeps the
name of the preset it was made from, so ``evobots run DIR/config.toml`` repeats the run
under the same preset name.

The parts: the model (:mod:`.model`), config text in and out (:mod:`.sources`), the
earlier form (:mod:`.earlier_form`), the one-line errors (:mod:`.messages`) and validation
(:mod:`.validation`); every public name is importable from here.
"""

from __future__ import annotations

from .earlier_form import upgrade
from .messages import blame, describe_error, format_key
from .model import (
    CORE_KEYS,
    BaseConfig,
    EnvironmentSection,
    EvaluatorSection,
    RunSection,
    StoreSection,
    config_model,
)
from .sources import (
    apply_set,
    load_source,
    parse_set,
    parse_toml,
    preset_from_header,
    preset_names,
    preset_text,
    read_text,
    run_config_header,
    to_toml,
)
from .validation import build_config, load_run_config, resolve, validate

__all__ = [
    "CORE_KEYS", "BaseConfig", "EnvironmentSection", "EvaluatorSection", "RunSection",
    "StoreSection", "apply_set", "blame", "build_config", "config_model", "describe_error",
    "format_key", "load_run_config", "load_source", "parse_set", "parse_toml",
    "preset_from_header", "preset_names", "preset_text", "read_text", "resolve",
    "run_config_header", "to_toml", "upgrade", "validate",
]
