"""User-facing errors: one clear line for the CLI, never a traceback."""

from __future__ import annotations

from importlib.util import find_spec


class UserError(Exception):
    """Bad input from the user (config, CLI, files). The CLI prints it as one line and exits 2."""

    exit_code = 2


class MissingExtra(UserError, ModuleNotFoundError):
    """A part used without the optional extra that installs its package: one line for the
    CLI, and still the ModuleNotFoundError (``name``: the missing module) that code probing
    for optional modules expects (``pkgutil``, ``pytest.importorskip``)."""


def missing_extra(what: str, extra: str, module: str | None = None) -> MissingExtra:
    """The one line for ``what`` used without the optional ``extra`` installed, which
    installs ``module`` (default: the extra's name)."""
    # Quoted, so that zsh does not read the brackets as a glob.
    return MissingExtra(f"{what} needs the {extra} extra: pip install 'evobots[{extra}]'",
                        name=module or extra)


def installed(module: str) -> bool:
    """Whether ``module`` can be imported, found without importing it (importing PyBullet
    or Ray takes a while and prints)."""
    try:
        spec = find_spec(module)
    except (ImportError, ValueError):  # a parent package missing; a module set to None
        return False
    # A folder of that name in the working directory (Ray's /tmp/ray) is a namespace
    # package without an origin, not the package.
    return spec is not None and spec.origin is not None


def require_extra(module: str, extra: str, what: str) -> None:
    """Raise :func:`missing_extra` unless ``module`` (which ``extra`` installs) is there."""
    if not installed(module):
        raise missing_extra(what, extra, module)


class Terminated(KeyboardInterrupt):
    """SIGTERM (a job scheduler, ``kill``, a closing session), raised where the program is,
    so that it stops as Ctrl-C stops it: runs keep their last checkpoint, the run
    directory's lock is let go, worker processes are shut down, and a sweep's run stays
    resumable rather than failed."""
