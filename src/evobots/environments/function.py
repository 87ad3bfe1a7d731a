"""A plain Python function as the environment: ``fitness = f(genomes)`` for a whole batch.

This is what :func:`evobots.evolve` runs. The config names the function and its genome
space, so a run directory repeats and resumes from the command line like any other. A run
directory is data, and opening one must never run its author's code, so the function is
kept by reference:

- ``function.name = "package.module:qualname"`` is imported in every process, and
  ``function.source_sha256`` (the sha256 of its source, when it has one) refuses, in one
  line, a function edited since the run started;
- a function that cannot be imported by name (defined in a script's ``__main__``, a
  notebook, a lambda or a closure) runs in the process that called ``evolve`` and its
  workers (it travels to them in memory, never through a file), and only that process can
  resume the run (``evolve(..., resume=True)``);
- only on request (``evolve(..., store_function="value")``) is it also kept by value in
  ``function.pickle`` (cloudpickle, base64). Loading that runs code, so a run holding one is
  opened only with ``evobots resume --trust`` (``trust=True`` in Python).

The function receives a ``(n, genes)`` array (float64 for reals, uint8 for bits, int64 for
integers) and returns ``n`` fitness values, higher is better. With ``function.measures = D``
it returns ``(fitness, measures)``, the second ``(n, D)``: the behaviour a quality-diversity
optimizer maps, within ``function.measure_ranges`` ([0, 1] each unless given).
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import importlib
import inspect
import sys
import types
from collections.abc import Callable, Iterator
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from ..errors import UserError
from ..genomes import BitSpace, GenomeSpace, IntSpace, RealSpace
from ..problem import Environment, EvalResult
from ..settings import Section

Bound = float | list[float]


class FunctionSection(Section):
    """``[function]``: which function, and the genome space it scores."""

    #: "module:qualname": imported by reference (a label only, when ``pickle`` holds it).
    name: str
    #: The sha256 of the function's source when the run started (unset: none to check).
    source_sha256: str | None = None
    #: The function by value (cloudpickle, base64), only on request: loading it runs code.
    pickle: str = ""
    #: The file the function by value was defined in (cloudpickle drops it: tracebacks
    #: would say ``<dynamic-code>``).
    file: str = ""
    space: Literal["real", "bits", "ints"] = "real"
    genes: int = Field(10, ge=1, le=10_000_000)
    #: Real genes: bounds (one for all genes, or one per gene) and the mutation step as a
    #: fraction of each gene's range.
    low: Bound = -1.0
    high: Bound = 1.0
    sigma: float = Field(0.1, gt=0, le=1)
    #: Integer genes: symbols 0..values-1.
    values: int = Field(2, ge=1, le=2**31)
    #: Behaviour measures the function returns with the fitness (0: it returns fitness only).
    measures: int = Field(0, ge=0, le=1000)
    #: Each measure's [low, high] (unset: [0, 1] each).
    measure_ranges: list[tuple[float, float]] | None = None

    @model_validator(mode="after")
    def _bounds(self) -> FunctionSection:
        for key in ("low", "high"):
            v = getattr(self, key)
            if isinstance(v, list) and len(v) != self.genes:
                raise ValueError(f"function.{key}: has {len(v)} bounds for "
                                 f"function.genes = {self.genes}")
        if self.measure_ranges is not None and len(self.measure_ranges) != self.measures:
            raise ValueError(f"function.measure_ranges: {len(self.measure_ranges)} ranges for "
                             f"function.measures = {self.measures}")
        for i, (a, b) in enumerate(self.measure_ranges or []):
            if not (np.isfinite(a) and np.isfinite(b) and a < b):
                raise ValueError(f"function.measure_ranges[{i}] = [{a:g}, {b:g}]: must be "
                                 "finite [low, high] with low < high")
        lo, hi = self._vector(self.low), self._vector(self.high)
        bad = np.flatnonzero(~(np.isfinite(lo) & np.isfinite(hi) & (lo <= hi)))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"function.low = {lo[i]:g} and function.high = {hi[i]:g} "
                             f"(gene {i}): need finite bounds with low <= high")
        return self

    def _vector(self, v: Bound) -> np.ndarray:
        return np.broadcast_to(np.asarray(v, dtype=np.float64), (self.genes,))

    def genome_space(self) -> GenomeSpace:
        if self.space == "bits":
            return BitSpace(self.genes)
        if self.space == "ints":
            return IntSpace.uniform(self.values, self.genes)
        return RealSpace(tuple(self._vector(self.low).tolist()),
                         tuple(self._vector(self.high).tolist()), self.sigma)


class FunctionSettings(Section):
    function: FunctionSection


def space_keys(space: GenomeSpace) -> dict[str, Any]:
    """The ``[function]`` keys describing ``space`` (the inverse of ``genome_space``)."""
    if isinstance(space, BitSpace):
        return {"space": "bits", "genes": space.length}
    if isinstance(space, IntSpace):
        if space.variable or len(set(space.alphabet)) != 1:
            raise UserError("evolve(): integer spaces must have one alphabet and a fixed "
                            "length")
        return {"space": "ints", "genes": space.width, "values": space.alphabet[0]}
    if isinstance(space, RealSpace):
        low, high = list(space.low), list(space.high)
        one = len(set(low)) == 1 and len(set(high)) == 1
        return {"space": "real", "genes": len(low), "low": low[0] if one else low,
                "high": high[0] if one else high, "sigma": space.sigma}
    raise UserError(f"evolve(): a {type(space).__name__} cannot be written to a config; "
                    "use RealSpace, BitSpace or IntSpace")


StoreFunction = Literal["reference", "value"]
#: Packages besides the standard library whose functions a config may not name: they load
#: data as code (pickles and the like) or are evobots' and its engines' own.
FOREIGN_PACKAGES = frozenset({
    "builtins", "cloudpickle", "dill", "joblib", "loky", "numpy", "scipy", "pandas", "torch",
    "ray", "yaml", "jsonpickle", "evobots", "mujoco", "pybullet", "matplotlib", "pydantic",
})


def source_sha256(fn: Callable[..., Any]) -> str | None:
    """The sha256 of ``fn``'s source text, or None when Python has none (a builtin)."""
    try:
        text = inspect.getsource(fn)
    except (OSError, TypeError):
        return None
    return hashlib.sha256(text.encode()).hexdigest()


def reference(fn: Callable[..., Any]) -> str:
    """``module:qualname`` of ``fn``."""
    module = str(getattr(fn, "__module__", None) or "__main__")
    qualname = str(getattr(fn, "__qualname__", None) or getattr(fn, "__name__", "function"))
    return f"{module}:{qualname}"


def function_keys(fn: Callable[..., Any], store: StoreFunction = "reference") -> dict[str, str]:
    """``name`` and ``source_sha256`` of ``fn``, and with ``store="value"`` also
    ``pickle``, the function by value."""
    if store not in ("reference", "value"):
        raise UserError(f"store_function = {store!r}: must be 'reference' or 'value'")
    out = {"name": reference(fn)}
    digest = source_sha256(fn)
    if digest is not None:
        out["source_sha256"] = digest
    if store == "value":
        import cloudpickle

        try:
            out["pickle"] = base64.b64encode(cloudpickle.dumps(fn)).decode()
        except Exception as e:  # noqa: BLE001 - whatever the function holds that cannot go
            raise UserError(f"store_function = 'value': {out['name']} cannot be stored by "
                            f"value ({type(e).__name__}: {e})".splitlines()[0]) from None
        code = getattr(fn, "__code__", None)
        if isinstance(code, types.CodeType):
            out["file"] = code.co_filename
    return out


def _with_filename(code: types.CodeType, filename: str) -> types.CodeType:
    """``code`` and the code objects inside it (nested functions, lambdas) as compiled
    from ``filename``."""
    consts = tuple(_with_filename(c, filename) if isinstance(c, types.CodeType) else c
                   for c in code.co_consts)
    return code.replace(co_filename=filename, co_consts=consts)


def load_by_value(data: str, name: str, file: str = "") -> Callable[..., Any]:
    """A function stored by value (``function.pickle``), its code again naming ``file``, so
    that a traceback through it shows the user's file and lines. Loading runs code: only
    for a trusted run."""
    import cloudpickle

    try:
        fn: Callable[..., Any] = cloudpickle.loads(base64.b64decode(data))
    except Exception as e:  # noqa: BLE001 - any failure is the config's
        raise UserError(f"function.pickle: cannot load {name} "
                        f"({type(e).__name__}: {e})".splitlines()[0]) from None
    code = getattr(fn, "__code__", None)
    if file and isinstance(code, types.CodeType):
        fn.__code__ = _with_filename(code, file)
    return fn


def importable(name: str) -> bool:
    """Whether ``name`` looks importable by reference in another process."""
    module, _, qualname = name.partition(":")
    return module != "__main__" and "<" not in qualname


def code_by_value(config: Any) -> str | None:
    """The config key holding code by value (loading it would run it), or None. A function
    this process was handed live (:func:`live_function`) is never loaded from the config."""
    section: Any = getattr(config, "function", None)
    if section is None or not getattr(section, "pickle", ""):
        return None
    from ..registry import ENVIRONMENTS

    live = getattr(ENVIRONMENTS.get("function"), "live", None)
    if live is not None and reference(live) == section.name:
        return None
    return "function.pickle"


def _import(name: str) -> Any:
    module, _, qualname = name.partition(":")
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


@contextlib.contextmanager
def live_function(fn: Callable[..., Any]) -> Iterator[None]:
    """While inside, the ``function`` environment scores with ``fn`` itself when a config
    names it: in this process and in its workers, which receive the environment class by
    value (:func:`evobots.registry.parts_of`), ``fn`` with it. Nothing reaches a file."""
    from ..registry import ENVIRONMENTS

    before = ENVIRONMENTS.get("function")
    live = type("LiveFunctionEnvironment", (FunctionEnvironment,),
                {"live": staticmethod(fn), "__module__": __name__})
    ENVIRONMENTS.register("function", live)
    try:
        yield
    finally:
        ENVIRONMENTS.register("function", before)


class FunctionEnvironment(Environment):
    """Scores genomes with the configured function."""

    Settings = FunctionSettings
    #: The function itself, in a subclass made by :func:`live_function` (None here).
    live: ClassVar[Callable[..., Any] | None] = None

    def __init__(self, settings: Any, seed: int) -> None:
        super().__init__(settings, seed)
        self._fn: Callable[..., Any] | None = None

    def __getstate__(self) -> dict[str, Any]:
        return self.__dict__ | {"_fn": None}

    @property
    def fn(self) -> Callable[..., Any]:
        if self._fn is None:
            self._fn = self._load()
            if not callable(self._fn):
                raise UserError(f"function.name = {self.settings.function.name!r}: is not a "
                                "function")
        return self._fn

    def _load(self) -> Callable[..., Any]:
        f = self.settings.function
        live = self.live
        if live is not None and reference(live) == f.name:
            self._check_source(live)
            return live
        if f.pickle:
            # Only past the trust check (RunLoop refuses a config holding code by value
            # unless trusted; see code_by_value).
            return load_by_value(f.pickle, f.name, f.file)
        if not importable(f.name):
            raise UserError(
                f"function.name = {f.name!r}: defined in a script, a notebook or a closure, "
                "so only the evolve() call that made the run can go on with it "
                "(evolve(..., resume=True)); store_function='value' keeps it in the run")
        top = f.name.partition(":")[0].split(".")[0]
        if top in sys.stdlib_module_names or top in FOREIGN_PACKAGES:
            # A run someone sent could name pickle:_loads, say, and put a payload in the
            # population its checkpoint holds: a reference names the user's own code.
            raise UserError(f"function.name = {f.name!r}: a function of {top}, not one of "
                            "yours (some read their input as code); name a function in your "
                            "own module")
        try:
            fn = _import(f.name)
        except Exception as e:  # noqa: BLE001 - any failure is the config's
            raise UserError(f"function.name = {f.name!r}: cannot load the function "
                            f"({type(e).__name__}: {e})".splitlines()[0]) from None
        self._check_source(fn)
        return fn

    def _check_source(self, fn: Callable[..., Any]) -> None:
        f = self.settings.function
        if f.source_sha256 is None:
            return
        digest = source_sha256(fn)
        if digest is not None and digest != f.source_sha256:
            raise UserError(f"function.source_sha256: the source of {f.name} differs from "
                            "the one the run started with; undo the edit or start a new run")

    @property
    def space(self) -> GenomeSpace:
        return self.settings.function.genome_space()

    @property
    def measure_names(self) -> list[str]:
        return [f"m{i}" for i in range(self.settings.function.measures)]

    def measure_space(self) -> tuple[list[str], np.ndarray]:
        f = self.settings.function
        ranges = f.measure_ranges or [(0.0, 1.0)] * f.measures
        return self.measure_names, np.array(ranges, dtype=np.float64).reshape(-1, 2)

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        name = self.settings.function.name
        out = self.fn(genomes)
        dims = self.settings.function.measures
        measures = None
        if dims:
            if not (isinstance(out, tuple) and len(out) == 2):
                raise UserError(f"{name}: returned {type(out).__name__}; with "
                                f"function.measures = {dims} it returns (fitness, measures)")
            out, raw = out
            try:
                measures = np.asarray(raw, dtype=np.float64)
            except (TypeError, ValueError):
                raise UserError(f"{name}: its measures are not numbers") from None
            if measures.shape != (len(genomes), dims):
                raise UserError(f"{name}: returned measures of shape {measures.shape}; "
                                f"({len(genomes)}, {dims}) is needed")
        try:
            fit = np.asarray(out, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise UserError(f"{name}: returned {type(out).__name__}, not numbers") from None
        if fit.size != len(genomes):
            raise UserError(f"{name}: returned {fit.size} fitness values for a batch of "
                            f"{len(genomes)} genomes (one per row is needed)")
        return EvalResult(fit, measures=measures)

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        return {"function": self.settings.function.name}
