"""A raw config, either form, plus its overrides validated into the model of its parts;
each error one line blamed on the option, preset or file it came from."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ..errors import UserError
from ..registry import CONTROLLERS, ENVIRONMENTS, OPTIMIZERS
from .earlier_form import upgrade
from .messages import NAMED_KEY, blame, describe_error, fmt_value
from .model import BaseConfig, config_model
from .sources import apply_set, parse_set, parse_toml, preset_from_header, read_spec, read_text


def build_config(
    spec: str,
    sets: list[str] | None = None,
    seed: int | None = None,
    workers: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    overrides_from: str = "overrides",
    quick: bool = False,
) -> tuple[BaseConfig, str]:
    """Resolve a preset or file plus overrides into a validated config; returns (config, name).

    ``sets`` are ``--set`` strings (``"optimizer.population=50"``, values read as TOML);
    ``overrides`` the same as a mapping (``{"optimizer.population": 50}``, values as they are),
    whose errors are blamed on ``overrides_from``.
    ``name`` is the preset name or the file's stem, used for the default run directory.
    ``quick``: apply the file's ``[quick]`` table (see :func:`resolve`).
    """
    raw, source, name = read_spec(spec)
    return resolve(raw, source, sets, seed, workers, overrides, overrides_from, quick), name


def resolve(raw: Mapping[str, Any], source: str, sets: list[str] | None = None,
            seed: int | None = None, workers: int | None = None,
            overrides: Mapping[str, Any] | None = None,
            overrides_from: str = "overrides", quick: bool = False) -> BaseConfig:
    """A raw config (either form) plus ``--set`` strings, ``overrides``, ``seed`` and
    ``workers``, validated; errors in what was set are blamed on the option that set it.

    A config's ``[quick]`` table (dotted keys and values, as a sweep file's) is what
    ``--quick`` applies before the command line's keys: small runs for tests and first
    tries. Without ``quick`` it is left out."""
    raw = dict(raw)
    table = raw.pop("quick", None)
    # In today's form first, so that ``optimizer.population`` lands in a file of the
    # earlier form too (``ga.population`` is translated again after the overrides).
    data, _ = upgrade(raw, source)
    # Each key given on the command line, and the option that gave it (the last one wins).
    set_keys: dict[str, str] = {}
    if table is not None and not isinstance(table, dict):
        raise UserError(f"{source}: quick = {fmt_value(table)}: must be a table of "
                        "KEY = VALUE (as a sweep's [quick])")
    if quick:
        if not table:
            raise UserError(f"{source}: has no [quick] table, which --quick applies (dotted "
                            "keys and their values, as a sweep file's)")
        for key, value in table.items():
            if not key or any(not p for p in key.split(".")):
                raise UserError(f"{source} [quick]: bad key {key!r}")
            apply_set(data, key.split("."), value)
            set_keys[key] = f"{source} [quick]"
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
        raise fail("environment", f"environment = {fmt_value(section)}: must be a section")
    env = section.get("kind")
    if env is None:
        raise fail("environment.kind",
                   f"environment.kind: required key is missing (one of {names})")
    if not isinstance(env, str) or env not in ENVIRONMENTS:
        raise fail("environment.kind", f"environment.kind = {fmt_value(env)}: must be one "
                                       f"of {names}")
    opt_section = data.setdefault("optimizer", {})
    if not isinstance(opt_section, dict):
        raise fail("optimizer", f"optimizer = {fmt_value(opt_section)}: must be a section")
    opt = opt_section.setdefault("kind", "ga")
    if not isinstance(opt, str) or opt not in OPTIMIZERS:
        raise fail("optimizer.kind", f"optimizer.kind = {fmt_value(opt)}: must be one of "
                                     f"{', '.join(OPTIMIZERS.names())}")
    env_cls = ENVIRONMENTS.get(env)
    if not env_cls.controllers:
        if "controller" in data:
            raise fail("controller", f"controller: environment {env} drives no controller")
        return env, opt, None
    if "controller" not in data and env_cls.default_controller is None:
        return env, opt, None  # a controller it may drive, but need not
    controller = data.get("controller", {})
    if not isinstance(controller, dict):
        raise fail("controller", f"controller = {fmt_value(controller)}: must be a section")
    kind = controller.get("kind", env_cls.default_controller)
    allowed = CONTROLLERS.names() if "*" in env_cls.controllers else list(env_cls.controllers)
    if not isinstance(kind, str) or kind not in allowed or kind not in CONTROLLERS:
        raise fail("controller.kind", f"controller.kind = {fmt_value(kind)}: environment "
                                      f"{env} drives {', '.join(allowed)}")
    return env, opt, kind


def validate(data: dict[str, Any], source: str,
             set_keys: Mapping[str, str] | None = None) -> BaseConfig:
    """Validate a raw config. ``set_keys`` maps keys given on the command line to the option
    that gave them (``--set``...): errors in them are blamed on it, the rest on ``source``.
    A config of the earlier form is translated first (:func:`upgrade`). Its ``[quick]``
    table is what ``--quick`` would apply (:func:`resolve`), not a part of this config."""
    data = {k: v for k, v in data.items() if k != "quick"}
    data, keys = upgrade(data, source, set_keys)
    _drop_swapped(data, keys)
    set_keys = keys
    model = config_model(*_parts(data, source, set_keys))
    try:
        return model.model_validate(data)
    except ValidationError as err:
        key, msg = describe_error(err, model)
        # A check across keys reports its section and names the keys in its message.
        where = blame([key, *NAMED_KEY.findall(msg)], set_keys or {}) or source
        raise UserError(f"{where}: {msg}") from None



def load_run_config(path: Path) -> tuple[BaseConfig, str | None]:
    """A run directory's config, and the preset name its header keeps (None without one)."""
    if not path.is_file():
        raise UserError(f"{path}: no such file (is this a run directory?)")
    text = read_text(path)
    return validate(parse_toml(text, str(path)), str(path)), preset_from_header(text)
