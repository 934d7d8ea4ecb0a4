"""Carrying an unfinished validation run into the tree and back, and study results
written piece by piece (validation/common.py).

The long studies outlast a checkout: ``--carry`` packs a run's resumable state into
validation/carried/, and the study's next start unpacks it byte for byte into an empty
run folder, from which the run resumes as after any interruption. A study run one
resolution at a time keeps one result file, each resolution a part of it.
"""

import gzip
import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "validation"))
import common  # noqa: E402

sys.path.pop(0)


@pytest.fixture
def unfinished(tmp_path, monkeypatch):
    """A run folder as an interrupted run leaves it (no completed summary), carried into tmp_path."""
    monkeypatch.setattr(common, "CARRIED", tmp_path / "carried")
    out = tmp_path / "runs" / "study" / "Ra1e7_N96"
    out.mkdir(parents=True)
    files = {name: bytes(range(256)) * (k + 1) for k, name in enumerate(common.CARRIED_FILES)}
    files["diagnostics.csv"] = b"step,time\n0,0.0\n100,0.5\n"
    for name, data in files.items():
        (out / name).write_bytes(data)
    return common.CaseRun(out.name, tmp_path / "case.toml", {"fluid.rayleigh": 1e7}, out), files


def test_a_carried_run_comes_back_byte_for_byte(unfinished):
    run, files = unfinished
    folder = common.carry(run)
    assert folder == common.CARRIED / "study" / "Ra1e7_N96"
    assert gzip.decompress((folder / "diagnostics.csv.gz").read_bytes()) == files["diagnostics.csv"]
    for path in run.out.iterdir():
        path.unlink()
    assert common.restore(run)
    assert {p.name: p.read_bytes() for p in run.out.iterdir()} == files
    assert not common.restore(run)  # a folder that holds a run is never overwritten


def test_pack_carries_the_unfinished_runs_and_ends_the_study(unfinished, capsys):
    run, _ = unfinished
    with pytest.raises(SystemExit) as stopped:
        common.execute_all([run], workers=1, pack=True)
    assert stopped.value.code == 0
    assert (common.CARRIED / "study" / run.name / "checkpoint.npz").is_file()
    assert "carried in" in capsys.readouterr().out


def test_a_study_written_in_parts_keeps_one_file_and_replaces_only_its_part(tmp_path):
    path = tmp_path / "box_onset.json"
    common.write_results(path, {"study": "box_onset", "boxes": [1]}, part="N24")
    common.write_results(path, {"study": "box_onset", "boxes": [2]}, part="N12")
    common.write_results(path, {"study": "box_onset", "boxes": [3]}, part="N24")
    data = json.loads(path.read_text())
    assert data["study"] == "box_onset" and list(data["parts"]) == ["N12", "N24"]
    assert [data["parts"][p]["boxes"] for p in ("N12", "N24")] == [[2], [3]]
    assert all("git_commit" in part for part in data["parts"].values())
    assert list(tmp_path.iterdir()) == [path]
