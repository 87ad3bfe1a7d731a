"""Config text in and out: presets and files read, a run's header, ``--set`` strings parsed
and applied, and a validated config written back as TOML."""

from __future__ import annotations

import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w

from ..errors import UserError
from .model import BaseConfig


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
    data, source, _ = read_spec(spec)
    return data, source


def read_spec(spec: str) -> tuple[dict[str, Any], str, str]:
    """(raw dict, name for error messages, preset name for the run) of a preset or file."""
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


# ---------------------------------------------------------------------------- writing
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
