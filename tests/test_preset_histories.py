"""Every preset keeps its history: recorded before the core was made of parts.

Counts must match exactly and every number to 12 significant digits: the same machine
repeats a history bit for bit (tests/test_runs.py checks that), but MuJoCo's vectorised
kernels may round the last bit differently on another CPU, and a chaotic gait carries that
into the last digits of a fitness.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import pytest

from .preset_histories import SHORT, history_of

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "histories"


def test_every_preset_has_a_fixture():
    from evobots.config import preset_names

    assert set(SHORT) <= set(preset_names())
    missing = [p for p in preset_names() if p not in SHORT]
    assert not missing, f"record a history fixture for {missing}"


@pytest.mark.parametrize("preset", sorted(SHORT))
def test_preset_history_is_unchanged(preset, tmp_path):
    from evobots.config import build_config

    sim = getattr(build_config(preset, SHORT[preset])[0], "sim", None)
    if getattr(sim, "engine", None) == "pybullet":  # an extra
        pytest.importorskip("pybullet", reason="needs the pybullet extra")
    expected = (FIXTURES / f"{preset}.csv").read_text()
    got = history_of(preset, tmp_path / preset)
    if got == expected:
        return
    want = list(csv.DictReader(io.StringIO(expected)))
    rows = list(csv.DictReader(io.StringIO(got)))
    assert [list(r) for r in rows] == [list(r) for r in want] and len(rows) == len(want), got
    for r, w in zip(rows, want, strict=True):
        for key, value in w.items():
            if value == r[key]:
                continue
            assert "." in value or "e" in value, f"generation {w['generation']}: {key}"
            assert math.isclose(float(r[key]), float(value), rel_tol=1e-12, abs_tol=1e-12), \
                f"generation {w['generation']}: {key} = {r[key]}, recorded {value}"
