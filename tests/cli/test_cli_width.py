"""Command output fits 100 columns (tables wrap their meaning column or split), ``--wide``
keeps the unwrapped layout."""

from __future__ import annotations

from pathlib import Path

import pytest

from eavesguard.reports.cli.output import format_table

from conftest import run_cli

EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.toml"))
COMMANDS = [
    pytest.param(["analyse"], id="analyse"),
    pytest.param(["design"], id="design", marks=pytest.mark.slow),
    pytest.param(["simulate", "--paths", "200", "--steps", "200"], id="simulate",
                 marks=pytest.mark.slow),
    pytest.param(["threshold", "--paths", "500"], id="threshold", marks=pytest.mark.slow),
    pytest.param(["transient"], id="transient", marks=pytest.mark.slow),
]


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.name)
def test_every_line_fits_100_columns(capsys, monkeypatch, example, command):
    monkeypatch.setenv("COLUMNS", "100")  # as on a terminal: notes are wrapped too
    code, out, err = run_cli(capsys, *command, str(example))
    if code == 2:  # this example does not suit this command: a one-line refusal
        assert len(err.strip().splitlines()) == 1 and out == ""
        return
    assert code == 0, err
    assert out.strip()
    widest = max(out.splitlines(), key=len)
    assert len(widest) <= 100, widest


@pytest.mark.slow
def test_robust_design_table_is_wide_with_wide(capsys):
    """Today's layout stays available: ``--wide`` prints the meaning on one line."""
    example = next(p for p in EXAMPLES if p.name == "robust.toml")
    code, out, _ = run_cli(capsys, "design", "--wide", str(example))
    assert code == 0
    assert max(len(line) for line in out.splitlines()) > 100


ROWS = [("short", 1.5, "a meaning that is long enough to need wrapping when the table is "
                        "narrow, with many words"),
        ("a much longer quantity name", 0.25, "short")]


def test_a_wide_table_wraps_its_last_column_and_keeps_every_word():
    text = format_table(ROWS, header=("quantity", "value", "meaning"), width=60)
    lines = text.splitlines()
    assert max(map(len, lines)) <= 60
    assert len(lines) > 4  # the long meaning took continuation lines
    assert " ".join(text.split()).count("with many words") == 1
    start = lines[0].index("meaning")
    assert all(line[:start].strip() == "" for line in lines[3:4])  # continuation: indented


def test_a_table_of_many_columns_is_split_into_blocks_led_by_the_first_column():
    header = ["plant"] + [f"column{j}" for j in range(14)]
    rows = [[f"p{i}"] + [0.123456789 * j for j in range(14)] for i in range(3)]
    text = format_table(rows, header=header, width=100)
    blocks = text.split("\n\n")
    assert len(blocks) >= 2
    for b in blocks:
        lines = b.splitlines()
        assert max(map(len, lines)) <= 100
        assert lines[0].startswith("plant") and lines[2].startswith("p0")
    assert all(f"column{j}" in text for j in range(14))


def test_a_table_that_fits_is_unchanged():
    rows = [("a", 1.0, "x"), ("b", 2.0, "y")]
    want = "q  v  m\n-  -  -\na  1  x\nb  2  y"
    assert format_table(rows, header=("q", "v", "m"), width=100) == want
