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
"""

from __future__ import annotations

import copy
import re
import tomllib
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any, Literal, cast

import tomli_w
from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel, Field, ValidationError, create_model, field_validator

from .errors import UserError
from .registry import CONTROLLERS, ENVIRONMENTS, EVALUATORS, OPTIMIZERS, STORES
from .settings import Section


class RunSection(Section):
    """``[run]``: how the run is executed (never changes the results)."""

    workers: int = Field(1, ge=1, le=1024)
    #: Render the champion's video (false: its still only; software GL renders a 10 s
    #: video in tens of seconds, too slow for every run of a quick sweep).
    video: bool = True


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
    """``[environment]``: which environment scores the genomes."""

    kind: str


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
CORE_KEYS = frozenset(BaseConfig.model_fields) | {"controller"}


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


def read_text(path: Path) -> str:
    """A config file's text; unreadable or non-UTF-8 files are one-line errors."""
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise UserError(f"{path}: not UTF-8 text") from None
    except OSError as e:
        raise UserError(f"{path}: cannot read: {e.strerror or e}") from None


_HEADER = "# evobots run config (fully resolved); preset: "
#: What a preset name from a header may look like (it names the default run directory).
_PRESET_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")


def run_config_header(preset: str) -> str:
    """The first line of a run directory's config.toml."""
    return f"{_HEADER}{preset}\n"


def preset_from_header(text: str) -> str | None:
    """The preset name kept by :func:`run_config_header`, or None (not a run's config)."""
    first = text.split("\n", 1)[0].rstrip("\r")
    if not first.startswith(_HEADER):
        return None
    name = first[len(_HEADER):].strip()
    return name if _PRESET_NAME.fullmatch(name) else None


def load_source(spec: str) -> tuple[dict[str, Any], str]:
    """The raw dict of a preset name or a config file path, and a name for error messages."""
    data, source, _ = _load_source(spec)
    return data, source


def _load_source(spec: str) -> tuple[dict[str, Any], str, str]:
    """(raw dict, name for error messages, preset name for the run)."""
    path = Path(spec)
    # A folder is never a config; a preset name that is also a folder here is the preset.
    if path.is_dir() and (spec.endswith(".toml") or spec not in preset_names()):
        hint = (f"; to repeat that run give {path / 'config.toml'}"
                if (path / "config.toml").is_file() else "")
        raise UserError(f"{spec}: is a folder, not a config file{hint}")
    if path.is_file() and not spec.endswith(".toml") and spec in preset_names():
        # Which one was meant? Reading the file would run it while config.toml named the
        # preset; reading the preset would ignore the user's file.
        raise UserError(f"{spec}: both a preset and a file here; give the file as ./{spec} "
                        "to use it, or run from another folder for the preset")
    if spec.endswith(".toml") or path.is_file():
        if not path.is_file():
            raise UserError(f"{spec}: no such config file")
        text = read_text(path)
        # A run's own config.toml repeats that run: keep its preset's name, not "config".
        name = preset_from_header(text) or path.stem
        return parse_toml(text, str(path)), str(path), name
    return parse_toml(preset_text(spec), f"preset {spec}"), f"preset {spec}", spec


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


#: A bound this large is a storage limit (int64), not a choice worth quoting to the user.
_HUGE = 2**53


def _allowed(model: type[BaseModel], loc: tuple[Any, ...], too_low: bool) -> str | None:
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
    if too_low and hi is not None and abs(hi) >= _HUGE:
        hi = None
    if not too_low and lo is not None and abs(lo) >= _HUGE:
        lo = None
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


def format_key(loc: Iterable[str | int]) -> str:
    """``("light", "positions", 0)`` -> ``light.positions[0]``."""
    out = ""
    for p in loc:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def describe_error(err: ValidationError, model: type[BaseModel]) -> tuple[str, str]:
    """(key, one-line message) for the first error of a validation failure.

    The key is where pydantic found the error: for a model validator (a check across keys)
    that is its section, and the message names the keys themselves.
    """
    e = err.errors()[0]
    # Drop pydantic's union/literal branch tags (``literal['a']``, ``float``) from the location.
    loc = tuple(
        p for p in e["loc"] if not (isinstance(p, str) and ("[" in p or p in _TYPE_TAGS))
    )
    key = format_key(loc)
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
        msg = _allowed(model, loc, too_low=typ.startswith("greater")) or e["msg"]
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
    overrides: Mapping[str, Any] | None = None,
    overrides_from: str = "overrides",
) -> tuple[BaseConfig, str]:
    """Resolve a preset or file plus overrides into a validated config; returns (config, name).

    ``sets`` are ``--set`` strings (``"optimizer.population=50"``, values read as TOML);
    ``overrides`` the same as a mapping (``{"optimizer.population": 50}``, values as they are),
    whose errors are blamed on ``overrides_from``.
    ``name`` is the preset name or the file's stem, used for the default run directory.
    """
    raw, source, name = _load_source(spec)
    return resolve(raw, source, sets, seed, workers, overrides, overrides_from), name


def resolve(raw: Mapping[str, Any], source: str, sets: list[str] | None = None,
            seed: int | None = None, workers: int | None = None,
            overrides: Mapping[str, Any] | None = None,
            overrides_from: str = "overrides") -> BaseConfig:
    """A raw config (either form) plus ``--set`` strings, ``overrides``, ``seed`` and
    ``workers``, validated; errors in what was set are blamed on the option that set it."""
    # In today's form first, so that ``optimizer.population`` lands in a file of the
    # earlier form too (``ga.population`` is translated again after the overrides).
    data, _ = upgrade(dict(raw), source)
    # Each key given on the command line, and the option that gave it (the last one wins).
    set_keys: dict[str, str] = {}
    for item in sets or []:
        path, value = parse_set(item)
        apply_set(data, path, value)
        set_keys[".".join(path)] = "--set"
    for key, value in (overrides or {}).items():
        if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
            raise UserError(f"{overrides_from}: bad key {key!r}")
        apply_set(data, key.split("."), value)
        set_keys[key] = overrides_from
    if seed is not None:
        data["seed"] = seed
        set_keys["seed"] = "--seed"
    if workers is not None:
        data.setdefault("run", {})["workers"] = workers
        set_keys["run.workers"] = "--workers"
    return validate(data, source, set_keys)


#: A dotted key named in a message (``optimizer.population``, ``light.positions[1]``).
_NAMED_KEY = re.compile(r"(?<![\w.])[a-z_][a-z0-9_]*(?:\.[a-z_][a-z0-9_]*)+(?:\[\d+\])*")


def _key_parts(key: str) -> tuple[str, ...]:
    """``light.positions[0]`` -> ``("light", "positions", "[0]")``: comparable prefixes."""
    return tuple(p for p in re.split(r"\.|(?=\[)", key) if p)


def blame(keys: Iterable[str], set_keys: Mapping[str, str]) -> str | None:
    """The option (``--set``...) that set one of ``keys``, a parent or a child of one."""
    wanted = [_key_parts(k) for k in keys if k]
    for key, option in reversed(list(set_keys.items())):
        mine = _key_parts(key)
        for k in wanted:
            n = min(len(k), len(mine))
            if k[:n] == mine[:n]:
                return option
    return None


#: Keys of the earlier form that live elsewhere now: old dotted key -> new.
_MOVED = {"run.evaluator": "evaluator.kind", "run.address": "evaluator.address",
          "run.store": "store.kind"}


def _rename(keys: dict[str, str], old: str, new: str) -> None:
    """Rename ``old`` (and the keys below it) to ``new`` in a ``{key: option}`` map."""
    for k in list(keys):
        if k == old or k.startswith(old + "."):
            keys[new + k[len(old):]] = keys.pop(k)


def upgrade(data: dict[str, Any], source: str, set_keys: Mapping[str, str] | None = None
            ) -> tuple[dict[str, Any], dict[str, str]]:
    """A raw config of the earlier form (or a mix: a file of today's form with ``--set
    ga.population=...``) in today's form, and ``set_keys`` with its keys renamed alike.

    ``environment = NAME`` becomes ``[environment] kind = NAME``; ``optimizer = NAME`` and
    the section named after the optimizer (``[ga]``) become ``[optimizer]``; ``run.evaluator``,
    ``run.address`` and ``run.store`` move to ``[evaluator]`` and ``[store]``; an
    environment's renamed sections and keys (its ``renamed``) move to their new names.
    Today's form comes back unchanged (the data is copied, never changed in place).
    """
    data = copy.deepcopy(data)
    keys = dict(set_keys or {})

    def fail(key: str, msg: str) -> UserError:
        return UserError(f"{blame([key], keys) or source}: {msg}")

    env = data.get("environment")
    if isinstance(env, str):
        data["environment"] = {"kind": env}
        _rename(keys, "environment", "environment.kind")
    opt = data.get("optimizer", {})
    if isinstance(opt, str):
        opt = {"kind": opt}
        _rename(keys, "optimizer", "optimizer.kind")
    if isinstance(opt, dict):
        kind = opt.get("kind")
        for name in OPTIMIZERS.names():
            legacy = data.get(name)
            if not isinstance(legacy, dict):
                continue
            if kind is not None and kind != name:
                mine = [k for k in keys if k.startswith(name + ".")]
                if "optimizer.kind" in keys and not mine:
                    # The file's keys for the optimizer the command line has swapped out.
                    del data[name]
                    continue
                bad = mine[0] if mine else f"{name}.{next(iter(legacy), '')}".rstrip(".")
                raise fail(bad, f"{bad}: the optimizer is {kind} (optimizer.kind); its keys "
                                f"go in [optimizer]")
            kind = opt["kind"] = name
            for k, v in data.pop(name).items():
                # Today's key wins over the earlier form's, unless that came from --set.
                if k not in opt or f"{name}.{k}" in keys:
                    opt[k] = v
            _rename(keys, name, "optimizer")
        if opt or "optimizer" in data:
            data["optimizer"] = opt
    for old, new in _MOVED.items():
        _move(data, old, new, keys)
        _rename(keys, old, new)
    env_name = data.get("environment", {}).get("kind") if isinstance(
        data.get("environment"), dict) else None
    if isinstance(env_name, str) and env_name in ENVIRONMENTS:
        for old, new in getattr(ENVIRONMENTS.get(env_name), "renamed", {}).items():
            _move(data, old, new, keys)
            _rename(keys, old, new)
    return data, keys


def _move(data: dict[str, Any], old: str, new: str, keys: Mapping[str, str]) -> None:
    """Move the value at dotted key ``old`` to ``new`` (merged into a section there: today's
    keys win over the earlier form's, unless those came from the command line, ``keys``)."""
    *path, last = old.split(".")
    node: Any = data
    for part in path:
        node = node.get(part) if isinstance(node, dict) else None
    if not isinstance(node, dict) or last not in node:
        return
    value = node.pop(last)
    *path, last = new.split(".")
    dest: Any = data
    for part in path:
        dest = dest.setdefault(part, {}) if isinstance(dest, dict) else None
    if not isinstance(dest, dict):
        return
    if isinstance(value, dict) and isinstance(dest.get(last), dict):
        for k, v in value.items():
            if k not in dest[last] or f"{old}.{k}" in keys:
                dest[last][k] = v
    elif last not in dest or old in keys:
        dest[last] = value


def _drop_swapped(data: dict[str, Any], keys: Mapping[str, str]) -> None:
    """After ``--set SECTION.kind=NEW``: drop the keys the file gave SECTION that the new
    kind does not have (the old kind's tuning); keys from the command line stay, so a wrong
    one is still an error."""
    for section, registry in (("optimizer", OPTIMIZERS), ("controller", CONTROLLERS)):
        part = data.get(section)
        if f"{section}.kind" not in keys or not isinstance(part, dict):
            continue
        kind = part.get("kind")
        if not isinstance(kind, str) or kind not in registry:
            continue
        allowed = set(registry.get(kind).Settings.model_fields) | {"kind"}
        for k in [k for k in part if k not in allowed and f"{section}.{k}" not in keys]:
            del part[k]


def _parts(data: dict[str, Any], source: str,
           set_keys: Mapping[str, str]) -> tuple[str, str, str | None]:
    """The (environment, optimizer, controller kind) a raw config (today's form) names,
    checked."""

    def fail(key: str, msg: str) -> UserError:
        return UserError(f"{blame([key], set_keys) or source}: {msg}")

    names = ", ".join(ENVIRONMENTS.names())
    section = data.get("environment")
    if section is None:
        hint = (" (`task` is now `environment`, and the controller its own [controller] "
                "section)") if "task" in data else ""
        raise fail("environment.kind", f"environment.kind: required key is missing (one of "
                                       f"{names}){hint}")
    if not isinstance(section, dict):
        raise fail("environment", f"environment = {_fmt_value(section)}: must be a section")
    env = section.get("kind")
    if env is None:
        raise fail("environment.kind",
                   f"environment.kind: required key is missing (one of {names})")
    if not isinstance(env, str) or env not in ENVIRONMENTS:
        raise fail("environment.kind", f"environment.kind = {_fmt_value(env)}: must be one "
                                       f"of {names}")
    opt_section = data.setdefault("optimizer", {})
    if not isinstance(opt_section, dict):
        raise fail("optimizer", f"optimizer = {_fmt_value(opt_section)}: must be a section")
    opt = opt_section.setdefault("kind", "ga")
    if not isinstance(opt, str) or opt not in OPTIMIZERS:
        raise fail("optimizer.kind", f"optimizer.kind = {_fmt_value(opt)}: must be one of "
                                     f"{', '.join(OPTIMIZERS.names())}")
    env_cls = ENVIRONMENTS.get(env)
    if not env_cls.controllers:
        if "controller" in data:
            raise fail("controller", f"controller: environment {env} drives no controller")
        return env, opt, None
    controller = data.get("controller", {})
    if not isinstance(controller, dict):
        raise fail("controller", f"controller = {_fmt_value(controller)}: must be a section")
    kind = controller.get("kind", env_cls.default_controller)
    allowed = CONTROLLERS.names() if "*" in env_cls.controllers else list(env_cls.controllers)
    if not isinstance(kind, str) or kind not in allowed or kind not in CONTROLLERS:
        raise fail("controller.kind", f"controller.kind = {_fmt_value(kind)}: environment "
                                      f"{env} drives {', '.join(allowed)}")
    return env, opt, kind


def validate(data: dict[str, Any], source: str,
             set_keys: Mapping[str, str] | None = None) -> BaseConfig:
    """Validate a raw config. ``set_keys`` maps keys given on the command line to the option
    that gave them (``--set``...): errors in them are blamed on it, the rest on ``source``.
    A config of the earlier form is translated first (:func:`upgrade`)."""
    data, keys = upgrade(data, source, set_keys)
    _drop_swapped(data, keys)
    set_keys = keys
    model = config_model(*_parts(data, source, set_keys))
    try:
        return model.model_validate(data)
    except ValidationError as err:
        key, msg = describe_error(err, model)
        # A check across keys reports its section and names the keys in its message.
        where = blame([key, *_NAMED_KEY.findall(msg)], set_keys or {}) or source
        raise UserError(f"{where}: {msg}") from None


#: The order of a written config's sections: the parts first, then the environment's own.
_ORDER = ("seed", "description", "environment", "optimizer", "controller", "evaluator",
          "store", "run")


def to_toml(config: BaseConfig) -> str:
    """The fully resolved config as TOML, in today's form (unset optional values are left
    out)."""
    data = config.model_dump(mode="json", exclude_none=True)
    ordered = {k: data.pop(k) for k in _ORDER if k in data}
    # A part's section starts with the kind that names it.
    parts = {k: ({"kind": v["kind"], **v} if isinstance(v, dict) and "kind" in v else v)
             for k, v in {**ordered, **data}.items()}
    return tomli_w.dumps(parts)


def load_run_config(path: Path) -> tuple[BaseConfig, str | None]:
    """A run directory's config, and the preset name its header keeps (None without one)."""
    if not path.is_file():
        raise UserError(f"{path}: no such file (is this a run directory?)")
    text = read_text(path)
    return validate(parse_toml(text, str(path)), str(path)), preset_from_header(text)
