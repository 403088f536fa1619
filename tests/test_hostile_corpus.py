"""Issue 12 part 3: a generated corpus of hostile inputs, run through every CLI command.

Every case starts from valid files made here (a short synthetic prism demo, a glove demo, their
layout, primitives, targets, models, a robot TOML, a batch spec, a CSV and a Tekscan export),
breaks ONE of them (truncated, bit-flipped, empty, binary, huge, nested, wrong-typed, NaN,
negative, unicode, long values, links, ...) and runs each command that reads that format on
it. Every run must: exit 2, print exactly one stderr line starting ``pbd: error:`` (no
traceback), leave no output behind, and leave every input's bytes unchanged.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from pbd.cli import main

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
LONG = "9" * 20000


# ----------------------------------------------------------------------------------------------
# valid bases
# ----------------------------------------------------------------------------------------------


def _tekscan_text(rows: int = 3, cols: int = 4, frames: int = 3) -> str:
    head = [
        "DATA_TYPE MOVIE",
        "VERSION Tekscan Pressure Measurement System 6.10I",
        "SENSOR_TYPE 6900",
        f"ROWS {rows}",
        f"COLS {cols}",
        "ROW_SPACING 0.127 centimeters",
        "COL_SPACING 0.127 centimeters",
        "SENSEL_AREA 0.016129 cm2",
        "SECONDS_PER_FRAME 0.1",
        "START_FRAME 1",
        f"END_FRAME {frames}",
        "UNITS raw",
        "ASCII_DATA @@",
        "",
    ]
    body = []
    for k in range(frames):
        grid = [[(3 * r + c + k) % 7 for c in range(cols)] for r in range(rows)]
        body.append(f"Frame {k + 1}, {0.1 * k:g},, 12/2/2019 6:21:52.34PM,,,Raw Sum=,,{sum(map(sum, grid))}")
        body.extend(",".join(str(v) for v in row) for row in grid)
        body.append("")
    return "\n".join(head + body + ["@@", ""])


@pytest.fixture(scope="module")
def bases(tmp_path_factory):
    """Valid files of every format, each checked to be accepted, in a read-only-by-convention folder."""
    from pbd.logs import import_tekscan, load, save
    from pbd.primitives import PrimitiveSequence
    from pbd.robot import load_hand
    from pbd.segmentation import segment
    from pbd.segmentation.tactile import TactilePrimitiveClassifier
    from pbd.sensing import matsuo_prism
    from pbd.synth import synthesize
    from pbd.targets import make_targets

    d = tmp_path_factory.mktemp("bases")
    demo = synthesize("screw", seed=1, duration_scale=0.15)
    save(demo, d / "demo.h5")
    glove = synthesize("mug-reorientation", seed=2, n_cycles=1)
    save(glove, d / "glove.h5")
    matsuo_prism().save_json(d / "layout.json")
    seq, model = segment(demo, method="cfi", k=2, random_state=0)
    seq.source = "demo.h5"
    seq.save(d / "prims.json")
    model.save(d / "model.json")
    hand = load_hand("allegro_right")
    targets = make_targets(seq, hand, select=False, check_posture=False)
    targets.save(d / "targets.json")
    targets.embed(seq).save(d / "prims_t.json")
    train = load(ROOT / "demos" / "glove-training.h5")
    TactilePrimitiveClassifier().fit([train]).save(d / "tactile.json")
    shutil.copy(ROOT / "robots" / "allegro_right.toml", d / "robot.toml")
    (d / "spec.toml").write_text('inputs = "demo.h5"\nseed = 0\n[sweep]\nrobot = ["allegro_right"]\nk = [2]\n')
    names = demo.layout.names
    lines = ["time," + ",".join(names)]
    for t, row in zip(demo.time[:40], demo.readings[:40], strict=True):
        lines.append(f"{t:.5f}," + ",".join(f"{v:.4f}" for v in row))
    (d / "demo.csv").write_text("\n".join(lines) + "\n")
    (d / "tek.csv").write_text(_tekscan_text())
    long = synthesize("screw", seed=1, duration_scale=0.15)  # a demo whose last frame is at 1e9 s
    long.time[-1] = 1e9
    save(long, d / "long.h5")
    doc = json.loads((d / "prims_t.json").read_text())  # a sequence whose last segment ends at 1e9 s
    doc["segments"][-1]["end"] = 1e9
    (d / "prims_long.json").write_text(json.dumps(doc))
    # every base is valid
    load(d / "demo.h5")
    load(d / "glove.h5")
    PrimitiveSequence.load(d / "prims_t.json")
    import_tekscan(d / "tek.csv")
    for argv in (["layout", str(d / "layout.json")], ["robots", str(d / "robot.toml")]):
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(argv) == 0
    return d


# ----------------------------------------------------------------------------------------------
# running one command and checking the contract
# ----------------------------------------------------------------------------------------------


def _digest(path: Path) -> str:
    if path.is_symlink() or not path.is_file():
        return "-"
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _listing(root: Path) -> set[str]:
    out = set()
    for dirpath, dirs, files in os.walk(root):
        for n in dirs + files:
            out.add(os.path.relpath(os.path.join(dirpath, n), root))
    return out


def run_hostile(argv: list[str], work: Path) -> str:
    """Run ``pbd ARGV`` in-process in ``work``; assert the contract; return the error line."""
    before = {p: _digest(p) for p in work.rglob("*")}
    listing = _listing(work)
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(work)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse
                code = exc.code
    finally:
        os.chdir(cwd)
    text = err.getvalue()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    where = f"pbd {' '.join(a if len(a) < 200 else a[:60] + '...' for a in argv)}"
    assert "Traceback" not in text, f"{where}: traceback\n{text}"
    assert code == 2, f"{where}: exit {code}, stderr {text[-2000:]!r}, stdout {out.getvalue()[-500:]!r}"
    assert len(lines) == 1 and lines[0].startswith("pbd: error: "), f"{where}: stderr is not one error line: {text!r}"
    assert len(lines[0]) <= 1200, f"{where}: error line of {len(lines[0])} characters"
    assert _listing(work) == listing, f"{where}: left {sorted(_listing(work) - listing)} behind"
    after = {p: _digest(p) for p in before}
    assert after == before, f"{where}: changed {[str(p) for p in before if after[p] != before[p]]}"
    return lines[0]


# ----------------------------------------------------------------------------------------------
# mutations
# ----------------------------------------------------------------------------------------------

DEEP = "[" * 100000 + "]" * 100000


def _bytes_mutations() -> dict[str, object]:
    """Whole-file corruptions applicable to any format: name -> function(bytes) -> bytes."""
    rng = np.random.default_rng(12)
    return {
        "empty": lambda b: b"",
        "one_byte": lambda b: b[:1],
        "truncated_10pc": lambda b: b[: max(1, len(b) // 10)],
        "truncated_half": lambda b: b[: len(b) // 2],
        "truncated_90pc": lambda b: b[: len(b) * 9 // 10],
        "random_binary": lambda b: rng.integers(0, 256, 4096, dtype=np.uint8).tobytes(),
        "nul_bytes": lambda b: b"\x00" * 2048,
        "utf16": lambda b: b.decode("utf-8", "replace").encode("utf-16"),
        "latin1_garbage": lambda b: b"\xff\xfe\xfa" + b[3:],
        "png_header": lambda b: b"\x89PNG\r\n\x1a\n" + b[:100],
        "hdf5_signature_only": lambda b: b"\x89HDF\r\n\x1a\n" + b"\x00" * 64,
        "deep_nesting": lambda b: DEEP.encode(),
    }


BYTES = _bytes_mutations()


def _set(doc, path: str, value):
    """Set ``doc[path]`` (dotted path, integer parts index lists); ``value is DELETE`` removes it."""
    parts = path.split(".")
    node = doc
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node[p]
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    elif value is DELETE:
        node.pop(last, None)
    else:
        node[last] = value
    return doc


DELETE = object()
NAN = float("nan")
INF = float("inf")

# wrong values by the kind of field they replace
NOT_STR = [12, 1.5, [], {}, ["a"], True]
NOT_NUM = ["1.0", "abc", [], {}, [1.0], True, LONG]
NOT_FINITE = [NAN, INF, -INF]
NOT_LIST = ["abc", 3, {}, {"0": 1}, True, LONG]
NOT_DICT = ["abc", 3, [], [["a", 1]], True]
NOT_VEC3 = [[1.0, 2.0], [1.0, 2.0, 3.0, 4.0], [NAN, 0.0, 0.0], [INF, 0.0, 0.0], ["a", "b", "c"], [[1.0, 2.0, 3.0]], "x"]
NOT_3X3 = [[[1.0, 0.0], [0.0, 1.0]], [[NAN, 0, 0], [0, 1, 0], [0, 0, 1]], "eye", [1, 2, 3], [[1, 0, 0], [0, 1, 0]]]
NOT_ID = ["0", "zero", 1.5, -1, None, [], True, 10**30]


def _variants(kind: str) -> list:
    return {
        "str": NOT_STR,
        "name": [*NOT_STR, "", None, "x" * 100000],
        "num": NOT_NUM + NOT_FINITE + [None],
        "pos": NOT_NUM + NOT_FINITE + [None, 0, -1.0, -1e308],
        "posopt": NOT_NUM + NOT_FINITE + [0, -1.0],
        "list": [*NOT_LIST, None],
        "dict": [*NOT_DICT, None],
        "vec3": NOT_VEC3,
        "m3": NOT_3X3,
        "id": NOT_ID,
        "schema": ["pbd.other/9", 1, None, "", LONG],
    }[kind]


LAYOUT_FIELDS = {
    "schema": "schema",
    "name": "name",
    "reading_units": "name",
    "saturation": "posopt",
    "torque_origin": "vec3",
    "sensors": "list",
    "sensors.0": "dict",
    "sensors.0.name": "name",
    "sensors.0.position": "vec3",
    "sensors.0.normal": [*NOT_VEC3, [0.0, 0.0, 0.0], [0.0, 0.0, 0.5]],
    "sensors.0.region": NOT_STR,
    "object": ["prism", 3, [], {"kind": 5}, {"kind": "hexagonal_prism", "circumradius": -1}],
    "calibration": ["x", 3, [], {"gain": "a"}, {"gain": NAN}, {"gain": [1.0, 2.0]}, {"offset": "a"}],
}
PRIMS_FIELDS = {
    "schema": "schema",
    "method": [*NOT_STR, "dance", None],
    "params": NOT_DICT,
    "rate": "posopt",
    "layout": [*NOT_DICT, {"name": "x"}, {"sensors": []}],
    "primitives": "list",
    "primitives.0": [*NOT_DICT, None],
    "primitives.0.id": "id",
    "primitives.0.kind": [*NOT_STR, "dance", None],
    "primitives.0.n_frames": ["10", -5, 1.5, None, NAN, [], 10**30],
    "primitives.0.cfi_mean": ["x", [1.0, 2.0], [NAN] * 6, [INF] * 6, [[0.0] * 6], ["a"] * 6],
    "primitives.0.U_f": "m3",
    "primitives.0.force_moment": "m3",
    "primitives.0.mean_forces": ["x", [NAN] * 60, [1.0, 2.0], [[1.0]] * 60, {"a": 1}],
    "segments": "list",
    "segments.0": [*NOT_DICT, None],
    "segments.0.primitive": [*NOT_ID, 77],
    "segments.0.start": NOT_NUM + NOT_FINITE + [None, 1e9],
    "segments.0.end": NOT_NUM + NOT_FINITE + [None, -5.0, 1e9],
    "targets": ["x", 3, [], {"schema": "pbd.targets/1"}, {"a": 1}],
}
TARGETS_FIELDS = {
    "schema": "schema",
    "robot": [*NOT_STR, None],
    "mu": "pos",
    "lam": "posopt",
    "torque_origin": "vec3",
    "params": NOT_DICT,
    "primitives": "list",
    "primitives.1": [*NOT_DICT, None],
    "primitives.1.primitive": NOT_ID,
    "primitives.1.kind": [*NOT_STR, "dance", None],
    "primitives.1.fingertips": [*NOT_LIST, ["x"], [1, 2, 3, 4]],
    "primitives.1.active": ["x", [1, 2], ["yes"] * 4, None],
    "primitives.1.points": ["x", [[0.0, 0.0]] * 4, [[NAN, 0.0, 0.0]] * 4, [[0.0, 0.0, 0.0]], None],
    "primitives.1.normals": ["x", [[0.0, 0.0]] * 4, [[NAN, 0.0, 0.0]] * 4, None],
    "primitives.1.forces": ["x", [[0.0, 0.0]] * 4, [[NAN, 0.0, 0.0]] * 4, [[INF, 0.0, 0.0]] * 4, [[1e300] * 3] * 4],
    "primitives.1.posture": ["x", [0.1, 0.2], [NAN] * 16, {"a": 1}],
    "primitives.1.cfi_target": ["x", [1.0], [NAN] * 6],
}
MODEL_FIELDS = {
    "schema": "schema",
    "params": NOT_DICT,
    "features": [*NOT_STR, "colour", None],
    "n_primitives": ["2", 0, -1, 2.5, None, 10**9],
    "n_features": ["6", 0, -1, 7, None],
    "rate": "posopt",
    "scaler": [*NOT_DICT, {"kind": "log"}, {"kind": "log", "center": "x", "scale": [1.0] * 6}],
    "scaler.center": ["x", [1.0], [NAN] * 6, None],
    "scaler.scale": ["x", [1.0], [0.0] * 6, [-1.0] * 6, [NAN] * 6, None],
    "gmm": NOT_DICT,
    "gmm.weights": ["x", [0.5], [NAN, NAN], [-0.5, 1.5], [0.0, 0.0], None],
    "gmm.means": ["x", [[0.0] * 6], [[NAN] * 6] * 2, [[0.0] * 5] * 2, None],
    "gmm.covariances": [
        "x",
        None,
        [[[0.0] * 6] * 6] * 2,
        [(-np.eye(6)).tolist()] * 2,
        [[[1.0] * 6] * 6] * 2,
        [(np.eye(6) * NAN).tolist()] * 2,
        [np.eye(5).tolist()] * 2,
    ],
    "gmm.covariance_type": ["full-ish", 3, None],
    "transmat": ["x", [[1.0]], [[NAN, NAN], [NAN, NAN]], [[-1.0, 2.0], [0.5, 0.5]], None],
    "noncontact_id": ["0", 5, -1, 1.5],
    "layout": [*NOT_DICT, {"name": 5}, {"radius": -1.0}],
}
TACTILE_FIELDS = {
    "schema": "schema",
    "params": NOT_DICT,
    "params.window": NOT_NUM + NOT_FINITE + [0, -0.5],
    "params.thresholds": ["x", [10.0], [190.0, 10.0], [NAN, 190.0], None],
    "params.alpha": NOT_NUM + NOT_FINITE + [-1.0],
    "params.smoothing": [*NOT_STR, "maybe"],
    "params.dwell": NOT_NUM + NOT_FINITE + [0, -1.0],
    "classes": [*NOT_LIST, [], ["P1"], [1, 2, 3]],
    "regions": [*NOT_LIST, [], [1, 2]],
    "level_counts": ["x", [], [[1.0]], None],
}
JSON_FORMATS = {
    "layout": ("layout.json", LAYOUT_FIELDS),
    "prims": ("prims_t.json", PRIMS_FIELDS),
    "targets": ("targets.json", TARGETS_FIELDS),
    "model": ("model.json", MODEL_FIELDS),
    "tactile": ("tactile.json", TACTILE_FIELDS),
}
REQUIRED = {  # top-level keys without a default: deleting one is an error (the others are optional)
    "layout": ("name", "sensors"),
    "prims": ("primitives", "segments"),
    "targets": ("robot", "mu", "primitives"),
    "model": ("params", "gmm", "scaler", "transmat", "n_primitives", "n_features", "rate"),
    "tactile": ("params", "classes", "regions", "level_counts"),
}
TOP_LEVEL = {"null": None, "list": [], "string": "x", "number": 3, "bool": True, "empty_object": {}}


def _json_cases():
    cases = []
    for fmt, (_, fields) in JSON_FORMATS.items():
        for name in BYTES:
            cases.append((fmt, f"bytes:{name}", None))
        for name, value in TOP_LEVEL.items():
            cases.append((fmt, f"top:{name}", value))
        cases.append((fmt, "extra_key", ("__extra__", 1)))
        for path, kind in fields.items():
            if path in REQUIRED[fmt]:
                cases.append((fmt, f"{path}=<deleted>", (path, DELETE)))
            values = _variants(kind) if isinstance(kind, str) else kind
            for i, v in enumerate(values):
                cases.append((fmt, f"{path}[{i}]", (path, v)))
    return cases


JSON_CASES = _json_cases()

# commands that read each JSON format; {X} is the hostile file, files of the base folder by name
JSON_COMMANDS = {
    "layout": [
        ["layout", "{X}"],
        ["layout", "{X}", "-o", "out/l.json"],
        ["import", "csv", "{demo.csv}", "--layout", "{X}", "-o", "out/d.h5"],
    ],
    "prims": [
        ["targets", "{X}", "--robot", "allegro_right", "-o", "out/t.json"],
        ["execute", "{X}", "-o", "out/e.h5", "--no-progress"],
        ["evaluate", "{demo.h5}", "--demo", "{demo.h5}", "--primitives", "{X}", "-o", "out/r"],
        ["evaluate-segmentation", "{X}", "{demo.h5}"],
    ],
    "targets": [
        ["execute", "{prims_t.json}", "--targets", "{X}", "-o", "out/e.h5", "--no-progress"],
        [
            "evaluate",
            "{demo.h5}",
            "--demo",
            "{demo.h5}",
            "--primitives",
            "{prims_t.json}",
            "--targets",
            "{X}",
            "-o",
            "r",
        ],
    ],
    "model": [
        ["segment", "{demo.h5}", "--model", "{X}", "-o", "out/p.json"],
        ["evaluate", "{demo.h5}", "--demo", "{demo.h5}", "--primitives", "{prims_t.json}", "--model", "{X}", "-o", "r"],
        ["run", "{demo.h5}", "--model", "{X}", "--out", "out/run", "--no-progress"],
    ],
    "tactile": [["segment", "{glove.h5}", "--method", "tactile", "--model", "{X}", "-o", "out/p.json"]],
}


MODES = [pytest.param("one", id="one"), pytest.param("all", id="all", marks=pytest.mark.slow)]
"""Default suite: each case runs ONE of its format's commands, in turn (so every command meets a
share of every format's cases); ``-m slow``: every case through every command."""


def _templates(templates: list[list[str]], index: int, mode: str) -> list[list[str]]:
    return templates if mode == "all" else [templates[index % len(templates)]]


def _prepare(bases: Path, work: Path) -> None:
    for p in bases.iterdir():
        shutil.copy(p, work / p.name)
    (work / "out").mkdir()


def _argv(template: list[str], work: Path, hostile: str) -> list[str]:
    out = []
    for a in template:
        if a == "{X}":
            out.append(hostile)
        elif a.startswith("{") and a.endswith("}"):
            out.append(str(work / a[1:-1]))
        else:
            out.append(a)
    return out


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(("fmt", "name", "change"), JSON_CASES, ids=[f"{c[0]}-{c[1]}" for c in JSON_CASES])
def test_hostile_json(bases, tmp_path, fmt, name, change, mode):
    _prepare(bases, tmp_path)
    base_name, _ = JSON_FORMATS[fmt]
    raw = (bases / base_name).read_bytes()
    hostile = tmp_path / f"hostile_{base_name}"
    if name.startswith("bytes:"):
        hostile.write_bytes(BYTES[name[6:]](raw))
    elif name.startswith("top:"):
        hostile.write_text(json.dumps(change))
    else:
        doc = json.loads(raw)
        path, value = change
        if name == "extra_key":
            doc[path] = value
        else:
            _set(doc, path, value if value is DELETE else copy.deepcopy(value))
        hostile.write_text(json.dumps(doc))
    index = JSON_CASES.index((fmt, name, change))
    for template in _templates(JSON_COMMANDS[fmt], index, mode):
        run_hostile(_argv(template, tmp_path, str(hostile)), tmp_path)


# ----------------------------------------------------------------------------------------------
# HDF5 demo / execution logs
# ----------------------------------------------------------------------------------------------


def _h5(fn):
    def apply(path: Path) -> None:
        with h5py.File(path, "r+") as f:
            fn(f)

    return apply


def _replace(name, data, **kw):
    def fn(f):
        del f[name]
        f.create_dataset(name, data=data, **kw)

    return _h5(fn)


def _json_ds(name, obj):
    return _replace(name, np.frombuffer(json.dumps(obj).encode(), dtype=np.uint8))


def _layout_edit(path, value):
    def fn(f):
        doc = json.loads(f["layout"][()].tobytes())
        _set(doc, path, value)
        del f["layout"]
        f.create_dataset("layout", data=np.frombuffer(json.dumps(doc).encode(), dtype=np.uint8))

    return _h5(fn)


def _flip_chunk(name):
    def fn(f):
        ds = f[name]
        info = ds.id.get_chunk_info(0)
        off, size = info.byte_offset, info.size
        f.flush()
        f.close()
        with open(fn.path, "r+b") as fh:
            fh.seek(off + size // 2)
            chunk = bytearray(fh.read(16))
            fh.seek(off + size // 2)
            fh.write(bytes(b ^ 0xFF for b in chunk))

    def apply(path):
        fn.path = path
        f = h5py.File(path, "r+")
        try:
            fn(f)
        finally:
            with contextlib.suppress(Exception):
                f.close()

    return apply


def _external(name):
    def apply(path: Path) -> None:
        other = path.with_name(path.stem + "_ext.h5")
        with h5py.File(path, "r") as f:
            data = f[name][()]
        with h5py.File(other, "w") as g:
            g.create_dataset("x", data=data)
        with h5py.File(path, "r+") as f:
            del f[name]
            f[name] = h5py.ExternalLink(other.name, "/x")

    return apply


def _huge(name, shape, dtype="f8"):
    def fn(f):
        del f[name]
        f.create_dataset(name, shape=shape, dtype=dtype, chunks=(1024, *tuple(shape[1:])), compression="gzip")

    return _h5(fn)


def _dataset_edit(name, op):
    """Rewrite dataset ``name`` as floats after ``op`` edited them in place."""

    def fn(f):
        a = f[name][()].astype(float)
        op(a)
        del f[name]
        f.create_dataset(name, data=a)

    return _h5(fn)


def _set_idx(i, v):
    def op(a):
        a.flat[i] = v

    return op


def _attr(key, value):
    def fn(f):
        if value is DELETE:
            del f.attrs[key]
        else:
            f.attrs[key] = value

    return _h5(fn)


def _delete(name):
    def fn(f):
        del f[name]

    return _h5(fn)


def _group_for(name):
    def fn(f):
        del f[name]
        f.create_group(name)

    return _h5(fn)


def _soft(name):
    def fn(f):
        del f[name]
        f[name] = h5py.SoftLink("/nowhere")

    return _h5(fn)


def _channel(data, time=None):
    def fn(f):
        g = f.require_group("channels").create_group("hostile")
        g.create_dataset("data", data=data)
        if time is not None:
            g.create_dataset("time", data=time)

    return _h5(fn)


def _labels(make):
    def fn(f):
        n = f["time"].shape[0]
        if "labels" in f:
            del f["labels"]
        f.create_dataset("labels", data=make(n))

    return _h5(fn)


STR_DT = h5py.string_dtype()
COMPOUND = np.zeros(10, dtype=[("a", "f8"), ("b", "i4")])
H5_CASES = {
    **{f"bytes:{k}": None for k in BYTES},
    "schema_missing": _attr("schema", DELETE),
    "schema_other": _attr("schema", "pbd.demo/99"),
    "schema_int": _attr("schema", 7),
    "schema_long": _attr("schema", LONG),
    **{f"no_{n}": _delete(n) for n in ("time", "readings", "layout", "meta")},
    **{f"group_for_{n}": _group_for(n) for n in ("time", "readings", "layout", "meta")},
    **{f"softlink_{n}": _soft(n) for n in ("time", "readings", "layout")},
    **{f"external_{n}": _external(n) for n in ("time", "readings", "layout", "meta")},
    "time_strings": _replace("time", np.array(["a"] * 10, dtype=object), dtype=STR_DT),
    "readings_strings": _replace("readings", np.array([["a"] * 60] * 10, dtype=object), dtype=STR_DT),
    "time_compound": _replace("time", COMPOUND),
    "readings_compound": _replace("readings", COMPOUND),
    "time_2d": _replace("time", np.zeros((3, 3))),
    "readings_1d": _replace("readings", np.zeros(10)),
    "readings_3d": _replace("readings", np.zeros((4, 60, 2))),
    "readings_scalar": _replace("readings", 3.0),
    "time_empty": _replace("time", np.zeros(0)),
    "readings_empty": _replace("readings", np.zeros((0, 60))),
    "readings_wrong_width": _replace("readings", np.zeros((10, 7))),
    "huge_readings": _huge("readings", (10**10, 60)),
    "huge_time": _huge("time", (10**10,)),
    "huge_layout": _huge("layout", (10**10,), "u1"),
    "huge_meta": _huge("meta", (10**11,), "u1"),
    "flip_readings_chunk": _flip_chunk("readings"),
    "flip_time_chunk": _flip_chunk("time"),
    "flip_layout_chunk": _flip_chunk("layout"),
    "time_nan": _dataset_edit("time", _set_idx(3, NAN)),
    "time_inf": _dataset_edit("time", _set_idx(3, INF)),
    "time_decreasing": _dataset_edit("time", lambda t: t.__setitem__(slice(None), t[::-1].copy())),
    "time_duplicate": _dataset_edit("time", lambda t: t.__setitem__(4, t[3])),
    "readings_nan": _dataset_edit("readings", _set_idx(100, NAN)),
    "readings_inf": _dataset_edit("readings", _set_idx(100, INF)),
    "readings_negative": _dataset_edit("readings", _set_idx(100, -50.0)),
    "readings_above_saturation": _dataset_edit("readings", _set_idx(100, 1e6)),
    "layout_not_json": _replace("layout", np.frombuffer(b"{not json", dtype=np.uint8)),
    "layout_binary": _replace("layout", np.frombuffer(b"\xff\xfe\x00\x01" * 8, dtype=np.uint8)),
    "layout_deep": _replace("layout", np.frombuffer(DEEP.encode(), dtype=np.uint8)),
    "layout_list": _json_ds("layout", [1, 2, 3]),
    "layout_float_bytes": _replace("layout", np.array([1.5, 2.5])),
    "meta_list": _json_ds("meta", [1, 2]),
    "meta_string": _json_ds("meta", "x"),
    "meta_deep": _replace("meta", np.frombuffer(DEEP.encode(), dtype=np.uint8)),
    "meta_rate_negative": _json_ds("meta", {"rate": -33.0}),
    "meta_rate_string": _json_ds("meta", {"rate": "fast"}),
    "meta_rate_nan_token": _replace("meta", np.frombuffer(b'{"rate": NaN}', dtype=np.uint8)),
    "layout_name_null": _layout_edit("name", None),
    "layout_name_list": _layout_edit("name", ["a"]),
    "layout_sensor_name_int": _layout_edit("sensors.0.name", 5),
    "layout_sensor_position_nan": _layout_edit("sensors.0.position", [NAN, 0.0, 0.0]),
    "layout_sensor_normal_short": _layout_edit("sensors.0.normal", [1.0, 0.0]),
    "layout_sensors_dict": _layout_edit("sensors", {"a": 1}),
    "layout_saturation_string": _layout_edit("saturation", "high"),
    "labels_wrong_length": _replace("labels", np.array([b"a"] * 3)),
    "labels_numbers": _labels(lambda n: np.zeros(n)),
    "labels_2d": _labels(lambda n: np.array([[b"a", b"b"]] * n)),
    "labels_compound": _labels(lambda n: np.zeros(n, dtype=COMPOUND.dtype)),
    "labels_not_utf8": _labels(lambda n: np.array([b"\xff\xfe"] * n)),
    "channel_not_group": _h5(lambda f: f.require_group("channels").create_dataset("x", data=np.zeros(3))),
    "channel_without_data": _h5(lambda f: f.require_group("channels").create_group("x")),
    "channel_wrong_length": _channel(np.zeros(3)),
    "channel_compound": _channel(COMPOUND),
    "channel_time_strings": _channel(np.zeros(10), np.array([b"a"] * 10)),
    "channel_huge": _h5(
        lambda f: (
            f.require_group("channels")
            .create_group("x")
            .create_dataset("data", shape=(10**10, 16), dtype="f8", chunks=(64, 16), compression="gzip")
        )
    ),
}

H5_COMMANDS = [
    ["info", "{X}"],
    ["segment", "{X}", "-o", "out/p.json"],
    ["layout", "{X}"],
    ["train-tactile", "{X}", "-o", "out/m.json"],
    ["run", "{X}", "--out", "out/run", "--no-progress"],
    ["render", "{X}", "--out", "out/x.png"],
    ["replay", "{X}", "--out", "out/x.mp4", "--no-progress"],
    ["evaluate", "{X}", "--demo", "{demo.h5}", "--primitives", "{prims_t.json}", "-o", "out/r"],
    ["evaluate", "{demo.h5}", "--demo", "{X}", "--primitives", "{prims_t.json}", "-o", "out/r"],
    ["evaluate-segmentation", "{prims_t.json}", "{X}"],
]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", list(H5_CASES))
def test_hostile_hdf5(bases, tmp_path, name, mode):
    _prepare(bases, tmp_path)
    hostile = tmp_path / "hostile.h5"
    raw = (bases / "demo.h5").read_bytes()
    if name.startswith("bytes:"):
        hostile.write_bytes(BYTES[name[6:]](raw))
    else:
        hostile.write_bytes(raw)
        H5_CASES[name](hostile)
    for template in _templates(H5_COMMANDS, list(H5_CASES).index(name), mode):
        run_hostile(_argv(template, tmp_path, str(hostile)), tmp_path)


# ----------------------------------------------------------------------------------------------
# text formats: robot TOML, batch spec TOML, CSV, Tekscan
# ----------------------------------------------------------------------------------------------


def _toml_edit(old: str, new: str):
    def apply(text: str) -> str:
        assert old in text, old
        return text.replace(old, new, 1)

    return apply


def _append(extra: str):
    return lambda text: text + "\n" + extra + "\n"


# a TOML cut at a table boundary is still valid TOML (missing tables take defaults): only the cuts inside a value
TRUNCATIONS_KEPT_VALID = ("truncated_half", "truncated_90pc")
ROBOT_CASES = {
    **{f"bytes:{k}": None for k in BYTES if k not in ("deep_nesting", *TRUNCATIONS_KEPT_VALID)},
    "syntax": _append("this is = = not toml"),
    "deep_arrays": _append("deep = " + "[" * 5000 + "]" * 5000),
    "no_urdf": _toml_edit('urdf = { package = "example-robot-data"', 'urdf_x = { package = "example-robot-data"'),
    "urdf_int": _toml_edit('urdf = { package = "example-robot-data"', 'urdf = 3\nurdf_x = { package = "example'),
    "urdf_missing_file": _toml_edit('urdf = { package = "example-robot-data"', 'urdf = "nowhere.urdf"\nx = { a = "'),
    "urdf_is_dir": _toml_edit('urdf = { package = "example-robot-data"', 'urdf = "."\nx = { a = "'),
    "urdf_unknown_package": _toml_edit('package = "example-robot-data"', 'package = "no-such-package-xyz"'),
    "urdf_package_path_escape": _toml_edit(
        'path = "robots/allegro_hand_description/urdf/allegro_right_hand.urdf"', 'path = "../../../../etc/passwd"'
    ),
    "fingers_string": _toml_edit('fingers = ["index", "middle", "ring", "thumb"]', 'fingers = "index"'),
    "fingers_ints": _toml_edit('fingers = ["index", "middle", "ring", "thumb"]', "fingers = [1, 2, 3, 4]"),
    "fingers_short": _toml_edit('fingers = ["index", "middle", "ring", "thumb"]', 'fingers = ["index"]'),
    "fingertip_unknown_frame": _toml_edit('"link_3.0_tip", "link_7.0_tip"', '"no_such_link", "link_7.0_tip"'),
    "fingertips_dict": _toml_edit(
        'fingertip_frames = ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"]',
        "fingertip_frames = { a = 1 }",
    ),
    "tip_radius_negative": _toml_edit("tip_radius = 0.012", "tip_radius = -0.012"),
    "tip_radius_string": _toml_edit("tip_radius = 0.012", 'tip_radius = "small"'),
    "tip_radius_nan": _toml_edit("tip_radius = 0.012", "tip_radius = nan"),
    "tip_radius_inf": _toml_edit("tip_radius = 0.012", "tip_radius = inf"),
    "torque_limit_negative": _toml_edit("torque_limit = 0.7", "torque_limit = -0.7"),
    "torque_limit_string": _toml_edit("torque_limit = 0.7", 'torque_limit = "strong"'),
    "torque_limit_nan": _toml_edit("torque_limit = 0.7", "torque_limit = nan"),
    "torque_limit_list_short": _toml_edit("torque_limit = 0.7", "torque_limit = [0.7, 0.7]"),
    "damping_negative": _toml_edit("damping = 0.1 ", "damping = -1.0 "),
    "joints_not_table": _toml_edit("[joints]", "joints = 3\n[joints_x]"),
    "posture_unknown_joint": _toml_edit('"joint_12.0" = 0.3', '"joint_99" = 0.3'),
    "posture_string": _toml_edit('"joint_12.0" = 0.3', '"joint_12.0" = "bent"'),
    "posture_nan": _toml_edit('"joint_12.0" = 0.3', '"joint_12.0" = nan'),
    "posture_list": _toml_edit('"joint_12.0" = 0.3', '"joint_12.0" = [0.3, 0.2]'),
    "postures_not_table": _toml_edit("[postures.open]", 'postures = "open"\n[postures_x.open]'),
    "region_unknown_link": _toml_edit('thumb_distal = "link_15.0_tip"', 'thumb_distal = "no_link"'),
    "region_int": _toml_edit('thumb_distal = "link_15.0_tip"', "thumb_distal = 15"),
    "palm_pos_short": _toml_edit("palm_pos = [0.0, 0.0, 0.0]", "palm_pos = [0.0, 0.0]"),
    "palm_pos_strings": _toml_edit("palm_pos = [0.0, 0.0, 0.0]", 'palm_pos = ["a", "b", "c"]'),
    "palm_rpy_nan": _toml_edit("palm_rpy = [0.0, 0.0, 0.0]", "palm_rpy = [nan, 0.0, 0.0]"),
    "object_pos_inf": _toml_edit("object_pos = [0.075, -0.01038, 0.025]", "object_pos = [inf, 0.0, 0.0]"),
    "object_pos_string": _toml_edit("object_pos = [0.075, -0.01038, 0.025]", 'object_pos = "middle"'),
    "scene_not_table": _toml_edit("[scene]", "scene = 5\n[scene_x]"),
    "name_int": _toml_edit('name = "allegro_right"', "name = 5"),
    "name_long": _toml_edit('name = "allegro_right"', f'name = "{"x" * 50000}"'),
    "unknown_key": _append("colour = 'red'"),
}

ROBOT_COMMANDS = [
    ["robots", "{X}"],
    ["targets", "{prims.json}", "--robot", "{X}", "-o", "out/t.json"],
    ["execute", "{prims_t.json}", "--robot", "{X}", "-o", "out/e.h5", "--no-progress"],
    ["grasp-forces", "{X}", "--out", "out/f.json"],
    ["render", "{X}", "--out", "out/x.png"],
    ["run", "{demo.h5}", "--robot", "{X}", "--out", "out/run", "--no-progress"],
]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", list(ROBOT_CASES))
def test_hostile_robot_toml(bases, tmp_path, name, mode):
    _prepare(bases, tmp_path)
    hostile = tmp_path / "hostile.toml"
    raw = (bases / "robot.toml").read_bytes()
    if name.startswith("bytes:"):
        hostile.write_bytes(BYTES[name[6:]](raw))
    else:
        hostile.write_text(ROBOT_CASES[name](raw.decode()))
    for template in _templates(ROBOT_COMMANDS, list(ROBOT_CASES).index(name), mode):
        run_hostile(_argv(template, tmp_path, str(hostile)), tmp_path)


SPEC_CASES = {
    **{f"bytes:{k}": None for k in BYTES if k not in ("deep_nesting", *TRUNCATIONS_KEPT_VALID)},
    "syntax": lambda d: 'inputs = "demo.h5\n',
    "no_inputs": lambda d: "seed = 0\n",
    "inputs_int": lambda d: "inputs = 3\n",
    "inputs_nothing": lambda d: 'inputs = "nothing/*.h5"\n',
    "inputs_absolute_missing": lambda d: 'inputs = "/nonexistent/x/*.h5"\n',
    "inputs_list_of_ints": lambda d: "inputs = [1, 2]\n",
    "seed_string": lambda d: 'inputs = "demo.h5"\nseed = "x"\n',
    "seed_float": lambda d: 'inputs = "demo.h5"\nseed = 1.5\n',
    "seed_huge": lambda d: 'inputs = "demo.h5"\nseed = 9223372036854775807\n[sweep]\nk = [2]\nrobot = ["nope"]\n',
    "runner_module": lambda d: 'inputs = "demo.h5"\nrunner = "os:system"\n',
    "runner_this_test": lambda d: 'inputs = "demo.h5"\nrunner = "batch_runners:echo"\n',
    "runner_int": lambda d: 'inputs = "demo.h5"\nrunner = 5\n',
    "unknown_top_key": lambda d: 'inputs = "demo.h5"\ncolour = 1\n',
    "sweep_not_table": lambda d: 'inputs = "demo.h5"\nsweep = 3\n',
    "sweep_unknown_param": lambda d: 'inputs = "demo.h5"\n[sweep]\nrobots = ["a"]\n',
    "sweep_empty_list": lambda d: 'inputs = "demo.h5"\n[sweep]\nk = []\n',
    "sweep_k_string": lambda d: 'inputs = "demo.h5"\n[sweep]\nk = ["two"]\n',
    "sweep_k_zero": lambda d: 'inputs = "demo.h5"\n[sweep]\nk = [0]\n',
    "sweep_k_negative": lambda d: 'inputs = "demo.h5"\n[sweep]\nk = [-3]\n',
    "sweep_robot_unknown": lambda d: 'inputs = "demo.h5"\n[sweep]\nrobot = ["no_such_robot"]\n',
    "sweep_robot_int": lambda d: 'inputs = "demo.h5"\n[sweep]\nrobot = [5]\n',
    "sweep_method_unknown": lambda d: 'inputs = "demo.h5"\n[sweep]\nmethod = ["dance"]\n',
    "sweep_controller_not_table": lambda d: 'inputs = "demo.h5"\n[sweep]\ncontroller = 3\n',
    "items_not_list": lambda d: 'inputs = "demo.h5"\nitems = 3\n',
    "items_input_missing": lambda d: 'inputs = "demo.h5"\n[[items]]\ninput = "missing.h5"\n',
    "items_bad_k": lambda d: 'inputs = "demo.h5"\n[[items]]\nk = "x"\n',
    "items_unknown_key": lambda d: 'inputs = "demo.h5"\n[[items]]\ncolour = "x"\n',
    "long_value": lambda d: f'inputs = "demo.h5"\n[sweep]\nrobot = ["{"x" * 30000}"]\n',
}


@pytest.mark.parametrize("name", list(SPEC_CASES))
def test_hostile_batch_spec(bases, tmp_path, name):
    _prepare(bases, tmp_path)
    hostile = tmp_path / "hostile.toml"
    raw = (bases / "spec.toml").read_bytes()
    if name.startswith("bytes:"):
        hostile.write_bytes(BYTES[name[6:]](raw))
    else:
        hostile.write_text(SPEC_CASES[name](tmp_path))
    run_hostile(["batch", str(hostile), "--out", "out/b", "--quiet"], tmp_path)


def _csv_cases():
    def rows(edit):
        def apply(text):
            lines = text.splitlines()
            edit(lines)
            return "\n".join(lines) + "\n"

        return apply

    def cell(line, col, value):
        def e(lines):
            cells = lines[line].split(",")
            cells[col] = value
            lines[line] = ",".join(cells)

        return rows(e)

    return {
        **{f"bytes:{k}": None for k in BYTES if k != "deep_nesting"},
        "header_only": rows(lambda ls: ls.__delitem__(slice(1, None))),
        "no_header": rows(lambda ls: ls.__delitem__(0)),
        "no_time_column": cell(0, 0, "clock"),
        "unknown_column": cell(0, 3, "thumb"),
        "duplicate_column": cell(0, 3, "f0p0"),
        "unicode_column": cell(0, 3, "f0p\u00e9\u4e2d"),
        "nan_cell": cell(3, 5, "nan"),
        "inf_cell": cell(3, 5, "inf"),
        "text_cell": cell(3, 5, "abc"),
        "empty_cell": cell(3, 5, ""),
        "huge_number_cell": cell(3, 5, LONG),
        "long_text_cell": cell(3, 5, "x" * 20000),
        "negative_reading": cell(3, 5, "-500"),
        "above_saturation": cell(3, 5, "1e9"),
        "time_nan": cell(3, 0, "nan"),
        "time_text": cell(3, 0, "noon"),
        "time_decreasing": cell(3, 0, "-1"),
        "time_duplicate": rows(lambda ls: ls.__setitem__(3, ls[2])),
        "time_huge": cell(3, 0, "1e300"),
        "short_row": rows(lambda ls: ls.__setitem__(3, ls[3].rsplit(",", 5)[0])),
        "long_row": rows(lambda ls: ls.__setitem__(3, ls[3] + ",1,2,3")),
        "nul_in_row": rows(lambda ls: ls.__setitem__(3, ls[3][:10] + "\x00" + ls[3][10:])),
        "one_huge_line": rows(lambda ls: ls.__setitem__(3, "1," * 200000)),
        "binary_row": rows(lambda ls: ls.__setitem__(3, "\x01\x02\x03\x7f")),
    }


CSV_CASES = _csv_cases()


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", list(CSV_CASES))
def test_hostile_csv(bases, tmp_path, name, mode):
    _prepare(bases, tmp_path)
    hostile = tmp_path / "hostile.csv"
    raw = (bases / "demo.csv").read_bytes()
    if name.startswith("bytes:"):
        hostile.write_bytes(BYTES[name[6:]](raw))
    else:
        hostile.write_text(CSV_CASES[name](raw.decode()))
    templates = [
        ["import", "csv", "{X}", "--layout", "prism", "-o", "out/d.h5"],
        ["import", "csv", "{X}", "--layout", "{layout.json}", "-o", "o.h5"],
    ]
    for template in _templates(templates, list(CSV_CASES).index(name), mode):
        run_hostile(_argv(template, tmp_path, str(hostile)), tmp_path)


def _tek(old, new, count=1):
    def apply(text):
        assert old in text, old
        return text.replace(old, new, count)

    return apply


TEK_CASES = {  # (unknown header keys are ignored, as Tekscan versions add their own: garbling one is not an error)
    **{f"bytes:{k}": None for k in BYTES if k not in ("deep_nesting", "latin1_garbage")},
    "header_only": lambda t: t.split("ASCII_DATA @@")[0],
    "no_ascii_data": _tek("ASCII_DATA @@", "DATA"),
    "rows_huge": _tek("ROWS 3", "ROWS 1000000000"),
    "cols_huge": _tek("COLS 4", "COLS 1000000000"),
    "rows_and_cols_huge": lambda t: t.replace("ROWS 3", "ROWS 100000").replace("COLS 4", "COLS 100000"),
    "rows_zero": _tek("ROWS 3", "ROWS 0"),
    "rows_negative": _tek("ROWS 3", "ROWS -3"),
    "rows_text": _tek("ROWS 3", "ROWS three"),
    "rows_float": _tek("ROWS 3", "ROWS 3.5"),
    "rows_missing": _tek("ROWS 3\n", ""),
    "end_frame_huge": _tek("END_FRAME 3", "END_FRAME 1000000000000"),
    "spacing_negative": _tek("ROW_SPACING 0.127 centimeters", "ROW_SPACING -0.127 centimeters"),
    "spacing_nan": _tek("ROW_SPACING 0.127 centimeters", "ROW_SPACING nan centimeters"),
    "spacing_unit_unknown": _tek("ROW_SPACING 0.127 centimeters", "ROW_SPACING 0.127 furlongs"),
    "seconds_per_frame_zero": lambda t: t.replace("SECONDS_PER_FRAME 0.1", "SECONDS_PER_FRAME 0").replace(
        "Frame 2, 0.1,", "Frame 2, ,"
    ),
    "units_unknown": _tek("UNITS raw", "UNITS furlongs"),
    "cell_text": _tek("\n0,1,2,3\n", "\n0,abc,2,3\n"),
    "cell_nan": _tek("\n0,1,2,3\n", "\n0,nan,2,3\n"),
    "cell_huge": _tek("\n0,1,2,3\n", f"\n0,{LONG},2,3\n"),
    "cell_negative": _tek("\n0,1,2,3\n", "\n0,-5,2,3\n"),
    "row_short": _tek("\n0,1,2,3\n", "\n0,1,2\n"),
    "row_long": _tek("\n0,1,2,3\n", "\n0,1,2,3,4,5\n"),
    "raw_sum_wrong": _tek("Raw Sum=,,", "Raw Sum=,,1", 1),
    "frame_line_garbage": _tek("Frame 2,", "Frme two,"),
    "no_end_marker_and_last_frame_cut": lambda t: t.rstrip().removesuffix("@@").rstrip().rsplit("\n", 1)[0],
    "unicode_header": _tek("SENSOR_TYPE 6900", "SENSOR_TYPE " + "\u4e2d\u6587\u00e9" * 2000),
    "nul_in_header": _tek("SENSOR_TYPE 6900", "SENSOR_TYPE 69\x0000"),
}


@pytest.mark.parametrize("name", list(TEK_CASES))
def test_hostile_tekscan(bases, tmp_path, name):
    _prepare(bases, tmp_path)
    hostile = tmp_path / "hostile.csv"
    raw = (bases / "tek.csv").read_bytes()
    if name.startswith("bytes:"):
        hostile.write_bytes(BYTES[name[6:]](raw))
    else:
        hostile.write_text(TEK_CASES[name](raw.decode()))
    run_hostile(["import", "tekscan", str(hostile), "-o", "out/d.h5"], tmp_path)


# ----------------------------------------------------------------------------------------------
# options, outputs and paths
# ----------------------------------------------------------------------------------------------

ARG_CASES = {
    "run_time_scale_negative": ["run", "{demo.h5}", "--out", "out/run", "--time-scale", "-1", "--no-progress"],
    "run_time_scale_zero": ["run", "{demo.h5}", "--out", "out/run", "--time-scale", "0", "--no-progress"],
    "run_time_scale_nan": ["run", "{demo.h5}", "--out", "out/run", "--time-scale", "nan", "--no-progress"],
    "run_time_scale_huge": ["run", "{demo.h5}", "--out", "out/run", "--time-scale", "1e9", "--no-progress"],
    "run_demo_lasting_1e9_s": ["run", "{long.h5}", "--out", "out/run", "--no-progress"],
    "execute_segment_ending_at_1e9_s": ["execute", "{prims_long.json}", "-o", "out/e.h5", "--no-progress"],
    "run_k_zero": ["run", "{demo.h5}", "--out", "out/run", "--k", "0", "--no-progress"],
    "run_k_text": ["run", "{demo.h5}", "--out", "out/run", "--k", "many", "--no-progress"],
    "run_unknown_robot": ["run", "{demo.h5}", "--out", "out/run", "--robot", "no_such_robot", "--no-progress"],
    "run_out_is_input": ["run", "{demo.h5}", "--out", "{demo.h5}", "--no-progress"],
    "run_out_holds_input": ["run", "out/run/exec.h5", "--out", "out/run", "--force", "--no-progress"],
    "run_tactile_without_model": ["run", "{glove.h5}", "--method", "tactile", "--out", "out/run", "--no-progress"],
    "execute_time_scale_huge": ["execute", "{prims_t.json}", "-o", "out/e.h5", "--time-scale", "1e9", "--no-progress"],
    "execute_time_scale_negative": ["execute", "{prims_t.json}", "-o", "out/e.h5", "--time-scale", "-2"],
    "execute_control_rate_zero": ["execute", "{prims_t.json}", "-o", "out/e.h5", "--control-rate", "0"],
    "execute_control_rate_huge": ["execute", "{prims_t.json}", "-o", "out/e.h5", "--control-rate", "1e12"],
    "execute_hinge_damping_negative": ["execute", "{prims_t.json}", "-o", "out/e.h5", "--hinge-damping", "-1"],
    "execute_hinge_damping_nan": ["execute", "{prims_t.json}", "-o", "out/e.h5", "--hinge-damping", "nan"],
    "execute_out_is_targets": ["execute", "{prims_t.json}", "-o", "{targets.json}", "--targets", "{targets.json}"],
    "execute_out_is_targets_force": [
        "execute",
        "{prims_t.json}",
        "-o",
        "{targets.json}",
        "--targets",
        "{targets.json}",
        "--force",
    ],
    "execute_video_is_primitives": ["execute", "{prims_t.json}", "-o", "out/e.h5", "--video", "{prims_t.json}"],
    "execute_video_equals_output": ["execute", "{prims_t.json}", "-o", "out/e.h5", "--video", "out/e.h5"],
    "execute_out_is_robot": ["execute", "{prims_t.json}", "--robot", "{robot.toml}", "-o", "{robot.toml}", "--force"],
    "execute_out_unwritable": ["execute", "{prims_t.json}", "-o", "/proc/pbd/e.h5", "--no-progress"],
    "execute_glove_primitives_on_prism_targets": [
        "execute",
        "{prims_t.json}",
        "--targets",
        "{prims.json}",
        "-o",
        "out/e.h5",
    ],
    "targets_friction_margin_above_one": [
        "targets",
        "{prims.json}",
        "--robot",
        "allegro_right",
        "-o",
        "out/t.json",
        "--friction-margin",
        "1.5",
    ],
    "targets_friction_margin_zero": [
        "targets",
        "{prims.json}",
        "--robot",
        "allegro_right",
        "-o",
        "out/t.json",
        "--friction-margin",
        "0",
    ],
    "targets_mu_negative": ["targets", "{prims.json}", "--robot", "allegro_right", "-o", "out/t.json", "--mu", "-1"],
    "targets_mu_nan": ["targets", "{prims.json}", "--robot", "allegro_right", "-o", "out/t.json", "--mu", "nan"],
    "targets_f_min_negative": ["targets", "{prims.json}", "--robot", "allegro_right", "-o", "t.json", "--f-min", "-1"],
    "targets_f_min_inf": ["targets", "{prims.json}", "--robot", "allegro_right", "-o", "t.json", "--f-min", "inf"],
    "targets_max_steps_negative": [
        "targets",
        "{prims.json}",
        "--robot",
        "allegro_right",
        "-o",
        "t.json",
        "--max-steps",
        "-1",
    ],
    "targets_wrench_bad": ["targets", "{prims.json}", "--robot", "allegro_right", "-o", "t.json", "--wrench", "1,2"],
    "targets_wrench_nan": [
        "targets",
        "{prims.json}",
        "--robot",
        "allegro_right",
        "-o",
        "t.json",
        "--wrench",
        "nan,0,0,0,0,0",
    ],
    "targets_embed_equals_output": [
        "targets",
        "{prims.json}",
        "--robot",
        "allegro_right",
        "-o",
        "o.json",
        "--embed",
        "o.json",
    ],
    "targets_embed_is_input": [
        "targets",
        "{prims.json}",
        "--robot",
        "allegro_right",
        "--embed",
        "{prims.json}",
        "--force",
    ],
    "targets_out_is_robot_toml": [
        "targets",
        "{prims.json}",
        "--robot",
        "{robot.toml}",
        "-o",
        "{robot.toml}",
        "--force",
    ],
    "targets_no_output": ["targets", "{prims.json}", "--robot", "allegro_right"],
    "segment_k_huge": ["segment", "{demo.h5}", "-o", "out/p.json", "--k", "100000"],
    "segment_plot_unwritable": ["segment", "{demo.h5}", "-o", "out/p.json", "--plot", "/proc/pbd/x.png"],
    "segment_save_model_unwritable": ["segment", "{demo.h5}", "-o", "out/p.json", "--save-model", "/proc/pbd/m.json"],
    "segment_plot_not_png": ["segment", "{demo.h5}", "-o", "out/p.json", "--plot", "out/x.docx"],
    "segment_out_is_log": ["segment", "{demo.h5}", "-o", "{demo.h5}", "--force"],
    "segment_save_model_is_model": [
        "segment",
        "{demo.h5}",
        "--model",
        "{model.json}",
        "-o",
        "p.json",
        "--save-model",
        "{model.json}",
        "--force",
    ],
    "segment_temporal_window_negative": [
        "segment",
        "{demo.h5}",
        "-o",
        "p.json",
        "--temporal",
        "rate",
        "--temporal-window",
        "-1",
    ],
    "segment_noncontact_threshold_nan": ["segment", "{demo.h5}", "-o", "p.json", "--noncontact-threshold", "nan"],
    "segment_tactile_on_prism": [
        "segment",
        "{demo.h5}",
        "-o",
        "p.json",
        "--method",
        "tactile",
        "--model",
        "{tactile.json}",
    ],
    "train_tactile_window_zero": ["train-tactile", "{glove.h5}", "-o", "m.json", "--window", "0"],
    "train_tactile_window_nan": ["train-tactile", "{glove.h5}", "-o", "m.json", "--window", "nan"],
    "train_tactile_thresholds_reversed": ["train-tactile", "{glove.h5}", "-o", "m.json", "--thresholds", "200", "10"],
    "train_tactile_alpha_negative": ["train-tactile", "{glove.h5}", "-o", "m.json", "--alpha", "-1"],
    "train_tactile_dwell_zero": ["train-tactile", "{glove.h5}", "-o", "m.json", "--smoothing", "hmm", "--dwell", "0"],
    "train_tactile_out_is_input": ["train-tactile", "{glove.h5}", "-o", "{glove.h5}", "--force"],
    "evaluate_glove_demo_for_prism": [
        "evaluate",
        "{demo.h5}",
        "--demo",
        "{glove.h5}",
        "--primitives",
        "{prims_t.json}",
        "-o",
        "out/r",
    ],
    "evaluate_out_is_input": [
        "evaluate",
        "{demo.h5}",
        "--demo",
        "{demo.h5}",
        "--primitives",
        "{prims_t.json}",
        "-o",
        "{demo.h5}",
    ],
    "evalseg_tolerance_negative": ["evaluate-segmentation", "{prims.json}", "{demo.h5}", "--tolerance", "-1"],
    "evalseg_tolerance_nan": ["evaluate-segmentation", "{prims.json}", "{demo.h5}", "--tolerance", "nan"],
    "evalseg_glove_primitives_on_prism": ["evaluate-segmentation", "{prims.json}", "{glove.h5}"],
    "replay_fps_zero": ["replay", "{demo.h5}", "--out", "out/x.mp4", "--fps", "0"],
    "replay_width_negative": ["replay", "{demo.h5}", "--out", "out/x.mp4", "--width", "-5"],
    "replay_out_is_log": ["replay", "{demo.h5}", "--out", "{demo.h5}", "--force"],
    "replay_default_out_is_input": ["replay", "{prims_t.json}"],
    "render_width_huge": ["render", "allegro_right", "--out", "out/x.png", "--width", "100000"],
    "render_width_zero": ["render", "allegro_right", "--out", "out/x.png", "--width", "0"],
    "render_unknown_posture": ["render", "allegro_right", "--out", "out/x.png", "--posture", "dab"],
    "render_unknown_camera": ["render", "allegro_right", "--out", "out/x.png", "--camera", "drone"],
    "render_out_is_robot": ["render", "{robot.toml}", "--out", "{robot.toml}", "--force"],
    "render_demo_log": ["render", "{demo.h5}", "--out", "out/x.png"],
    "grasp_forces_facets_two": ["grasp-forces", "allegro_right", "--facets", "2"],
    "grasp_forces_mu_zero": ["grasp-forces", "allegro_right", "--mu", "0"],
    "grasp_forces_mass_negative": ["grasp-forces", "allegro_right", "--mass", "-1"],
    "grasp_forces_f_min_above_f_max": ["grasp-forces", "allegro_right", "--f-min", "5", "--f-max", "1"],
    "grasp_forces_f_min_nan": ["grasp-forces", "allegro_right", "--f-min", "nan"],
    "grasp_forces_unknown_solver": ["grasp-forces", "allegro_right", "--solver", "nope"],
    "grasp_forces_out_is_robot": ["grasp-forces", "{robot.toml}", "--out", "{robot.toml}", "--force"],
    "robots_unknown": ["robots", "no_such_robot"],
    "synth_unknown_task": ["synth", "dance", "-o", "out/s.h5"],
    "synth_duration_scale_huge": ["synth", "screw", "-o", "out/s.h5", "--duration-scale", "1e9"],
    "synth_duration_scale_negative": ["synth", "screw", "-o", "out/s.h5", "--duration-scale", "-1"],
    "synth_repeats_zero": ["synth", "screw", "-o", "out/s.h5", "--repeats", "0"],
    "synth_repeats_huge": ["synth", "screw", "-o", "out/s.h5", "--repeats", "1000000000"],
    "synth_out_is_dir": ["synth", "screw", "-o", "out"],
    "layout_unknown": ["layout", "dodecahedron"],
    "layout_out_is_input": ["layout", "{layout.json}", "-o", "{layout.json}", "--force"],
    "import_csv_out_is_csv": ["import", "csv", "{demo.csv}", "--layout", "prism", "-o", "{demo.csv}", "--force"],
    "import_csv_out_is_layout": [
        "import",
        "csv",
        "{demo.csv}",
        "--layout",
        "{layout.json}",
        "-o",
        "{layout.json}",
        "--force",
    ],
    "import_csv_glove_layout": ["import", "csv", "{demo.csv}", "--layout", "glove", "-o", "out/d.h5"],
    "import_csv_label_and_column": ["import", "csv", "{demo.csv}", "--layout", "prism", "-o", "d.h5", "--label", ""],
    "import_tekscan_out_is_input": ["import", "tekscan", "{tek.csv}", "-o", "{tek.csv}", "--force"],
    "import_tekscan_missing": ["import", "tekscan", "missing.csv", "-o", "out/d.h5"],
    "batch_workers_zero": ["batch", "{spec.toml}", "--out", "out/b", "--workers", "0", "--quiet"],
    "batch_out_is_spec": ["batch", "{spec.toml}", "--out", "{spec.toml}", "--quiet"],
    "info_missing": ["info", "missing.h5"],
    "info_directory": ["info", "out"],
}


@pytest.mark.parametrize("name", list(ARG_CASES))
def test_hostile_arguments(bases, tmp_path, name):
    _prepare(bases, tmp_path)
    if name == "run_out_holds_input":
        (tmp_path / "out" / "run").mkdir()
        shutil.copy(tmp_path / "demo.h5", tmp_path / "out" / "run" / "exec.h5")
    run_hostile(_argv(ARG_CASES[name], tmp_path, ""), tmp_path)


def test_symlinked_and_hard_linked_outputs_are_refused(bases, tmp_path):
    """An output that is an input through a symlink, a hard link or a `..` path is refused, --force or not."""
    _prepare(bases, tmp_path)
    os.link(tmp_path / "targets.json", tmp_path / "hard.json")
    os.symlink(tmp_path / "prims_t.json", tmp_path / "sym.json")
    for argv in (
        ["execute", "sym.json", "-o", "prims_t.json", "--force"],
        ["execute", "prims_t.json", "--targets", "targets.json", "-o", "hard.json", "--force"],
        ["targets", "prims.json", "--robot", "allegro_right", "-o", "out/../prims.json", "--force"],
        ["segment", "demo.h5", "-o", str(tmp_path / "out" / ".." / "demo.h5"), "--force"],
    ):
        line = run_hostile(argv, tmp_path)
        assert "never overwritten" in line


def test_subprocess_runs_give_one_line_and_exit_2(bases, tmp_path):
    """A few real `pbd` processes: the exit status and stderr a shell script sees."""
    _prepare(bases, tmp_path)
    (tmp_path / "deep.json").write_text(DEEP)
    shutil.copy(tmp_path / "demo.h5", tmp_path / "big.h5")
    _huge("readings", (10**10, 60))(tmp_path / "big.h5")
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    for argv in (
        ["targets", "deep.json", "--robot", "allegro_right", "-o", "t.json"],
        ["info", "big.h5"],
        ["execute", "prims_t.json", "-o", "targets.json", "--targets", "targets.json", "--force"],
    ):
        before = {p.name: _digest(p) for p in tmp_path.iterdir()}
        proc = subprocess.run(
            [sys.executable, "-m", "pbd.cli", *argv], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120
        )
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert proc.returncode == 2, (argv, proc.returncode, proc.stderr)
        assert len(lines) == 1 and lines[0].startswith("pbd: error: "), (argv, proc.stderr)
        assert {p.name: _digest(p) for p in tmp_path.iterdir()} == before, argv


def test_corpus_size():
    """The corpus is hundreds of cases, and every format has its share."""
    per_format = {fmt: sum(c[0] == fmt for c in JSON_CASES) for fmt in JSON_FORMATS}
    per_format.update(hdf5=len(H5_CASES), robot=len(ROBOT_CASES), spec=len(SPEC_CASES))
    per_format.update(csv=len(CSV_CASES), tekscan=len(TEK_CASES), options=len(ARG_CASES))
    assert sum(per_format.values()) >= 800
    assert min(per_format.values()) >= 25, per_format
