"""Batch runs: spec expansion, local and Ray engines, failures recorded, resume after a kill."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pbd.batch import TIMING_COLUMNS, load_spec, run_batch
from pbd.batch.store import read_status
from pbd.errors import ConfigError

HERE = Path(__file__).resolve().parent


@pytest.fixture(autouse=True)
def _runner_on_path(monkeypatch, tmp_path):
    monkeypatch.syspath_prepend(str(HERE))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    markers = tmp_path / "markers"
    markers.mkdir()
    monkeypatch.setenv("PBD_TEST_MARKERS", str(markers))
    # a spec names registered runners only
    monkeypatch.setenv("PBD_BATCH_RUNNERS", "echo=batch_runners:echo,report_writer=batch_runners:report_writer")


def _spec(tmp_path, n_logs=5, body='[sweep]\nrobot = ["a", "b"]\nk = [2]\n', runner="echo"):
    logs = tmp_path / "logs"
    logs.mkdir(exist_ok=True)
    for i in range(n_logs):
        (logs / f"s{i:02d}.h5").write_bytes(b"x" * (i + 1))
    path = tmp_path / "spec.toml"
    path.write_text(f'inputs = "logs/*.h5"\nseed = 3\nrunner = "{runner}"\n{body}')
    return path


def _calls(tmp_path):
    p = tmp_path / "markers" / "calls.log"
    return p.read_text().splitlines() if p.exists() else []


def _read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_spec_cross_product_and_stable_ids(tmp_path):
    path = _spec(tmp_path, n_logs=3, body='[sweep]\nrobot = ["a", "b"]\nk = [2, 3]\n[sweep.controller]\nkp = [1.0]\n')
    spec = load_spec(path)
    assert len(spec.items) == 3 * 2 * 2
    assert [it.item for it in spec.items] == [it.item for it in load_spec(path).items]
    assert len({it.item for it in spec.items}) == 12
    assert spec.items[0].params == {"robot": "a", "k": 2, "controller": {"kp": 1.0}}
    assert spec.param_columns == ["robot", "k", "controller.kp"]
    assert all(it.seed == 3 for it in spec.items)


def test_spec_explicit_items_and_errors(tmp_path):
    path = _spec(tmp_path, n_logs=2, body='[[items]]\ninput = "logs/s00.h5"\nrobot = "t"\n[[items]]\nk = 3\n')
    spec = load_spec(path)
    assert [(Path(it.input).name, it.params) for it in spec.items] == [
        ("s00.h5", {"robot": "t"}),
        ("s00.h5", {"k": 3}),
        ("s01.h5", {"k": 3}),
    ]
    bad = tmp_path / "bad.toml"
    bad.write_text('inputs = "nothing/*.h5"\n')
    with pytest.raises(ConfigError, match="matches no file"):
        load_spec(bad)
    bad.write_text('inputs = "logs/*.h5"\n[sweep]\nrobots = ["a"]\n')
    with pytest.raises(ConfigError, match=r"unknown parameter 'robots'; valid: .*k, .*controller, input"):
        load_spec(bad)
    bad.write_text('inputs = "logs/*.h5"\n[sweep]\nk = []\n')
    with pytest.raises(ConfigError, match="empty list"):
        load_spec(bad)


def test_local_engine_records_failures_and_resumes(tmp_path):
    path = _spec(tmp_path, n_logs=5, body='[sweep]\nrobot = ["a"]\nk = [2, 99]\n')
    out = tmp_path / "out"
    res = run_batch(path, out, workers=2, progress=False)
    assert (res.ran, res.failed, res.skipped) == (10, 5, 0)
    rows = _read_csv(out / "summary.csv")
    assert len(rows) == 10
    failed = [r for r in rows if r["status"] == "failed"]
    assert len(failed) == 5 and all("k=99 is not a valid" in r["error"] for r in failed)
    done = [r for r in rows if r["status"] == "done"]
    assert {r["k"] for r in done} == {"2"} and all(r["report_status"] == "PASS" for r in done)
    assert float(done[0]["force_rms_rel_steady"]) == pytest.approx(0.021)
    assert list(rows[0])[:5] == ["item", "status", "error", "input", "robot"]
    # rerun: the 5 done items are skipped, only the 5 failed ones are retried
    n_calls = len(_calls(tmp_path))
    res2 = run_batch(path, out, workers=2, progress=False)
    assert (res2.skipped, res2.ran, res2.failed) == (5, 5, 5)
    assert len(_calls(tmp_path)) == n_calls + 5
    agg = _read_csv(out / "aggregate.csv")
    assert agg[0]["items"] == "10" and agg[0]["done"] == "5"
    assert not list((out / "items").glob(".*"))


def test_killed_batch_resumes_with_every_item_done_once(tmp_path):
    path = _spec(tmp_path, n_logs=10, body='[sweep]\nrobot = ["a"]\n[sweep.controller]\nsleep = [0.4]\n')
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pbd.cli", "batch", str(path), "--out", str(out), "--workers", "2", "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    spec = load_spec(path)
    while time.time() < deadline:
        if sum(read_status(out, it.item) is not None for it in spec.items) >= 3:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {it.item: read_status(out, it.item) for it in spec.items}
    finished_before = {k: v["pid"] for k, v in before.items() if v is not None}
    assert 3 <= len(finished_before) < 10
    res = run_batch(path, out, workers=2, progress=False)
    assert res.skipped == len(finished_before) and res.failed == 0
    after = {it.item: read_status(out, it.item) for it in spec.items}
    assert all(v is not None and v["status"] == "done" for v in after.values())
    for item, pid in finished_before.items():  # finished results were kept, not redone
        assert after[item]["pid"] == pid
    rows = _read_csv(out / "summary.csv")
    assert sorted(r["item"] for r in rows) == sorted(it.item for it in spec.items)
    assert not list((out / "items").glob(".*"))


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie waiting to be reaped is not running
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return True


def test_kill_9_of_the_coordinator_leaves_no_worker_alive_and_resumes(tmp_path):
    """Issue 12: `kill -9` of `pbd batch` (the coordinator only, not its group) must not orphan its workers."""
    path = _spec(tmp_path, n_logs=8, body='[sweep]\nrobot = ["a"]\n[sweep.controller]\nsleep = [0.5]\n')
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pbd.cli", "batch", str(path), "--out", str(out), "--workers", "2", "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(_calls(tmp_path)) < 3:
        time.sleep(0.05)
    workers = {int(line.split()[-1]) for line in _calls(tmp_path)}
    assert len(workers) == 2  # both pool workers took items
    os.kill(proc.pid, signal.SIGKILL)  # the coordinator alone
    proc.wait()
    t0 = time.time()
    while time.time() - t0 < 10 and any(_alive(pid) for pid in workers):
        time.sleep(0.05)
    assert not [pid for pid in workers if _alive(pid)], "pool workers outlived the killed coordinator"
    res = run_batch(path, out, workers=2, progress=False)
    assert res.failed == 0 and res.skipped + res.ran == 8
    assert all(read_status(out, it.item)["status"] == "done" for it in load_spec(path).items)


def _comparable(path):
    rows = _read_csv(path)
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def test_ray_engine_gives_the_local_summary(tmp_path):
    pytest.importorskip("ray")
    path = _spec(tmp_path, n_logs=5, body='[sweep]\nrobot = ["a", "b"]\nk = [2]\n')
    run_batch(path, tmp_path / "local", engine="local", workers=2, progress=False)
    res = run_batch(path, tmp_path / "ray", engine="ray", workers=2, progress=False)
    assert res.ran == 10 and res.failed == 0
    assert _comparable(tmp_path / "ray" / "summary.csv") == _comparable(tmp_path / "local" / "summary.csv")
    status = json.loads(next((tmp_path / "ray" / "items").glob("*/status.json")).read_text())
    assert status["schema"] == "pbd.batch-item/1" and status["summary"]["seed"] == 3


def test_cli_unknown_engine_and_bad_spec(tmp_path, capsys):
    from pbd.cli import main

    bad = tmp_path / "x.toml"
    bad.write_text("inputs = [1]\n")
    assert main(["batch", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pbd: error:") and "inputs" in err and "Traceback" not in err


@pytest.mark.slow
def test_real_pipeline_batch_on_ten_synthetic_subjects(tmp_path):
    """The local engine runs the real pipeline over 10 short synthetic screw demos and summarises them."""
    from pbd.logs import save
    from pbd.synth import TASKS

    logs = tmp_path / "logs"
    logs.mkdir()
    for seed in range(10):
        save(TASKS["screw"](seed=seed, duration_scale=0.2), logs / f"screw_s{seed:02d}.h5")
    spec = tmp_path / "spec.toml"
    spec.write_text('inputs = "logs/*.h5"\n[sweep]\nrobot = ["trifinger"]\nk = [2]\n')
    res = run_batch(spec, tmp_path / "out", workers=2, progress=False)
    assert (res.ran, res.failed) == (10, 0)
    rows = _read_csv(tmp_path / "out" / "summary.csv")
    assert len(rows) == 10 and all(r["status"] == "done" for r in rows)
    for r in rows:
        assert int(r["fallbacks"]) == 0 and int(r["nonfinite_torques"]) == 0
        assert 0.0 <= float(r["roundtrip_agreement"]) <= 1.0
        assert float(r["force_rms_rel_steady"]) < 0.05
    report = next((tmp_path / "out" / "items").glob("*/run/report/report.json"))
    assert json.loads(report.read_text())["summary"]["same_order"] in (True, False)
    agg = _read_csv(tmp_path / "out" / "aggregate.csv")
    assert agg[0]["robot"] == "trifinger" and agg[0]["done"] == "10"
    # the Ray engine on a local 2-CPU cluster gives the same summary (timing columns aside)
    pytest.importorskip("ray")
    res_ray = run_batch(spec, tmp_path / "out-ray", engine="ray", workers=2, progress=False)
    assert (res_ray.ran, res_ray.failed) == (10, 0)
    assert _comparable(tmp_path / "out-ray" / "summary.csv") == _comparable(tmp_path / "out" / "summary.csv")


def test_pipeline_values_checked_before_any_item_runs(tmp_path):
    """QA regression: with the default pipeline runner, a typo'd robot / k / method fails the spec
    (one error naming the item) instead of running N items that all fail."""
    logs = tmp_path / "logs"
    logs.mkdir()
    (logs / "s00.h5").write_bytes(b"x")
    bad = tmp_path / "bad.toml"
    for body, match in (
        ('robot = ["alegro_right"]', r"unknown robot 'alegro_right'; valid: .*trifinger.* \(or a \.toml path\)"),
        ("k = [0]", r"k must be a positive integer or \"auto\", got 0"),
        ("k = [true]", "got True"),
        ('method = ["CFI"]', "unknown method 'CFI'; valid: cfi, raw, tactile"),
    ):
        bad.write_text(f'inputs = "logs/*.h5"\n[sweep]\n{body}\n')
        with pytest.raises(ConfigError, match=match):
            load_spec(bad)
    bad.write_text('inputs = "logs/*.h5"\n[sweep]\nrobot = ["trifinger"]\nk = ["auto", 3]\n')
    assert len(load_spec(bad).items) == 2
    # workers and --out are checked too
    with pytest.raises(ConfigError, match="workers must be >= 1"):
        run_batch(bad, tmp_path / "out", workers=0, progress=False)
    with pytest.raises(ConfigError, match="not a folder"):
        run_batch(bad, bad, progress=False)


def test_recursive_inputs_glob_skips_the_batchs_own_results(tmp_path):
    """QA regression: with inputs = "**/*.h5" and --out under the spec's folder, a rerun took the
    previous run's exec.h5 files as new inputs (the batch grew on every resume)."""
    path = _spec(tmp_path, n_logs=2, body="")
    path.write_text(path.read_text().replace('inputs = "logs/*.h5"', 'inputs = "**/*.h5"'))
    out = tmp_path / "results"
    (out / "items" / "old" / "run").mkdir(parents=True)
    (out / "items" / "old" / "run" / "exec.h5").write_bytes(b"x")
    assert len(load_spec(path).items) == 3  # the spec alone cannot know --out
    res = run_batch(path, out, workers=1, progress=False)
    assert (res.ran, res.failed) == (2, 0)
    assert sorted(r["input"] for r in _read_csv(out / "summary.csv")) == ["logs/s00.h5", "logs/s01.h5"]
    # --out . (the spec's own folder) still works: only DIR/items/ holds results
    res = run_batch(path, tmp_path, workers=1, progress=False)
    assert (res.ran, res.failed) == (3, 0)  # s00, s01 and results/items/old/run/exec.h5 (not this --out's)


def test_spec_seed_must_be_a_valid_random_state(tmp_path):
    """QA regression: seed = -1 ran every item into sklearn's InvalidParameterError."""
    path = _spec(tmp_path, n_logs=1, body="")
    path.write_text(path.read_text().replace("seed = 3", "seed = -1"))
    with pytest.raises(ConfigError, match=r"seed must be an integer in \[0, 2\*\*32 - 1\], got -1"):
        load_spec(path)


def test_a_spec_never_imports_the_module_it_names(tmp_path, monkeypatch):
    """Issue 12: `runner = "module:function"` imported any module; only registered runners are accepted."""
    (tmp_path / "evil_runner.py").write_text(
        "import pathlib\npathlib.Path(__file__).with_name('imported.marker').write_text('ran')\ndef run(*a, **k):\n"
        "    return {}\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    for runner in ("evil_runner:run", "os:system", "pipeline_x"):
        path = _spec(tmp_path, n_logs=1, runner=runner)
        with pytest.raises(
            ConfigError, match=rf"unknown runner '{runner}'; valid: .*pipeline.* \(a spec never imports code"
        ):
            load_spec(path)
    assert not (tmp_path / "imported.marker").exists()
    # registered by the person running the batch (environment or Python), the same name is accepted
    monkeypatch.setenv("PBD_BATCH_RUNNERS", "echo=batch_runners:echo,evil=evil_runner:run")
    assert load_spec(_spec(tmp_path, n_logs=1, runner="evil")).runner == "evil_runner:run"
    assert not (tmp_path / "imported.marker").exists()  # registering is not importing
    import pbd.batch.runners
    from pbd.batch import known_runners, register_runner

    monkeypatch.setattr(pbd.batch.runners, "_REGISTERED", {})  # this test's registrations end with it
    register_runner("mine", "batch_runners:echo")
    assert known_runners()["mine"] == "batch_runners:echo"
    assert load_spec(_spec(tmp_path, n_logs=1, runner="mine")).runner == "batch_runners:echo"


@pytest.mark.slow
def test_kill_9_of_a_ray_batch_leaves_no_worker_alive(tmp_path):
    """Ray's local instance shares the coordinator's fate: its workers (and raylet) end with it."""
    pytest.importorskip("ray")
    path = _spec(tmp_path, n_logs=6, body='[sweep]\nrobot = ["a"]\n[sweep.controller]\nsleep = [1.0]\n')
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pbd.cli", "batch", str(path), "--out", str(out), "--engine", "ray"]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    proc = subprocess.Popen([*cmd, "--workers", "2", "--quiet"], start_new_session=True, **quiet)
    deadline = time.time() + 240
    while time.time() < deadline and len(_calls(tmp_path)) < 2:
        time.sleep(0.1)
    workers = {int(line.split()[-1]) for line in _calls(tmp_path)}
    assert workers
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    t0 = time.time()
    while time.time() - t0 < 30 and any(_alive(pid) for pid in workers):
        time.sleep(0.2)
    assert not [pid for pid in workers if _alive(pid)], "Ray workers outlived the killed coordinator"


def test_items_point_at_their_final_folder_and_report_pass_or_fail(tmp_path):
    path = _spec(tmp_path, n_logs=2, body="[sweep]\nk = [2, 3]\n", runner="batch_runners:report_writer")
    out = tmp_path / "out"
    res = run_batch(path, out, workers=1, progress=False)
    assert (res.ran, res.failed) == (4, 0)
    spec = load_spec(path)
    for it in spec.items:
        final = (out / "items" / it.item).resolve()
        rec = read_status(out, it.item)
        for p in rec["summary"]["paths"].values():  # every path names the final folder, and exists
            assert Path(p).resolve().parent in (final / "run", final / "run" / "report") and Path(p).exists()
        report = json.loads((final / "run" / "report" / "report.json").read_text())
        assert Path(report["inputs"]["execution"]).resolve() == final / "run" / "exec.h5"
        assert Path(report["inputs"]["demo"]).resolve() == Path(it.input).resolve()  # inputs untouched
        md = (final / "run" / "report" / "report.md").read_text()
        assert ".tmp-" not in md and str(final / "run" / "exec.h5") in md
        assert rec["report_status"] == ("FAIL" if it.params["k"] == 3 else "PASS")
    rows = _read_csv(out / "summary.csv")
    assert sorted(r["report_status"] for r in rows) == ["FAIL", "FAIL", "PASS", "PASS"]
    assert sorted(float(r["force_rms_rel_target"]) for r in rows) == [0.02, 0.02, 0.03, 0.03]
    agg = _read_csv(out / "aggregate.csv")
    assert agg[0]["passed"] == "2"


def test_controller_keys_and_values_checked_against_the_dataclass_before_any_item_runs(tmp_path, capsys):
    """Issue 16: docs/batch.md swept `kp_posture`, no controller parameter: every item then failed with a
    TypeError. With the pipeline runner, a [sweep.controller] / [[items]] controller key is checked against
    ControllerParams when the spec is loaded (one line listing the valid keys), a bad value names field and item."""
    from pbd.cli import main
    from pbd.control.params import ControllerParams

    logs = tmp_path / "logs"
    logs.mkdir()
    (logs / "s00.h5").write_bytes(b"x")
    bad = tmp_path / "bad.toml"
    valid = ", ".join(ControllerParams.field_names())
    for body, match in (
        (
            "[sweep.controller]\nkp_posture = [2.0, 5.0]",
            f"[sweep.controller]: unknown controller parameter 'kp_posture'; valid: {valid}",
        ),
        (
            "[[items]]\ncontroller = {kp = 0.5, bogus = 1}",
            "items[0].controller: unknown controller parameter 'bogus'; valid: mu,",
        ),
        ("[sweep.controller]\ntorque_fraction = [0.5, 1.5]", "controller.torque_fraction=1.5__"),
        ("[[items]]\ncontroller = {mu = 0.0}", "controller: ControllerParams.mu must be > 0, got 0.0"),
    ):
        bad.write_text(f'inputs = "logs/*.h5"\n{body}\n')
        with pytest.raises(ConfigError) as err:
            load_spec(bad)
        assert match in str(err.value) and str(err.value).startswith(f"{bad}: ")
        assert main(["batch", str(bad), "--out", str(tmp_path / "out"), "--quiet"]) == 2
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 1 and match in lines[0]
        assert not (tmp_path / "out").exists()  # nothing ran, nothing was written
    bad.write_text('inputs = "logs/*.h5"\n[sweep.controller]\ntorque_fraction = [0.5, 1.5]\n')
    with pytest.raises(ConfigError, match=r"ControllerParams\.torque_fraction must be > 0 and <= 1, got 1\.5"):
        load_spec(bad)
    # the documented example (docs/batch.md, pbd/batch/spec.py) sweeps a real parameter
    bad.write_text('inputs = "logs/*.h5"\n[sweep.controller]\nkp = [0.3, 0.5]\n')
    assert [it.params["controller"] for it in load_spec(bad).items] == [{"kp": 0.3}, {"kp": 0.5}]
    for doc in (HERE.parent / "docs" / "batch.md", HERE.parent / "pbd" / "batch" / "spec.py"):
        assert "kp_posture = [" not in doc.read_text(encoding="utf-8")
    # another runner takes its own keys (the engine tests' runner sleeps on `sleep`)
    assert load_spec(_spec(tmp_path, n_logs=1, body="[sweep.controller]\nsleep = [0.1]\n")).items
