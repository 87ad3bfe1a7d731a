"""Run configuration: presets and TOML files, ``--set`` overrides, pydantic validation.

A config is one TOML document: top-level ``task``, ``seed`` and ``description``, the shared
``[ga]`` and ``[run]`` sections, and the task's own sections (``[light]``, ``[onemax]``...).
Every error becomes one line naming where it came from, the key, the value and what is
allowed, e.g. ``--set: ga.crossover_rate = 1.7: must be in [0, 1]``.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w
from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel, Field, ValidationError, create_model

from .algorithms.ga import GASettings
from .errors import UserError
from .settings import Section
from .tasks.registry import get_task_class, task_names


class RunSection(Section):
    """``[run]``: how the run is executed (never changes the results)."""

    workers: int = Field(1, ge=1, le=1024)


class BaseConfig(Section):
    task: str
    seed: int = Field(0, ge=0, le=2**63 - 1)
    description: str = ""
    ga: GASettings = Field(default_factory=GASettings)  # type: ignore[arg-type]
    run: RunSection = Field(default_factory=RunSection)  # type: ignore[arg-type]


_MODELS: dict[str, type[BaseConfig]] = {}
_PREFIX = "Config__"


def _model_name(task: str) -> str:
    return _PREFIX + task.replace("-", "_")


def config_model(task: str) -> type[BaseConfig]:
    """The full config model of a task: the base sections plus the task's own."""
    if task not in _MODELS:
        settings = get_task_class(task).Settings
        fields: dict[str, Any] = {
            name: (f.annotation, f) for name, f in settings.model_fields.items()
        }
        model = create_model(
            _model_name(task), __base__=BaseConfig, __module__=__name__, **fields
        )
        _MODELS[task] = model
        globals()[_model_name(task)] = model
    return _MODELS[task]


def __getattr__(name: str) -> Any:
    """Let pickle find config models (made per task at run time) in a fresh process."""
    if name.startswith(_PREFIX):
        for task in task_names():
            if _model_name(task) == name:
                return config_model(task)
    raise AttributeError(name)


# ---------------------------------------------------------------------------- presets
def preset_names() -> list[str]:
    files = resources.files("evobots") / "presets"
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def preset_text(name: str) -> str:
    f = resources.files("evobots") / "presets" / f"{name}.toml"
    if not f.is_file():
        raise UserError(
            f"unknown preset {name!r}: choose one of {', '.join(preset_names())} "
            "or give a .toml file"
        )
    return f.read_text()


def parse_toml(text: str, source: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise UserError(f"{source}: invalid TOML: {e}") from None


def load_source(spec: str) -> tuple[dict[str, Any], str]:
    """The raw dict of a preset name or a config file path, and a name for error messages."""
    path = Path(spec)
    if spec.endswith(".toml") or path.is_file():
        if not path.is_file():
            raise UserError(f"{spec}: no such config file")
        return parse_toml(path.read_text(), str(path)), str(path)
    return parse_toml(preset_text(spec), f"preset {spec}"), f"preset {spec}"


# ---------------------------------------------------------------------------- overrides
def parse_set(item: str) -> tuple[list[str], Any]:
    """``key.path=value``: the value is read as TOML (numbers, bools, lists), else a string."""
    if "=" not in item:
        raise UserError(f"--set {item}: expected key=value")
    key, raw = item.split("=", 1)
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise UserError(f"--set {item}: bad key {key!r}")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key.split("."), value


def apply_set(data: dict[str, Any], path: list[str], value: Any) -> None:
    node = data
    for part in path[:-1]:
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise UserError(f"--set {'.'.join(path)}: {part!r} is not a section")
        node = nxt
    node[path[-1]] = value


# ---------------------------------------------------------------------------- validation
def _field_info(model: type[BaseModel], loc: tuple[Any, ...]) -> Any:
    cur: Any = model
    info = None
    for part in loc:
        if not (isinstance(cur, type) and issubclass(cur, BaseModel)):
            return None
        info = cur.model_fields.get(str(part))
        if info is None:
            return None
        cur = info.annotation
    return info


def _allowed(model: type[BaseModel], loc: tuple[Any, ...]) -> str | None:
    info = _field_info(model, loc)
    if info is None:
        return None
    lo: Any = None
    hi: Any = None
    lo_open = hi_open = False
    for m in info.metadata:
        if isinstance(m, Ge):
            lo = m.ge
        elif isinstance(m, Gt):
            lo, lo_open = m.gt, True
        elif isinstance(m, Le):
            hi = m.le
        elif isinstance(m, Lt):
            hi, hi_open = m.lt, True
    if lo is not None and hi is not None:
        left, right = "(" if lo_open else "[", ")" if hi_open else "]"
        return f"must be in {left}{_num(lo)}, {_num(hi)}{right}"
    if lo is not None:
        return f"must be {'>' if lo_open else '>='} {_num(lo)}"
    if hi is not None:
        return f"must be {'<' if hi_open else '<='} {_num(hi)}"
    return None


def _num(x: Any) -> str:
    return str(int(x)) if isinstance(x, float) and x.is_integer() else str(x)


def _section_keys(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    cur: Any = model
    for part in loc:
        info = cur.model_fields.get(str(part)) if hasattr(cur, "model_fields") else None
        if info is None:
            return []
        cur = info.annotation
    return sorted(cur.model_fields) if hasattr(cur, "model_fields") else []


def _fmt_value(v: Any) -> str:
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, dict):
        return "{...}"
    return str(v).lower() if isinstance(v, bool) else str(v)


_TYPE_TAGS = {"int", "float", "str", "bool", "none", "list", "dict"}


def describe_error(err: ValidationError, model: type[BaseModel]) -> tuple[str, str]:
    """(key, one-line message) for the first error of a validation failure."""
    e = err.errors()[0]
    # Drop pydantic's union/literal branch tags (``literal['a']``, ``float``) from the location.
    loc = tuple(
        p for p in e["loc"] if not (isinstance(p, str) and ("[" in p or p in _TYPE_TAGS))
    )
    key = ".".join(str(p) for p in loc)
    typ = e["type"]
    if typ == "extra_forbidden":
        allowed = _section_keys(model, loc[:-1])
        hint = f" (allowed: {', '.join(allowed)})" if allowed else ""
        given = e.get("input")
        named = key if isinstance(given, dict) else f"{key} = {_fmt_value(given)}"
        return key, f"{named}: unknown key{hint}"
    if typ == "missing":
        return key, f"{key}: required key is missing"
    value = _fmt_value(e.get("input"))
    if typ in {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}:
        msg = _allowed(model, loc) or e["msg"]
    elif typ == "literal_error":
        msg = "must be one of " + e["ctx"]["expected"].replace("'", "").replace(" or ", ", ")
    elif typ == "value_error":
        # Our own validators already phrase the whole line.
        return key, str(e["ctx"]["error"])
    else:
        msg = e["msg"][0].lower() + e["msg"][1:]
    return key, (f"{key} = {value}: {msg}" if key else msg)


def build_config(
    spec: str,
    sets: list[str] | None = None,
    seed: int | None = None,
    workers: int | None = None,
) -> tuple[BaseConfig, str]:
    """Resolve a preset or file plus overrides into a validated config; returns (config, name).

    ``name`` is the preset name or the file's stem, used for the default run directory.
    """
    data, source = load_source(spec)
    name = Path(spec).stem if source != f"preset {spec}" else spec
    set_keys: set[str] = set()
    for item in sets or []:
        path, value = parse_set(item)
        apply_set(data, path, value)
        set_keys.add(".".join(path))
    if seed is not None:
        data["seed"] = seed
        set_keys.add("seed")
    if workers is not None:
        data.setdefault("run", {})["workers"] = workers
        set_keys.add("run.workers")
    return validate(data, source, set_keys), name


def validate(data: dict[str, Any], source: str, set_keys: set[str] | None = None) -> BaseConfig:
    task = data.get("task")
    if task is None:
        names = ", ".join(task_names())
        raise UserError(f"{source}: task: required key is missing (one of {names})")
    if not isinstance(task, str) or task not in task_names():
        raise UserError(f"{source}: task = {task!r}: must be one of {', '.join(task_names())}")
    model = config_model(task)
    try:
        return model.model_validate(data)
    except ValidationError as err:
        key, msg = describe_error(err, model)
        # A check across keys reports the section; blame --set when it set a key inside it.
        touched = set_keys and any(k == key or k.startswith(f"{key}.") for k in set_keys)
        where = "--set" if touched else source
        raise UserError(f"{where}: {msg}") from None


def to_toml(config: BaseConfig) -> str:
    """The fully resolved config as TOML (unset optional values are left out)."""
    return tomli_w.dumps(config.model_dump(mode="json", exclude_none=True))


def load_run_config(path: Path) -> BaseConfig:
    if not path.is_file():
        raise UserError(f"{path}: no such file (is this a run directory?)")
    return validate(parse_toml(path.read_text(), str(path)), str(path))
