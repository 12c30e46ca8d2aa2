"""A study folder written by 0.1 (the flat package, commit 6ee2e31: tests/golden/study_0.1) loads,
resumes without rerunning a chunk, and holds the table the subpackage layout computes anew."""
import json
import os
import shutil

import pandas as pd

from conftest import TESTS
from fuzzy_acs_jax.study import load_results, run_study

GOLDEN = os.path.join(TESTS, "golden", "study_0.1")


def _copy(tmp_path):
    root = tmp_path / "legacy"
    shutil.copytree(GOLDEN, root)
    # 0.1 stored the map's absolute path (/tmp/legacy/a.txt when it was written): the folder sits
    # where it was made once its map path names the copy
    meta = json.loads((root / "folder" / "study.json").read_text())
    meta["spec"]["queries"][0]["map"] = str(root / "a.txt")
    (root / "folder" / "study.json").write_text(json.dumps(meta))
    return root


def test_a_01_folder_loads_and_resumes_without_rerunning(tmp_path):
    root = _copy(tmp_path)
    before = load_results(str(root / "folder"))
    assert len(before) == 4 and before["length"].notna().all()
    run = run_study(str(root / "spec.toml"), str(root / "folder"))
    assert run.finished and run.chunks_run == 0
    pd.testing.assert_frame_equal(load_results(str(root / "folder")), before)


def test_the_new_layout_computes_the_01_table(tmp_path):
    root = _copy(tmp_path)
    run_study(str(root / "spec.toml"), str(tmp_path / "new"))
    old, new = load_results(str(root / "folder")), load_results(str(tmp_path / "new"))
    assert set(old["map"]) == {"/tmp/legacy/a.txt"}  # where 0.1 found the map; the rest is the same bits
    pd.testing.assert_frame_equal(old.drop(columns=["waypoints", "map"]), new.drop(columns=["waypoints", "map"]))
    assert [list(map(list, w)) for w in old["waypoints"]] == [list(map(list, w)) for w in new["waypoints"]]
