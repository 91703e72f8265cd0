"""underfoot.recipes against the command-line tool (docs/python.md).

The binding's evaluation, in one call (evaluate) and in its two phases (discover_runs, extract_run,
pickled parts, evaluate_extracted), must give the CLI's --json numbers exactly on the real data
(skipped without ../shared/data); only timing fields may differ. Errors keep the C++ messages.
"""

import csv
import json
import math
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

import underfoot
from underfoot import recipes

TIMING_KEYS = {"timing", "fit_seconds"}


def without_timing(value):
    """The evaluation dict without its timing fields (everything else is compared exactly)."""
    if isinstance(value, dict):
        return {k: without_timing(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [without_timing(v) for v in value]
    return value


def first_difference(a, b, path="$"):
    """Where two JSON values first differ (for a readable assertion message)."""
    if type(a) is not type(b):
        return f"{path}: {a!r} != {b!r}"
    if isinstance(a, dict):
        if a.keys() != b.keys():
            return f"{path}: keys {sorted(a.keys() ^ b.keys())} differ"
        for k in a:
            d = first_difference(a[k], b[k], f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = first_difference(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{path}: {a!r} != {b!r}"


def assert_same_numbers(got, want):
    got, want = without_timing(got), without_timing(want)
    assert got == want, first_difference(got, want)


def run_cli(cli, *args):
    return subprocess.run([str(cli), "-q", *map(str, args)], capture_output=True, text=True)


def cli_evaluate(cli, tmp_path_factory, recipe, data, *extra):
    out = tmp_path_factory.mktemp("cli") / "result.json"
    r = run_cli(cli, "evaluate", "--recipe", recipe, "--data", data, "--quick", "--json", out, "--html", "", *extra)
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def boreal_cli(cli, tmp_path_factory, boreal):
    return cli_evaluate(cli, tmp_path_factory, *boreal)


# ---- the recipe and its runs


def test_load_recipe_summary(source_dir):
    r = recipes.load_recipe(source_dir / "recipes" / "borealtc.toml")  # a pathlib.Path works as well as a str
    assert r["name"] == "borealtc"
    assert r["classes"] == ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"]
    assert [s["name"] for s in r["streams"]] == ["wheel", "imu"]
    assert [s["required"] for s in r["streams"]] == [True, False]
    assert r["streams"][0]["rate_hz"] is None  # "measure"
    assert list(r["derived"]) == ["powerL", "powerR", "cpsL", "cpsR", "speed", "slip"]
    assert r["clock_rate_hz"] == 100 and r["window_samples"] == 170 and r["hop_samples"] == 10
    assert r["segments"] == "windows"
    assert r["model"]["type"] == "random_forest" and r["model"]["params"]["num_trees"] == 100
    assert r["smoothing"] == {"type": "hmm", "switch_probability": 0.002}
    assert r["evaluation"]["protocols"] == ["a", "b"] and r["evaluation"]["mixed"]["folder"] == "MIXED"
    names = r["feature_names"]
    assert len(names) == len(set(names)) and "curL.mean" in names and "corr.ax.ay" in names
    # The required view: only the features of the wheel stream (no IMU channel, no slip).
    assert set(r["view_features"]["required"]) < set(r["view_features"]["full"]) == set(names)
    assert not any(n.startswith(("wx", "ax", "slip", "corr.")) for n in r["view_features"]["required"])
    assert len(r["fingerprint"]) == 8


@pytest.mark.heavy  # BorealTC through the CLI and the bindings (release preset)
def test_discover_runs_are_the_cli_runs_in_order(boreal, boreal_cli):
    runs = recipes.discover_runs(*boreal)
    assert [r.name for r in runs] == [r["name"] for r in boreal_cli["runs"]]
    classes = boreal_cli["classes"]
    assert [classes[r.label] for r in runs] == [r["class"] for r in boreal_cli["runs"]]
    first = runs[0]
    assert first.files[0] == os.path.join(first.folder, f"pro_{first.id}.csv")  # relative to the data folder
    assert pickle.loads(pickle.dumps(runs)) == runs


# ---- (a) the same numbers as the CLI


@pytest.mark.heavy  # BorealTC through the CLI and the bindings (release preset)
def test_evaluate_equals_cli_borealtc(boreal, boreal_cli):
    stages = set()
    got = recipes.evaluate(*boreal, quick=True, progress=lambda stage, done, total: stages.add(stage))
    assert_same_numbers(got, boreal_cli)
    assert got["views"]["full"]["protocols"]["b"]["confusion"] == boreal_cli["views"]["full"]["protocols"]["b"]["confusion"]
    assert {"read runs and features", "CV full (a)", "CV full (b)", "CV required (b)"} <= stages


@pytest.mark.heavy  # BorealTC through the CLI and the bindings (release preset)
def test_extracted_parts_pickled_equal_cli_borealtc(boreal, boreal_cli):
    runs = recipes.discover_runs(*boreal)
    parts = [recipes.extract_run(*boreal, run) for run in runs]  # one call per run, as a Dask task makes it
    assert [p.windows for p in parts] == [r["windows"] for r in boreal_cli["runs"]]
    copies = pickle.loads(pickle.dumps(parts, protocol=pickle.HIGHEST_PROTOCOL))
    assert all(np.array_equal(a.features, b.features, equal_nan=True) for a, b in zip(parts, copies))
    assert_same_numbers(recipes.evaluate_extracted(*boreal, copies, quick=True), boreal_cli)


def test_hapmat_evaluate_and_parts_equal_cli(cli, tmp_path_factory, hapmat):
    want = cli_evaluate(cli, tmp_path_factory, *hapmat)
    assert_same_numbers(recipes.evaluate(*hapmat, quick=True), want)
    parts = [recipes.extract_run(*hapmat, run) for run in recipes.discover_runs(*hapmat)]
    assert_same_numbers(recipes.evaluate_extracted(*hapmat, parts, quick=True, threads=1), want)


def test_windows_equal_the_cli_exported_windows(cli, tmp_path, hapmat):
    """windows(view='all') holds the CLI's --export-windows rows to the bit (17 significant digits)."""
    csv_path = tmp_path / "windows.csv"
    r = run_cli(cli, "evaluate", "--recipe", hapmat[0], "--data", hapmat[1], "--quick", "--json", "", "--html", "",
                "--export-windows", csv_path)
    assert r.returncode == 0, r.stderr
    with open(csv_path, newline="") as f:
        rows = list(csv.reader(f))
    header, rows = rows[0], rows[1:]
    w = recipes.windows(*hapmat, view="all")
    assert w["feature_names"] == header[10:]
    assert w["X"].shape == (len(rows), len(header) - 10)
    want = np.array([[float(v) if v else math.nan for v in row[10:]] for row in rows])
    assert np.array_equal(w["X"], want, equal_nan=True)
    assert [w["runs"][g] for g in w["groups"]] == [row[0] for row in rows]
    assert [w["classes"][c] for c in w["y"]] == [row[1] for row in rows]
    assert w["partitions"].tolist() == [int(row[2]) for row in rows]
    assert w["start_s"].tolist() == [float(row[3]) for row in rows]
    assert w["end_s"].tolist() == [float(row[4]) for row in rows]


@pytest.mark.heavy  # BorealTC through the CLI and the bindings (release preset)
def test_windows_full_view_of_borealtc(boreal, boreal_cli):
    parts = [recipes.extract_run(*boreal, run) for run in recipes.discover_runs(*boreal)[:12]]
    w = recipes.windows(*boreal, parts=parts)
    full = boreal_cli["views"]["full"]
    assert w["X"].shape[1] == full["features"] and w["X"].dtype == np.float64 and w["X"].flags.c_contiguous
    assert not np.isnan(w["X"]).any()
    assert set(np.unique(w["groups"])) <= set(range(12))
    assert all(w["runs"][g] in full["runs"] for g in np.unique(w["groups"]))
    everything = recipes.windows(*boreal, parts=parts, view="all")
    assert everything["X"].shape[0] == sum(p.windows for p in parts)


# ---- (c) errors keep the C++ messages


def test_missing_recipe_is_a_recipe_error(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(underfoot.RecipeError, match="nope.toml: cannot open: No such file or directory"):
        recipes.load_recipe(missing)
    with pytest.raises(underfoot.RecipeError, match="cannot open: No such file or directory"):
        recipes.evaluate(missing, tmp_path)


def test_unknown_key_is_the_recipes_message(cli, tmp_path, source_dir, shared_data):
    text = (source_dir / "recipes" / "hapmat.toml").read_text().splitlines()
    body = [line for line in text if not line.startswith(("# underfoot-checksum", "sealed ="))]
    i = body.index("[windows]")
    body.insert(i + 1, "lenght_s = 1.0")
    bad = tmp_path / "bad.toml"
    bad.write_text("\n".join(body) + "\n")
    r = run_cli(cli, "evaluate", "--recipe", bad, "--data", shared_data / "hapmat_imu_texture", "--json", "", "--html", "")
    assert r.returncode != 0
    message = r.stderr.strip().removeprefix("underfoot: error: ")
    assert f"{bad}:{i + 2}:" in message and "lenght_s" in message
    for call in (lambda: recipes.load_recipe(bad), lambda: recipes.evaluate(bad, shared_data / "hapmat_imu_texture"),
                 lambda: recipes.discover_runs(bad, shared_data / "hapmat_imu_texture")):
        with pytest.raises(underfoot.RecipeError) as e:
            call()
        assert str(e.value) == message
        assert isinstance(e.value, ValueError)


def test_data_and_part_errors(hapmat, boreal, tmp_path):
    with pytest.raises(recipes.DataError, match="not a directory"):
        recipes.discover_runs(hapmat[0], tmp_path / "nothing")
    parts = [recipes.extract_run(*hapmat, run) for run in recipes.discover_runs(*hapmat)]
    # Fixed windows: every segment is one window long.
    assert set(parts[0].lengths.tolist()) == {recipes.load_recipe(hapmat[0])["window_samples"]}
    with pytest.raises(ValueError, match=r"extracted run .*Leather.*: comes after .*Metal.*order of DiscoverRuns"):
        recipes.evaluate_extracted(*hapmat, [parts[0], parts[2], parts[1]])
    with pytest.raises(ValueError, match="repeats"):
        recipes.evaluate_extracted(*hapmat, [parts[0], parts[0]])
    with pytest.raises(ValueError, match="extracted with other extraction settings"):
        recipes.evaluate_extracted(*boreal, parts)
    with pytest.raises(ValueError, match="no extracted runs"):
        recipes.evaluate_extracted(*hapmat, [])
    with pytest.raises(TypeError, match="ExtractedRun"):
        recipes.evaluate_extracted(*hapmat, [parts[0], "Fabric/1"])
    with pytest.raises(ValueError, match="view"):
        recipes.windows(*hapmat, parts=parts, view="some")
    # A part damaged on the way (here: one window label too many, so the features no longer fit) is refused when unpickled.
    version, run, meta, features, labels, *rest = parts[0].__getstate__()
    damaged = recipes.ExtractedRun.__new__(recipes.ExtractedRun)
    with pytest.raises(ValueError, match="ExtractedRun: the pickled features has"):
        damaged.__setstate__((version, run, meta, features, np.append(labels, 0), *rest))
    assert parts[0].run != "Fabric/1" and parts[0].run == recipes.discover_runs(*hapmat)[0]


@pytest.fixture(scope="module")
def walks(cli, tmp_path_factory, source_dir):
    """(recipe, data folder): the shipped foot-force preset and simulated walks in its layout
    (`simulate foot_force --dataset`: a folder per surface, a file per walk)."""
    root = tmp_path_factory.mktemp("walks")
    r = run_cli(cli, "simulate", "foot_force", "--dataset", root, "--seed", "5", "--train-strides", "16",
                "--test-strides", "12")
    assert r.returncode == 0, r.stderr
    return str(source_dir / "recipes" / "foot_force_strides.toml"), str(root)


def test_foot_force_preset_equals_the_cli(cli, tmp_path_factory, walks):
    """The foot-force preset, a strides recipe ([segments]) with descriptor curves: the bindings give the
    CLI's numbers, each extracted segment is one stride (lengths vary, within min_s..max_s = 1.9..7.6 s),
    and pickled parts evaluate the same."""
    want = cli_evaluate(cli, tmp_path_factory, *walks)
    assert want["segments"] == "strides"
    assert_same_numbers(recipes.evaluate(*walks, quick=True), want)
    summary = recipes.load_recipe(walks[0])
    assert summary["segments"] == "strides"
    runs = recipes.discover_runs(*walks)
    assert len(runs) == 10  # 5 surfaces x 2 walks
    parts = [recipes.extract_run(*walks, run) for run in runs]
    lengths = np.concatenate([p.lengths for p in parts])
    assert lengths.min() >= 1.9 * 20 and lengths.max() <= 7.6 * 20
    assert len(set(lengths.tolist())) > 3  # strides, not a fixed grid
    copies = pickle.loads(pickle.dumps(parts, protocol=pickle.HIGHEST_PROTOCOL))
    assert all(np.array_equal(a.lengths, b.lengths) for a, b in zip(parts, copies))
    assert_same_numbers(recipes.evaluate_extracted(*walks, copies, quick=True, threads=1), want)
    w = recipes.windows(*walks, view="all")
    assert len(w["feature_names"]) == 160  # 2 feet x 4 descriptors x 20 points
    assert "left.rms_curve_0" in w["feature_names"] and "right.wl_curve_19" in w["feature_names"]


def test_a_bad_data_file_names_the_file_and_line(hapmat, tmp_path):
    for name in os.listdir(hapmat[1]):
        if name.endswith(".csv"):
            (tmp_path / name).write_bytes((open(os.path.join(hapmat[1], name), "rb")).read())
    target = tmp_path / "Metal_1.csv"
    lines = target.read_text().splitlines()
    fields = lines[5].split(",")
    fields[1] = "oops"
    lines[5] = ",".join(fields)
    target.write_text("\n".join(lines) + "\n")
    run = next(r for r in recipes.discover_runs(hapmat[0], tmp_path) if r.name.startswith("Metal"))
    with pytest.raises(recipes.DataError, match=rf"{target}:6"):
        recipes.extract_run(hapmat[0], tmp_path, run)


def test_progress_errors_propagate(hapmat):
    class Stop(Exception):
        pass

    def progress(stage, done, total):
        raise Stop(stage)

    with pytest.raises(Stop):
        recipes.evaluate(*hapmat, quick=True, progress=progress)
    with pytest.raises(TypeError, match="progress"):
        recipes.evaluate(*hapmat, quick=True, progress=3)


def test_docstrings():
    for name in ("load_recipe", "discover_runs", "extract_run", "evaluate_extracted", "evaluate", "windows", "Run",
                 "ExtractedRun"):
        assert getattr(recipes, name).__doc__, name
    assert recipes.__doc__


# ---- the notebook example


@pytest.mark.heavy  # BorealTC through the CLI and the bindings (release preset)
def test_borealtc_notebook_runs(source_dir, shared_data, tmp_path):
    png = tmp_path / "confusion.png"
    package_dir = os.path.dirname(os.path.dirname(os.path.abspath(underfoot.__file__)))  # this build's python/
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=os.pathsep.join([package_dir, os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, str(source_dir / "docs" / "examples" / "borealtc_notebook.py"), str(png)],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert "accuracy" in r.stdout
