"""``transient --out DIR``: refused before the computation, never replaces a user's file,
complete or absent (issue 24; the folder of reports/render/folder.py, as report/study use)."""

import json

import pytest

from eavesguard.reports.render.folder import FILES_KEY, MARKER_KEY

from conftest import assert_one_line_error, run_cli

FAST = ("--h", "0.5")


@pytest.fixture
def computations(monkeypatch):
    """Calls of the transient computation (none may happen before a refusal)."""
    import eavesguard.design.transient.metrics as metrics

    calls, inner = [], metrics.transient_from_spec

    def counted(*args, **kwargs):
        calls.append(1)
        return inner(*args, **kwargs)

    monkeypatch.setattr(metrics, "transient_from_spec", counted)
    return calls


def test_out_that_is_a_file_is_refused_before_the_computation(tmp_path, capsys, computations):
    target = tmp_path / "file"
    target.write_text("mine")
    code, out, err = run_cli(capsys, "transient", *FAST, "--out", str(target))
    assert_one_line_error(code, err, "exists and is not a folder")
    assert "Errno" not in err
    assert len(computations) == 0  # refused first, not after the computation
    assert target.read_text() == "mine"


def test_a_users_transient_png_is_never_replaced(tmp_path, capsys, computations):
    folder = tmp_path / "d"
    folder.mkdir()
    (folder / "transient.png").write_bytes(b"the user's own figure")
    code, out, err = run_cli(capsys, "transient", *FAST, "--out", str(folder))
    assert_one_line_error(code, err, "is a folder with other contents")
    assert len(computations) == 0
    assert (folder / "transient.png").read_bytes() == b"the user's own figure"


@pytest.mark.slow
def test_out_is_written_whole_marked_and_replaced_by_a_later_run(tmp_path, capsys):
    folder = tmp_path / "d"
    code, out, err = run_cli(capsys, "transient", *FAST, "--out", str(folder))
    assert code == 0, err
    assert sorted(p.name for p in folder.iterdir()) == ["data.json", "transient.png"]
    data = json.loads((folder / "data.json").read_text())
    assert data[MARKER_KEY] is True and data[FILES_KEY] == ["transient.png", "data.json"]
    assert data["h"] == 0.5
    assert (folder / "transient.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["d"]  # no temporary sibling left
    code, out, err = run_cli(capsys, "transient", "--h", "0.4", "--out", str(folder))
    assert code == 0, err  # an earlier transient folder may be replaced
    assert json.loads((folder / "data.json").read_text())["h"] == 0.4
    (folder / "notes.txt").write_text("mine")
    code, out, err = run_cli(capsys, "transient", *FAST, "--out", str(folder))
    assert_one_line_error(code, err, "also holds files it did not write (notes.txt)")
    assert (folder / "notes.txt").read_text() == "mine"
