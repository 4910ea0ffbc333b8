from __future__ import annotations

from metamemory.eval.report import methods_table, sequences_table, sweep_table, write_report


def _rows():
    rows = []
    # meta-memory: basic always right, global right on seed 0 only; remembr: always 20 m off
    for seed in (0, 1):
        for seq in ("w0", "w1"):
            for i, cat in enumerate(("basic", "basic", "global", "global")):
                mm_err = 1.0 if cat == "basic" or seed == 0 else 30.0
                for method, err in (("meta-memory", mm_err), ("remembr", 20.0), ("no-mi", None)):
                    rows.append(
                        {
                            "method": method,
                            "seed": seed,
                            "dataset": "sim",
                            "sequence": seq,
                            "id": f"q{i}",
                            "category": cat,
                            "error": err,
                            "model_calls": 0,
                            "seconds": 0.1,
                        }
                    )
    return rows


def test_methods_table_means_and_stds_over_seeds():
    table = methods_table(_rows(), ["meta-memory", "remembr"])
    lines = table.splitlines()
    assert lines[0] == "| method | basic | global | average |"
    mm = next(line for line in lines if line.startswith("| meta-memory"))
    # basic 100 on both seeds; global 100 then 0 -> 50 ± 50; average per seed (100, 50) -> 75 ± 25
    assert mm == "| meta-memory | 100.0 ± 0.0 | 50.0 ± 50.0 | 75.0 ± 25.0 |"
    assert "| remembr | 0.0 ± 0.0 | 0.0 ± 0.0 | 0.0 ± 0.0 |" in lines


def test_unanswered_questions_count_as_failures():
    assert "| no-mi | 0.0 ± 0.0 |" in methods_table(_rows(), ["no-mi"])


def test_sequences_table_has_a_column_per_world():
    table = sequences_table(_rows(), ["meta-memory"])
    assert table.splitlines()[0] == "| method | w0 | w1 | average |"
    assert "| meta-memory | 75.0 ± 25.0 | 75.0 ± 25.0 | 75.0 ± 25.0 |" in table


def test_sweep_table_rows_per_drop_rate():
    rows = [{**r, "drop_rate": d} for d in (0.0, 0.4) for r in _rows() if r["method"] == "meta-memory"]
    table = sweep_table(rows, ["meta-memory"])
    assert "| 0 | 75.0 ± 25.0 |" in table and "| 0.4 | 75.0 ± 25.0 |" in table


def test_report_renders_every_table_and_the_plot(tmp_path):
    rows = _rows()
    sweep = [{**r, "drop_rate": 0.2} for r in rows]
    path = write_report(
        rows,
        tmp_path,
        methods=["meta-memory", "remembr", "no-mi"],
        command="metamemory eval ...",
        seconds=120.0,
        sweep_rows=sweep,
    )
    text = path.read_text()
    for heading in (
        "by category",
        "by world / sequence",
        "Ablations",
        "Errors and cost",
        "Success vs threshold",
        "drop-rate sweep",
    ):
        assert heading in text, heading
    assert "metamemory eval ..." in text and "2.0 min" in text
    assert (tmp_path / "success_curve.png").stat().st_size > 1000
    errors = text.split("## Errors and cost")[1]
    assert "| remembr | 0.0 ± 0.0 | 20.0 | 20.0 | 16/16 |" in errors
    assert "| no-mi | 0.0 ± 0.0 | - | - | 0/16 |" in errors


def test_report_needs_rows_for_a_method_to_list_it(tmp_path):
    text = write_report(_rows(), tmp_path, methods=["meta-memory", "embodied-rag"]).read_text()
    assert "embodied-rag" not in text.split("## Success rate")[1]
