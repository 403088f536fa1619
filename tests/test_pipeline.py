"""End to end: `pbd run` (segment -> targets -> execute -> evaluate), its outputs and the done-means thresholds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pbd import logs
from pbd.cli import main
from pbd.errors import OutputExistsError
from pbd.evaluation import THRESHOLDS, load_report
from pbd.pipeline import OUTPUT_FILES, run_pipeline
from pbd.synth import synthesize


@pytest.fixture(scope="module")
def short_demo(tmp_path_factory):
    """The screw protocol at 0.4x its durations (19 s, 6 grasps), as a file."""
    path = tmp_path_factory.mktemp("demo") / "screw_short.h5"
    logs.save(synthesize("screw", seed=0, duration_scale=0.4), path)
    return path


@pytest.fixture(scope="module")
def short_run(short_demo, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    rc = main(["run", str(short_demo), "--robot", "allegro_right", "--out", str(out), "--no-progress", "--force"])
    assert rc == 0
    return out


def _assert_force_figures_consistent(summary: dict) -> None:
    """The three pairs obey the triangle inequality (relative to target / command magnitudes that
    differ by at most the command's gap), and the worst contact is named by finger."""
    tgt, cmd, ctl = (summary[k] for k in ("force_rms_rel_target", "force_rms_rel_cmd_target", "force_rms_rel_steady"))
    assert tgt <= cmd + ctl * (1 + cmd) + 1e-9
    assert summary["force_worst_contact"] in ("index", "middle", "ring", "thumb", "finger0", "finger1", "finger2")


def _assert_done_means(summary: dict, *, target: bool = True) -> None:
    """Issue 6's thresholds; with ``target`` also the headline measured-vs-target one (issue 11)."""
    _assert_force_figures_consistent(summary)
    if target:
        assert summary["force_rms_rel_target"] <= THRESHOLDS["force_rms_rel_target"]
    assert summary["force_rms_rel_steady"] <= THRESHOLDS["force_rms_rel_steady"]
    assert summary["cfi_rel_error_max"] <= THRESHOLDS["cfi_rel_error_max"]
    assert summary["roundtrip_agreement"] >= THRESHOLDS["roundtrip_agreement"]
    assert summary["same_order"] is True
    assert summary["fallbacks"] == 0
    assert summary["nonfinite_torques"] == 0
    assert summary["wall_time_s"] <= THRESHOLDS["wall_time_s"]


def test_pbd_run_writes_everything(short_run):
    for name in OUTPUT_FILES:
        assert (short_run / name).stat().st_size > 0, name
    for fig in ("force_tracking.png", "cfi.png", "segmentation.png"):
        assert (short_run / "report" / fig).stat().st_size > 0
    exec_log = logs.load(short_run / "exec.h5")
    demo_seq = json.loads((short_run / "primitives.json").read_text())
    assert demo_seq["targets"]["schema"] == "pbd.targets/1"
    assert exec_log.layout.name == "matsuo-prism"
    assert exec_log.rate == pytest.approx(33.0)
    assert exec_log.meta["interrupted"] is False
    assert np.isfinite(exec_log.channels["tau"]).all()


def test_pbd_run_meets_the_thresholds_on_allegro(short_run):
    report = load_report(short_run / "report" / "report.json")
    assert report["schema"] == "pbd.report/2"
    _assert_done_means(report["summary"])
    assert report["passed"] is True


def test_the_execution_is_segmented_like_the_demo(short_run, short_demo):
    """The stage commands compose: `pbd evaluate` on the run's outputs gives the same round trip."""
    out = short_run / "again"
    rc = main(
        [
            "evaluate",
            str(short_run / "exec.h5"),
            "--demo",
            str(short_demo),
            "--primitives",
            str(short_run / "primitives.json"),
            "--model",
            str(short_run / "model.json"),
            "-o",
            str(out),
        ]
    )
    assert rc == 0
    a = load_report(out / "report.json")["summary"]
    b = load_report(short_run / "report" / "report.json")["summary"]
    assert a["roundtrip_agreement"] == pytest.approx(b["roundtrip_agreement"])
    assert a["force_rms_rel_steady"] == pytest.approx(b["force_rms_rel_steady"])


def test_run_refuses_to_overwrite(short_run, short_demo):
    with pytest.raises(OutputExistsError):
        run_pipeline(short_demo, out_dir=short_run, progress=False)


@pytest.mark.slow
def test_embedded_screw_demo_on_allegro(tmp_path):
    """Every done-means threshold, the headline measured-vs-target force error included. Until the
    object-mounted transitions were slowed to 0.4 s contact / 0.4 s ramp (``TransitionTiming``), the
    first ramp swung the hinged prism ~10 deg and the ring finger's command sagged 12 % below its target
    under the MCP torque bound (docs/execution.md)."""
    summary = run_pipeline(None, robot="allegro_right", out_dir=tmp_path, progress=False)
    _assert_done_means(summary)
    assert summary["force_rms_rel_cmd_target"] <= THRESHOLDS["force_rms_rel_target"]


@pytest.mark.slow
def test_embedded_screw_demo_on_trifinger(tmp_path):
    """The same thresholds on the small 3-fingertip hand (1 N m joints): torque-aware contact
    selection and the plate 5 mm above the prism (docs/robots.md) keep its targets reachable."""
    summary = run_pipeline(None, robot="trifinger", out_dir=tmp_path, progress=False)
    _assert_done_means(summary)
    targets = json.loads((tmp_path / "targets.json").read_text())
    for p in targets["primitives"]:
        if p["kind"] == "contact":
            assert p["extra"]["max_torque_ratio"] <= 0.9 + 1e-6  # within the targets' torque share


def test_evaluate_exits_1_when_the_evaluation_fails(short_run, short_demo, tmp_path, capsys):
    """Exit status 1 = done but failed: the real execution judged against CFI targets 3x those it was given."""
    targets = json.loads((short_run / "targets.json").read_text())
    for p in targets["primitives"]:
        p["cfi_target"] = (3.0 * np.asarray(p["cfi_target"], dtype=float)).tolist()
    strong = tmp_path / "strong_targets.json"
    strong.write_text(json.dumps(targets))
    argv = ["evaluate", str(short_run / "exec.h5"), "--demo", str(short_demo)]
    argv += ["--primitives", str(short_run / "primitives.json"), "--model", str(short_run / "model.json")]
    rc = main([*argv, "--targets", str(strong), "-o", str(tmp_path / "report")])
    captured = capsys.readouterr()
    assert rc == 1
    report = load_report(tmp_path / "report" / "report.json")
    assert report["passed"] is False and report["checks"]["cfi_rel_error_max"] is False
    assert report["summary"]["cfi_rel_error_max"] > THRESHOLDS["cfi_rel_error_max"]
    failed = [k for k, v in report["checks"].items() if not v]
    assert captured.err == f"pbd: evaluate: FAIL: {', '.join(failed)} (see {tmp_path / 'report' / 'report.md'})\n"
    assert "FAIL" in captured.out
    # the same execution against its own targets passes: exit status 0
    assert main([*argv, "-o", str(tmp_path / "again")]) == 0
    assert capsys.readouterr().err == ""


def test_controller_params_checked_against_the_dataclass_before_any_work(tmp_path):
    """Issue 16: the pipeline validates its controller parameters with ControllerParams before reading the demo."""
    from pbd.control.params import ControllerParams
    from pbd.errors import ConfigError
    from pbd.pipeline.run import _controller_overrides

    out = tmp_path / "o"
    with pytest.raises(ConfigError, match="controller_params: unknown controller parameter 'kp_posture'; valid: mu, "):
        run_pipeline(tmp_path / "missing.h5", out_dir=out, controller_params={"kp_posture": 2.0})
    with pytest.raises(ConfigError, match=r"ControllerParams\.kp must be >= 0, got -1"):
        run_pipeline(tmp_path / "missing.h5", out_dir=out, controller_params={"kp": -1})
    with pytest.raises(ConfigError, match="controller parameters must be a table"):
        run_pipeline(tmp_path / "missing.h5", out_dir=out, controller_params=[("kp", 1.0)])  # type: ignore[arg-type]
    assert not out.exists()
    # a mapping overrides what it names (the execution keeps its own friction and posture); an instance is complete
    assert _controller_overrides({"kp": 0.5, "force_gain": 1}) == {"kp": 0.5, "force_gain": 1}
    assert _controller_overrides(None) is None
    assert _controller_overrides(ControllerParams(kp=0.5)) == ControllerParams(kp=0.5).as_dict()
