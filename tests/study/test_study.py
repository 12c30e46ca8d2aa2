"""Studies: declaration checks, rows == single runs, one compile per bucket, resume, refusal,
streams, the memory estimate, 2 devices == 1, 2 processes == 1, the CLI."""
import json
import os
import socket
import subprocess
import sys

import jax
import numpy as np
import pandas as pd
import pytest

from conftest import TEST_XLA_OPT, needs_shared, shared
from fuzzy_acs_jax import cli, colony, maps
from fuzzy_acs_jax import study as study_lib
from fuzzy_acs_jax.pipeline import check_segments
from fuzzy_acs_jax.study import SpecError, StudySpec, load_spec, resolve
from fuzzy_acs_jax.study import run as study_run

MAP_A = np.zeros((40, 46), int)  # wider than MAP_B: its graph is in another bucket
MAP_A[8:30, 12:16] = 1
MAP_A[14:40, 24:28] = 1
MAP_B = np.zeros((30, 36), int)
MAP_B[5:25, 16:19] = 1

SPEC = """\
name = "tiny"
preset = "acs1997"
seeds = 3
optimal = true

[config]
n_iters = 4
n_ants = 4

[grid]
q0 = [0.5, 0.9]

[[query]]
map = "a.txt"
start = [3, 35]
goal = [37, 3]
spacing = 3
radius = 10
robot_radius = 1

[[query]]
map = "b.txt"
start = [2, 15]
goal = [33, 15]
spacing = 3
radius = 9

[[query]]
map = "b.txt"
start = [2, 2]
goal = [33, 27]
spacing = 3
radius = 9
"""


def _write_spec(folder, text=SPEC):
    os.makedirs(folder, exist_ok=True)
    np.savetxt(os.path.join(folder, "a.txt"), MAP_A, fmt="%d")
    np.savetxt(os.path.join(folder, "b.txt"), MAP_B, fmt="%d")
    path = os.path.join(folder, "spec.toml")
    with open(path, "w") as fh:
        fh.write(text)
    return path


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    """The tiny study run once, in chunks of at most 5 colonies: (spec path, resolved study, folder,
    run, table)."""
    root = tmp_path_factory.mktemp("study")
    path = _write_spec(str(root))
    study = resolve(load_spec(path))
    out = str(root / "ref")
    run = study_lib.run_study(study, out, chunk=5)
    return path, study, out, run, study_lib.load_results(out)


def _frames_equal(a, b):
    pd.testing.assert_frame_equal(a.drop(columns=["waypoints"]), b.drop(columns=["waypoints"]))
    def as_lists(col):
        return [[list(map(float, p)) for p in w] for w in col]
    assert as_lists(a["waypoints"]) == as_lists(b["waypoints"])


def test_rows_are_single_runs_and_valid(ref):
    _, study, out, run, df = ref
    assert run.finished and len(df) == study.n_trials == 18
    assert df["trial"].tolist() == list(range(18))
    meta = json.load(open(os.path.join(out, "study.json")))
    layout = meta["layout"]["buckets"]
    for key in ("spec", "versions", "devices", "platform", "git_commit", "host", "started", "finished", "compiles"):
        assert key in meta
    # two maps of different shapes: two buckets, one compile each
    assert len(layout) == 2 and meta["compiles"] == run.compiles == 2
    assert sorted(q for b in layout for q in b["queries"]) == [0, 1, 2]
    ok = df[df["success"]]
    assert len(ok) > 0 and (ok["length"] >= ok["optimal_length"] * (1 - 1e-6)).all()
    assert (ok["gap_percent"] >= -1e-4).all()
    for tid in (4, 17):  # seed k of a study == the single run with seed k (the row's values and cap)
        row = df.iloc[tid]
        q = study.queries[int(row["query"])]
        config = q.config.replace(max_steps=int(row["max_steps"]))
        single = colony.run_colony(q.problem, q.params.replace(q0=float(row["q0"])), config, seed=int(row["seed"]))
        assert bool(single.success) == bool(row["success"])
        if row["success"]:
            assert float(single.best_length) == row["length"]
            wp = np.asarray(single.best_xy[: int(single.n_moves) + 1], np.float64)
            np.testing.assert_array_equal(np.stack(row["waypoints"]), wp)
            assert tuple(wp[0]) == q.problem.start_xy and tuple(wp[-1]) == q.problem.goal_xy
            check_segments(wp, q.problem.inflated, q.problem.robot_radius)  # collision-free
            assert np.all(np.hypot(*np.diff(wp, axis=0).T) <= q.problem.radius + 1e-9)


def test_memory_estimate_bounds_xla(ref):
    _, study, _, _, _ = ref
    for b in study_lib.plan_layout(study, chunk=5):
        exe = [v for k, v in study_run._EXECUTABLES.items() if k[0] == b.config and k[1] == b.shape][0]
        temp = exe.memory_analysis().temp_size_in_bytes / 5
        assert temp <= study_lib.colony_bytes(b.shape, b.config, study.queries[b.queries[0]].problem.graph.rays.shape[1])


def test_chunks_follow_the_memory_budget(ref):
    _, study, _, _, _ = ref
    big = study_lib.plan_layout(study, memory_gb=8)
    assert [b.chunk for b in big] == [len(b.trials) for b in big]  # everything fits: one chunk per bucket
    tiny = study_lib.plan_layout(study, memory_gb=1e-6)
    assert all(b.chunk == 1 for b in tiny)
    b = big[0]
    per = study_lib.colony_bytes(b.shape, b.config, study.queries[b.queries[0]].problem.graph.rays.shape[1])
    mid = study_lib.plan_layout(study, memory_gb=4.5 * per / 2 ** 30)
    assert 1 <= mid[0].chunk <= 4
    with pytest.raises(ValueError, match="memory_gb"):
        study_lib.plan_layout(study, memory_gb=0)


def test_resume_equals_uninterrupted_and_partial_is_refused(ref, tmp_path):
    _, study, _, _, df = ref
    out = str(tmp_path / "s")
    first = study_lib.run_study(study, out, chunk=5, max_chunks=2)
    assert not first.finished and first.chunks_run == 2
    with open(os.path.join(out, ".tmp-abandoned.parquet"), "wb") as fh:  # what a killed write leaves
        fh.write(b"PAR1 half a file")
    with pytest.raises(study_lib.StudyError, match="unfinished"):
        study_lib.load_results(out)
    assert len(study_lib.load_results(out, allow_partial=True)) == 6  # bucket 0: 6 trials in 2 equal chunks
    second = study_lib.run_study(study, out, chunk=5)
    assert second.finished and second.chunks_skipped == 2 and second.compiles == 0  # same process: reused
    _frames_equal(study_lib.load_results(out), df)
    meta = json.load(open(os.path.join(out, "study.json")))
    assert len(meta["runs"]) == 2 and meta["finished"]


def test_another_spec_is_refused(ref, tmp_path):
    path, _, out, _, _ = ref
    other = load_spec(path)
    other = StudySpec(**{**other.__dict__, "seeds": 4})
    with pytest.raises(study_lib.StudyError, match="different spec.*seeds"):
        study_lib.run_study(other, out)
    (tmp_path / "x.txt").write_text("mine")
    with pytest.raises(study_lib.StudyError, match="no study.json"):
        study_lib.run_study(other, str(tmp_path))
    assert sorted(os.listdir(tmp_path)) == ["x.txt"]  # a refusal leaves no lock file behind


def test_independent_streams_fold_in_the_trial_id(ref, tmp_path):
    path, study, _, _, df = ref
    spec = load_spec(path)
    ind = resolve(StudySpec(**{**spec.__dict__, "streams": "independent"}))
    out = study_lib.run_study(ind, str(tmp_path / "i"), chunk=5)
    assert out.compiles == 0  # the same programs: only the keys differ
    di = study_lib.load_results(str(tmp_path / "i"))
    row = di.iloc[11]
    q = ind.queries[int(row["query"])]
    key = jax.random.fold_in(jax.random.key(int(row["seed"])), 11)
    single = colony.solve(q.problem.graph, q.params.replace(q0=float(row["q0"])), key,
                          q.config.replace(max_steps=int(row["max_steps"])))
    assert bool(single.success) == bool(row["success"])
    assert not row["success"] or float(single.best_length) == row["length"]


@pytest.mark.parametrize("text, match", [
    ('name = "x"\nbogus = 1\n[[query]]\nmap = "builtin"\n', r"spec\.toml: bogus: unknown key"),
    ('name = "x"\n[grid]\nalpah = [1.0]\n[[query]]\nmap = "builtin"\n', r"grid\.alpah: unknown parameter"),
    ('name = "x"\n[grid]\nq0 = []\n[[query]]\nmap = "builtin"\n', r"grid\.q0: must be a non-empty list"),
    ('name = "x"\n[grid]\nq0 = [1.5]\n[[query]]\nmap = "builtin"\n', r"grid\.q0: .*q0"),
    ('name = "x"\n[config]\nn_ant = 3\n[[query]]\nmap = "builtin"\n', r"config\.n_ant: unknown colony setting"),
    ('name = "x"\nseeds = [0, -1]\n[[query]]\nmap = "builtin"\n', r"seeds: seed must be an integer in \[0, 2\*\*32\)"),
    ('name = "x"\nseeds = 0\n[[query]]\nmap = "builtin"\n', r"seeds: a count must be in \[1,"),
    ('name = "x"\n[[query]]\nmap = "nowhere.map"\n', r"query\[0\]\.map: file not found: 'nowhere\.map'"),
    ('name = "x"\n[[query]]\nmap = "builtin"\nstart = [120, 150]\n', r"query\[0\]: .*start"),
    ('name = "x"\n[[query]]\nmap = "builtin"\nspacing = 0\n', r"query\[0\]\.spacing: must be an integer >= 1"),
    ('name = "x"\n[[query]]\nmap = "builtin"\ncolour = 1\n', r"query\[0\]\.colour: unknown key"),
    ('name = "x"\n[[query]]\nmap = "builtin"\ncontact = "touch"\n', r"query\[0\]: .*contact must be one of"),
    ('name = "x"\n[[query]]\nmap = "builtin"\nnodes = "dense"\n', r"query\[0\]: .*nodes must be one of"),
    ('name = "x"\n[config]\ncost = "turn"\n[[query]]\nmap = "builtin"\n', r"config\.cost: studies plan under cost = 'length'"),
    ('name = "x"\npreset = "fast"\n[[query]]\nmap = "builtin"\n', r"preset: must be one of"),
    ('name = "x"\npreset = "safe"\n[[query]]\nmap = "builtin"\n', r"preset: 'safe' plans under cost = 'clearance'"),
    ('name = "x"\n', r"query: at least one"),
])
def test_bad_specs_name_the_key_and_file(tmp_path, text, match):
    path = _write_spec(str(tmp_path), text)
    with pytest.raises(SpecError, match=match):
        resolve(load_spec(path))


def test_cli_bad_spec_exits_2_before_compiling(tmp_path, capsys):
    path = _write_spec(str(tmp_path), 'name = "x"\n[grid]\nq0 = []\n[[query]]\nmap = "builtin"\n')
    assert cli.main(["study", "run", path, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "spec.toml: grid.q0: must be a non-empty list" in err
    assert not (tmp_path / "o").exists()


@needs_shared
def test_scenario_rows_and_buckets_expand(tmp_path):
    text = f"""name = "scen"
optimal = false
[[query]]
map = "{shared('movingai', 'arena.map')}"
scen = "{shared('movingai', 'arena.map.scen')}"
scen_rows = [0, 40]
spacing = 4
radius = 6
[[query]]
map = "{shared('movingai', 'arena.map')}"
scen = "{shared('movingai', 'arena.map.scen')}"
scen_buckets = [3]
spacing = 4
radius = 6
"""
    study = resolve(load_spec(_write_spec(str(tmp_path), text)))
    rows = maps.load_scen(shared("movingai", "arena.map.scen"))
    want = [rows[0], rows[40]] + [r for r in rows if r.bucket == 3]
    assert [(q.start, q.goal) for q in study.queries] == [(r.start, r.goal) for r in want]
    assert study.queries[1].scen_row == 40 and study.queries[0].robot_radius == 0.0


def test_cli_report_table_and_figure(ref, tmp_path, capsys):
    _, _, out, _, df = ref
    fig = tmp_path / "r.png"
    assert cli.main(["study", "report", out, "--by", "query,q0", "--plot", str(fig)]) == 0
    text = capsys.readouterr().out
    assert "| query | q0 | map | runs | success | median_length | median_gap | p90_gap | optimal |" in text
    assert "| 0 | 0.500 | a.txt |" in text and "| 2 | 0.900 | b.txt |" in text  # groups name their map
    assert text.count("\n| ") == 1 + 6 and fig.stat().st_size > 0
    labels = [t.get_text() for t in study_lib.plot_report(df, ["query", "q0"]).axes[0].get_yticklabels()]
    assert "b.txt #1 (2, 15) -> (33, 15), q0=0.5" in labels, labels
    assert cli.main(["study", "report", out, "--by", "nope"]) == 2


def _free_port():
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def test_two_processes_of_two_devices_give_the_same_table(ref, tmp_path):
    """The CLI as 2 jax.distributed processes with 2 CPU devices each, in chunks of another size,
    against the in-process table (1 process, 1 device, chunks of 5): keys come from the trial."""
    path, study, _, _, df = ref
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    env["XLA_FLAGS"] = TEST_XLA_OPT  # the device count comes from --devices
    per = max(study_lib.colony_bytes(b.shape, b.config, 32) for b in study_lib.plan_layout(study))
    budget = f"{2 * per / 2 ** 30:.9f}"  # 2 colonies per chunk: several chunks per process
    assert sum(b.n_chunks for b in study_lib.plan_layout(study, memory_gb=float(budget))) >= 4
    port = _free_port()
    out = str(tmp_path / "p2")
    procs = [subprocess.Popen([sys.executable, "-m", "fuzzy_acs_jax.cli", "study", "run", path, "--quiet",
                               "--out", out, "--memory-gb", budget, "--devices", "2", "--coordinator",
                               f"localhost:{port}", "--num-processes", "2", "--process-id", str(i)], env=env)
             for i in range(2)]
    assert [p.wait(timeout=300) for p in procs] == [0, 0]
    meta = json.load(open(os.path.join(out, "study.json")))
    assert meta["finished"] and len(meta["runs"]) == 1 and meta["runs"][0]["processes"] == 2
    ref_chunks = [b.chunk for b in study_lib.plan_layout(study, chunk=5)]
    assert len(meta["devices"]) == 4 and [b["chunk"] for b in meta["layout"]["buckets"]] != ref_chunks
    runs = [json.load(open(os.path.join(out, "runs", f"process-000{i}.json"))) for i in range(2)]
    assert all(r["chunks_run"] > 0 and len(r["devices"]) == 2 for r in runs)
    _frames_equal(study_lib.load_results(out), df)


# ----------------------------------------------------------------------------------------------
# Faults (issue 20): chunks that prove themselves, one writer, other code, a moved folder
# ----------------------------------------------------------------------------------------------
def _same_table(a, b):
    """The table, but the map column by file name: a moved folder's new chunks name the maps at
    their new place (the spec's folder moved with them)."""
    assert [os.path.basename(m) for m in a["map"]] == [os.path.basename(m) for m in b["map"]]
    _frames_equal(a.drop(columns=["map"]), b.drop(columns=["map"]))


def _copy_study(ref, tmp_path):
    import shutil

    path, _, out, _, df = ref
    root = tmp_path / "copy"
    shutil.copytree(os.path.dirname(path), root, ignore=shutil.ignore_patterns("ref", "p2", "*.json"))
    shutil.copytree(out, root / "s")
    return str(root / "spec.toml"), str(root / "s"), df


def test_swapped_truncated_garbage_and_stray_chunks_are_found_and_recomputed(ref, tmp_path):
    spec, out, df = _copy_study(ref, tmp_path)
    chunk = lambda c: os.path.join(out, f"chunk-{c:06d}.parquet")  # noqa: E731
    with open(chunk(1), "rb") as fh:
        second = fh.read()
    with open(chunk(0), "wb") as fh:
        fh.write(second)                                         # another chunk's file
    with open(chunk(2), "r+b") as fh:
        fh.truncate(os.path.getsize(chunk(2)) // 2)             # a half-written file
    with open(chunk(3), "wb") as fh:
        fh.write(b"PAR1 not a parquet file PAR1")               # garbage
    with open(os.path.join(out, "chunk-000999.parquet"), "wb") as fh:
        fh.write(second)                                         # a stray file
    with open(os.path.join(out, ".tmp-host-1-abandoned.parquet"), "wb") as fh:
        fh.write(b"PAR1 half")                                   # what a killed writer leaves
    with pytest.raises(study_lib.StudyError, match=r"3 chunk file\(s\).*chunk-000000.parquet \(holds chunk 1, not 0\)"):
        study_lib.load_results(out)
    lines = []
    run = study_lib.run_study(load_spec(spec), out, log=lines.append)
    assert run.finished and run.chunks_run == 3, lines
    assert sum("recomputing" in ln for ln in lines) == 3 and any("removed 1 temporary" in ln for ln in lines), lines
    assert not [f for f in os.listdir(out) if f.startswith(".tmp-")]
    with pytest.warns(UserWarning, match="ignoring files the layout does not name: chunk-000999.parquet"):
        got = study_lib.load_results(out)
    _same_table(got, df)


def test_a_second_writer_is_refused_and_a_killed_one_releases_the_folder(ref, tmp_path):
    spec, out, df = _copy_study(ref, tmp_path)
    os.unlink(os.path.join(out, "chunk-000000.parquet"))
    with study_lib.folder.FolderLock(out):
        with pytest.raises(study_lib.StudyError, match=rf"another 'fuzzy-acs study run' is writing this folder \(pid {os.getpid()} on "):
            study_lib.run_study(load_spec(spec), out)
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from fuzzy_acs_jax.study import folder; "
                               "folder.FolderLock(sys.argv[1]).__enter__(); print('held', flush=True); time.sleep(600)",
                               out], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(study_lib.StudyError, match=rf"pid {holder.pid} on "):
        study_lib.run_study(load_spec(spec), out)
    holder.kill()
    holder.wait()
    run = study_lib.run_study(load_spec(spec), out)  # the kernel released the dead holder's lock
    assert run.finished and run.chunks_run == 1
    _same_table(study_lib.load_results(out), df)


def test_other_code_warns_strict_refuses_and_a_moved_folder_resumes(ref, tmp_path):
    spec, out, df = _copy_study(ref, tmp_path)  # the copy is a moved folder: other absolute map paths
    os.unlink(os.path.join(out, "chunk-000001.parquet"))
    meta_path = os.path.join(out, "study.json")
    meta = json.load(open(meta_path))
    meta["runs"][-1]["source_digest"] = "0" * 64
    with open(meta_path, "w") as fh:
        json.dump(meta, fh)
    with pytest.raises(study_lib.StudyError, match="other code.*source_digest.*--strict"):
        study_lib.run_study(load_spec(spec), out, strict=True)
    lines = []
    run = study_lib.run_study(load_spec(spec), out, log=lines.append)
    assert run.finished and run.chunks_run == 1 and any("source_digest differ" in ln for ln in lines), lines
    _same_table(study_lib.load_results(out), df)
    meta = json.load(open(meta_path))
    assert all(k in meta["runs"][-1] for k in ("git_commit", "source_digest", "versions"))


def test_a_corrupt_study_json_names_its_file(ref, tmp_path):
    spec, out, _ = _copy_study(ref, tmp_path)
    with open(os.path.join(out, "study.json"), "w") as fh:
        fh.write("{'name': 1")
    for call in (lambda: study_lib.load_results(out), lambda: study_lib.run_study(load_spec(spec), out)):
        with pytest.raises(study_lib.StudyError, match=r"study.json: not valid JSON"):
            call()
