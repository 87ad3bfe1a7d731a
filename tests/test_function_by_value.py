"""A fitness function kept by value names its own file again once loaded (cloudpickle drops
the file name, so a traceback through it would say ``<dynamic-code>``)."""

from __future__ import annotations

import traceback
import types

import numpy as np
import pytest

from evobots.environments.function import function_keys, load_by_value

SCRIPT = '''\
def fitness(x):
    def inner(v):
        raise RuntimeError("the user's own bug")

    return inner(x)
'''


def _script_function(tmp_path):
    """``fitness`` of a user's script (a module nobody can import, as ``__main__`` is)."""
    path = tmp_path / "my_experiment.py"
    path.write_text(SCRIPT)
    module = types.ModuleType("my_experiment_not_importable")
    exec(compile(SCRIPT, str(path), "exec"), module.__dict__)
    return module.fitness, str(path)


def _frames(fn):
    with pytest.raises(RuntimeError) as err:
        fn(np.zeros(3))
    return [f for f in traceback.extract_tb(err.value.__traceback__)
            if f.name in ("fitness", "inner")]


def test_a_function_kept_by_value_keeps_its_file_in_tracebacks(tmp_path):
    fn, path = _script_function(tmp_path)
    keys = function_keys(fn, "value")
    assert keys["file"] == path
    frames = _frames(load_by_value(keys["pickle"], keys["name"], keys["file"]))
    assert [f.name for f in frames] == ["fitness", "inner"]
    assert all(f.filename == path for f in frames)
    assert [f.lineno for f in frames] == [5, 3]
    assert "the user's own bug" in (frames[-1].line or "")
    # Without the file, the frames keep what cloudpickle left them: not the user's file.
    bare = _frames(load_by_value(keys["pickle"], keys["name"]))
    assert [f.name for f in bare] == ["fitness", "inner"]
    assert all(f.filename != path for f in bare)
