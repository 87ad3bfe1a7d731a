"""The config's model: the core sections and, per assembly of parts, the pydantic model made
from the environment's, the optimizer's and the controller's settings."""

from __future__ import annotations

import re
from typing import Any, Literal, cast

from pydantic import Field, create_model, field_validator, model_validator

from ..errors import UserError
from ..registry import CONTROLLERS, ENVIRONMENTS, EVALUATORS, OPTIMIZERS, STORES
from ..settings import Section


class RunSection(Section):
    """``[run]``: how the run is executed (never changes the results)."""

    workers: int = Field(1, ge=1, le=1024)
    #: Render the champion's video (false: its still only; software GL renders a 10 s
    #: video in tens of seconds, too slow for every run of a quick sweep).
    video: bool = True
    #: A map's gallery: how many of its elites a finished QD run replays into elites/
    #: (stills; the first two filmed too, with ``video``); 0: none.
    gallery: int = Field(6, ge=0, le=1000)


class EvaluatorSection(Section):
    """``[evaluator]``: where genomes are scored (never changes the results)."""

    #: "auto": in this process for one worker, a process pool for more.
    kind: str = "auto"
    #: The Ray cluster of ``kind = "ray"`` (HOST:PORT of its head); unset: see
    #: evaluation/ray.py (EVOBOTS_RAY_ADDRESS, then Ray's own choice).
    address: str | None = None

    @field_validator("kind")
    @classmethod
    def _kind(cls, v: str) -> str:
        if v != "auto" and v not in EVALUATORS:
            raise ValueError(f"evaluator.kind = {v!r}: must be one of auto, "
                             f"{', '.join(EVALUATORS.names())}")
        return v


class StoreSection(Section):
    """``[store]``: where the run directory's records are kept."""

    kind: str = "dir"

    @field_validator("kind")
    @classmethod
    def _kind(cls, v: str) -> str:
        if v not in STORES:
            raise ValueError(f"store.kind = {v!r}: must be one of {', '.join(STORES.names())}")
        return v


class EnvironmentSection(Section):
    """``[environment]``: which environment scores the genomes, and the behaviour measures
    it returns with each fitness (names it declares; a quality-diversity optimizer maps
    them)."""

    kind: str
    #: Unset (the default): none, and config.toml says nothing of them.
    measures: list[str] | None = None

    @model_validator(mode="after")
    def _known_measures(self) -> EnvironmentSection:
        if not self.measures:
            return self
        declared = ENVIRONMENTS.get(self.kind).measures
        for name in self.measures:
            if name not in declared:
                have = ", ".join(declared) if declared else "none"
                raise ValueError(f"environment.measures: {self.kind} computes no measure "
                                 f"{name!r} (its measures: {have})")
        if len(set(self.measures)) != len(self.measures):
            raise ValueError("environment.measures: a measure is named twice")
        return self


class BaseConfig(Section):
    environment: EnvironmentSection
    optimizer: Any
    seed: int = Field(0, ge=0, le=2**63 - 1)
    description: str = ""
    evaluator: EvaluatorSection = Field(default_factory=EvaluatorSection)
    store: StoreSection = Field(default_factory=StoreSection)
    run: RunSection = Field(default_factory=RunSection)  # type: ignore[arg-type]

    def parts(self) -> dict[str, str]:
        """``{kind: name}`` of the parts this config assembles."""
        out = {"environment": self.environment.kind, "optimizer": self.optimizer.kind,
               "store": self.store.kind}
        if self.evaluator.kind != "auto":
            out["evaluator"] = self.evaluator.kind
        controller = getattr(self, "controller", None)
        if controller is not None:
            out["controller"] = controller.kind
        return out


#: The config's own top-level keys: no environment may name a section of its own so.
#: Top-level names an environment's section may not take (``quick``: a config's --quick table).
CORE_KEYS = frozenset(BaseConfig.model_fields) | {"controller", "quick"}


_MODELS: dict[tuple[Any, ...], type[BaseConfig]] = {}


def _tagged(settings: type[Section], name: str, label: str) -> type[Section]:
    """``settings`` with the ``kind`` key that names its part (``name``), made once."""
    key = (settings, name)
    if key not in _TAGGED:
        model_name = label + "_" + re.sub(r"\W", "_", name)
        _TAGGED[key] = cast(type[Section], create_model(
            model_name, __base__=settings, __module__=__name__,
            kind=(cast(Any, Literal)[name], name)))
    return _TAGGED[key]


_TAGGED: dict[tuple[type[Section], str], type[Section]] = {}


def config_model(environment: str, optimizer: str = "ga",
                 controller: str | None = None) -> type[BaseConfig]:
    """The config model of one assembly of parts: the base keys, the environment's own
    sections, the optimizer's section and, when given, the controller's.

    The environment's settings are a base class (not copied fields) so that their model
    validators, checks across its sections, run here too. Models are made per assembly at
    run time and never pickled: worker processes receive the config as plain data.
    """
    env, opt = ENVIRONMENTS.get(environment), OPTIMIZERS.get(optimizer)
    enc = CONTROLLERS.get(controller) if controller else None
    key = (env, opt, enc)
    if key not in _MODELS:
        clash = sorted(CORE_KEYS & set(env.Settings.model_fields))
        if clash:
            raise UserError(f"environment {environment}: its section {clash[0]!r} has the "
                            f"name of a core section ({', '.join(sorted(CORE_KEYS))})")
        fields: dict[str, Any] = {
            "environment": (_tagged(EnvironmentSection, environment, "Environment"), ...),
            "optimizer": (opt_model := _tagged(opt.Settings, optimizer, "Optimizer"),
                          Field(default_factory=opt_model)),
        }
        if enc is not None:
            fields["controller"] = (enc.Settings, Field(default_factory=enc.Settings))
        name = "Config_" + "_".join(re.sub(r"\W", "_", p or "") for p in
                                    (environment, optimizer, controller))
        _MODELS[key] = cast(type[BaseConfig], create_model(
            name, __base__=(env.Settings, BaseConfig), __module__=__name__, **fields))
    return _MODELS[key]
