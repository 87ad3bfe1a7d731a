"""Registries of named parts: optimizers, environments, controllers, evaluators, stores and
sweep executors.

An experiment is assembled from parts picked by name in its config (``optimizer = "ga"``,
``environment = "quadruped"``, ``[controller] kind = "sine"``). Each kind of part has one
:class:`Registry`, in the spirit of Gymnasium's registry of named environments:

- parts inside evobots are listed as ``"module:attribute"`` strings, imported only when
  used, so ``evobots presets`` never loads MuJoCo;
- other packages add parts through an ``importlib.metadata`` entry-point group,
  ``evobots.<kind>s`` (``evobots.environments``, ``evobots.controllers``...), whose entries
  name the part's class: ``mine = "my_package.module:MyEnvironment"``;
- code (a notebook, a script) registers with the decorator ``@ENVIRONMENTS.register("mine")``,
  also exposed as ``evobots.register_environment``.

Worker processes never receive classes made at run time: they receive the config as plain
data plus each part's class (pickled by reference when it lives in a module, by value when
it was defined in ``__main__``), and register those again (see :func:`parts_of`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from importlib import import_module, metadata
from typing import Any, Generic, TypeVar

from .errors import UserError

T = TypeVar("T")


class Registry(Generic[T]):
    """Names of one kind of part to the objects (classes) that implement them."""

    def __init__(self, kind: str, builtin: dict[str, str] | None = None) -> None:
        #: "environment", "controller"...: used in messages and in the entry-point group.
        self.kind = kind
        self.group = f"evobots.{kind}s"
        self._lazy: dict[str, str] = dict(builtin or {})
        self._loaded: dict[str, T] = {}
        self._scanned = False

    # ------------------------------------------------------------------ registering
    def register(self, name: str, obj: T | None = None) -> Any:
        """Register ``obj`` as ``name``; without ``obj``, a class decorator doing so."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"a {self.kind} name must be a non-empty string")

        def add(target: T) -> T:
            self._loaded[name] = target
            self._lazy.pop(name, None)
            if hasattr(target, "__dict__") and isinstance(target, type):
                # The name the part was registered under, for its config's `kind`.
                type.__setattr__(target, "registered_name", name)
            return target

        return add if obj is None else add(obj)

    def _entry_points(self) -> None:
        if self._scanned:
            return
        self._scanned = True
        try:
            eps = metadata.entry_points(group=self.group)
        except Exception:  # a broken installed distribution must not break evobots
            return
        for ep in eps:
            if ep.name not in self._loaded and ep.name not in self._lazy:
                self._lazy[ep.name] = ep.value

    # ------------------------------------------------------------------ looking up
    def names(self) -> list[str]:
        self._entry_points()
        return sorted({*self._lazy, *self._loaded})

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self.names()

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def get(self, name: str) -> T:
        """The part called ``name``; a one-line :class:`UserError` naming the choices."""
        if name in self._loaded:
            return self._loaded[name]
        self._entry_points()
        target = self._lazy.get(name)
        if target is None:
            raise UserError(f"{self.kind} {name!r}: must be one of {', '.join(self.names())}")
        module, _, attr = target.partition(":")
        try:
            obj: Any = import_module(module)
            for part in attr.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError) as e:
            raise UserError(f"{self.kind} {name!r}: cannot load {target} ({e})") from None
        self._loaded[name] = obj
        self._lazy.pop(name, None)
        if isinstance(obj, type):
            type.__setattr__(obj, "registered_name", name)
        return obj


# The registries, with the parts evobots ships. A new built-in part is one file plus one line
# here (or, outside the package, one entry point).
OPTIMIZERS: Registry[Any] = Registry("optimizer", {
    "ga": "evobots.algorithms.ga:GA",
    "es": "evobots.algorithms.es:ES",
    "cma-es": "evobots.algorithms.cmaes:CMAES",
    "map-elites": "evobots.algorithms.map_elites:MapElites",
    "cma-me": "evobots.algorithms.map_elites:CMAME",
})
ENVIRONMENTS: Registry[Any] = Registry("environment", {
    "x-squared": "evobots.environments.x_squared:XSquared",
    "onemax": "evobots.environments.onemax:OneMax",
    "function": "evobots.environments.function:FunctionEnvironment",
    "light-field": "evobots.environments.light_field:LightField",
    "quadruped": "evobots.environments.quadruped:Quadruped",
    "creature": "evobots.environments.creature:Creature",
    "symbolic": "evobots.environments.symbolic:Symbolic",
    "gymnasium": "evobots.environments.gymnasium_env:GymnasiumEnvironment",
})
CONTROLLERS: Registry[Any] = Registry("controller", {
    "sine": "evobots.controllers.sine:SineEncoding",
    "blocks": "evobots.controllers.block_program:BlocksEncoding",
    "cgp": "evobots.controllers.cgp:CGPEncoding",
    "linear": "evobots.controllers.policy:LinearEncoding",
    "mlp": "evobots.controllers.policy:MLPEncoding",
})
EVALUATORS: Registry[Any] = Registry("evaluator", {
    "serial": "evobots.evaluation.base:Serial",
    "pool": "evobots.evaluation.pool:ProcessPool",
    "ray": "evobots.evaluation.ray:RayEvaluator",
})
STORES: Registry[Any] = Registry("store", {
    "dir": "evobots.runs.store:RunStore",
})
#: Physics engines (``physics.engine``): :class:`evobots.sim.backend.Backend` classes, made
#: as ``cls(threads=...)``.
ENGINES: Registry[Any] = Registry("engine", {
    "mujoco": "evobots.sim.mujoco:MujocoBackend",
    "pybullet": "evobots.sim.pybullet:PybulletBackend",
})
#: Where a sweep's runs execute (``evobots sweep --executor``), made as
#: ``cls(address=..., workers=...)``; see ``runs/executors.py``.
EXECUTORS: Registry[Any] = Registry("executor", {
    "local": "evobots.runs.executors:LocalExecutor",
    "ray": "evobots.runs.ray_executor:RayExecutor",
})

REGISTRIES: dict[str, Registry[Any]] = {r.kind: r for r in
                                        (OPTIMIZERS, ENVIRONMENTS, CONTROLLERS, EVALUATORS,
                                         STORES, EXECUTORS, ENGINES)}


def parts_of(names: dict[str, str]) -> dict[str, dict[str, Any]]:
    """``{kind: {name: class}}`` of the parts named ``{kind: name}``: what a worker process
    needs to register before it can rebuild an experiment from its plain config."""
    return {kind: {name: REGISTRIES[kind].get(name)} for kind, name in names.items() if name}


def register_parts(parts: dict[str, dict[str, Any]]) -> None:
    """Register parts sent by :func:`parts_of` (in a worker process)."""
    for kind, named in parts.items():
        for name, obj in named.items():
            REGISTRIES[kind].register(name, obj)


def decorator(kind: str) -> Callable[[str], Any]:
    """``register_<kind>("name")``: a class decorator registering a part of that kind."""
    registry = REGISTRIES[kind]

    def register(name: str) -> Any:
        return registry.register(name)

    register.__doc__ = f"Register a {kind} class under ``name`` (a class decorator)."
    register.__name__ = f"register_{kind}"
    return register
