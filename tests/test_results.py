"""Result tables over runs: `evobots table`, with the champion's labels as the Note column."""

from __future__ import annotations

import csv
import io
import json

from evobots.runs.results import RunRow, format_table


def _run(run_cli, out, seed):
    r = run_cli("run", "x-squared", "--seed", str(seed), "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr


def test_table_of_a_sweep_folder_lists_each_run_with_its_note(run_cli, tmp_path):
    sweep = tmp_path / "sweep"
    for seed in (1, 2, 3):
        _run(run_cli, sweep / f"s{seed}", seed)
    # A champion with labels, as a quadruped run writes them, and a run without best.json.
    best_file = sweep / "s2" / "best.json"
    best = json.loads(best_file.read_text())
    best["info"] = {"labels": ["fell", "back-contact"]}
    best_file.write_text(json.dumps(best))
    (sweep / "s3" / "best.json").unlink()

    r = run_cli("table", str(sweep), "--format", "csv")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(io.StringIO(r.stdout)))
    assert [row["run"] for row in rows] == ["s1", "s2", "s3"]
    assert [row["seed"] for row in rows] == ["1", "2", "3"]
    assert all(row["preset"] == "x-squared" for row in rows)
    assert [row["note"] for row in rows] == ["", "fell, back-contact", "unfinished"]
    assert float(rows[0]["fitness"]) == 65025
    for row, seed in zip(rows, (1, 2, 3), strict=True):
        history = (sweep / f"s{seed}" / "history.csv").read_text().splitlines()
        assert int(row["generations"]) == len(history) - 1

    # One run named directly gives one row; the text table has the thesis's headings.
    r = run_cli("table", str(sweep / "s1"))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].split() == ["Run", "Preset", "Seed", "Gens", "Evals", "Max", "Fitness",
                                "Note"]
    assert len(lines) == 3 and lines[2].startswith("s1 ")


def test_table_errors_are_one_line(run_cli, tmp_path):
    (tmp_path / "empty").mkdir()
    for target in (tmp_path / "missing", tmp_path / "empty"):
        r = run_cli("table", str(target))
        assert r.returncode == 2
        assert len(r.stderr.strip().splitlines()) == 1 and str(target) in r.stderr


def test_markdown_and_text_tables_are_aligned():
    rows = [RunRow("a", "quadruped-sine", 0, 30, 1142, 28.40093, ""),
            RunRow("long-run-name", "quadruped-sine", 12, 5, 72, 7.3819, "fell, sliding")]
    md = format_table(rows, "markdown").splitlines()
    assert md[0] == "| Run | Preset | Seed | Gens | Evals | Max Fitness | Note |"
    assert md[2] == "| a | quadruped-sine | 0 | 30 | 1142 | 28.4009 |  |"
    assert md[3].endswith("| 7.3819 | fell, sliding |")
    text = format_table(rows, "text").splitlines()
    # Every column starts at the same place on every line.
    col = text[0].index("Max Fitness")
    assert text[2][col:col + 11].strip() == "28.4009" and text[3][col:col + 11].strip() == "7.3819"
    assert text[3].endswith("fell, sliding")


def test_a_sweep_table_survives_bad_runs_at_any_depth(run_cli, tmp_path):
    sweep = tmp_path / "runs"
    _run(run_cli, sweep / "a" / "good", 1)
    _run(run_cli, sweep / "b" / "damaged", 2)
    (sweep / "b" / "damaged" / "best.json").write_text("{not json")
    # Killed before its first generation: a header-only history.
    _run(run_cli, sweep / "c", 3)
    history = sweep / "c" / "history.csv"
    history.write_text(history.read_text().splitlines()[0] + "\n")
    (sweep / "c" / "best.json").unlink()

    r = run_cli("table", str(sweep), "--format", "csv")
    assert r.returncode == 0, r.stderr
    rows = {row["run"]: row for row in csv.DictReader(io.StringIO(r.stdout))}
    assert set(rows) == {"a/good", "b/damaged", "c"}
    assert rows["a/good"]["note"] == "" and float(rows["a/good"]["fitness"]) == 65025
    assert rows["b/damaged"]["note"] == "unreadable best.json"
    assert rows["c"]["note"] == "no generation yet" and rows["c"]["generations"] == "0"

    # `show` on the damaged run: one line naming the file, exit 2.
    r = run_cli("show", str(sweep / "b" / "damaged"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "best.json: unreadable" in r.stderr


def test_an_unfinished_runs_best_skips_generations_of_only_nan(run_cli, tmp_path):
    from evobots.runs.results import summarise

    out = tmp_path / "r"
    assert run_cli("run", "x-squared", "--seed", "1", "--out", str(out), "--quiet").returncode == 0
    (out / "best.json").unlink()  # as if killed before its end
    lines = (out / "history.csv").read_text().splitlines()
    head, first, rest = lines[0], lines[1].split(","), lines[2:]
    cols = head.split(",")
    first[cols.index("best")] = "nan"  # a first generation of nothing but NaN
    (out / "history.csv").write_text("\n".join([head, ",".join(first), *rest]) + "\n")
    row = summarise(out)
    assert row.note == "unfinished"
    assert row.fitness == max(float(r.split(",")[cols.index("best")]) for r in rest)
