"""What the table-driven tests of refusals share: a command run in this process, and the
sha256 of every file a refused command must leave as it was."""

from __future__ import annotations

import gc
import hashlib
from pathlib import Path

import pytest

from evobots.cli import main


def evobots(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """``evobots ARGS`` in this process: (exit status, stdout, stderr)."""
    capsys.readouterr()
    try:
        code = main([str(a) for a in args])
    except SystemExit as e:  # argparse's own errors
        code = e.code if isinstance(e.code, int) else 2
    gc.collect()  # a refused command's run lock closes, as at a process's exit
    out, err = capsys.readouterr()
    return code, out, err


def hashes(folder: Path) -> dict[str, str]:
    """sha256 of every file below ``folder`` (the lock file aside: taking it writes a pid)."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != ".lock"}


def quick_sweep_table(name: str, out: Path) -> tuple[list[str], list[list[str]]]:
    """Run the named sweep with ``--quick`` on one seed into ``out``; its table.md's heads
    and rows, each a list of stripped cells."""
    assert main(["sweep", name, "--quick", "--seeds", "1", "--out", str(out), "--quiet"]) == 0
    lines = [ln for ln in (out / "table.md").read_text().splitlines()
             if ln.startswith("| ") and "---" not in ln]
    cells = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in lines]
    return cells[0], cells[1:]
