"""underfoot.RecipeModel and underfoot.RecipeStream against the command-line tool (docs/python.md).

On the real BorealTC recordings (skipped without ../shared/data), with --quick training (a few
seconds in a Debug build): a model trained from Python is the model `underfoot train --recipe`
writes (the same payload); it saves and loads back; predict_run gives `underfoot predict --json`'s
dict number for number (the mixed run, by folder and by stream files); the stream object fed the
samples of a run gives the JSON lines `underfoot stream` prints, every number equal (only the
measured latency_us differs), and its counters are the CLI's health counters. Bad input is refused
with clear messages; NaN samples are dropped and counted, as in the CLI.
"""

import csv
import json
import math
import pickle
import subprocess

import numpy as np
import pytest

import underfoot

WHEEL = ("curL", "curR", "velL", "velR")
IMU = ("wx", "wy", "wz", "ax", "ay", "az")


def run_cli(cli, *args):
    r = subprocess.run([str(cli), "-q", *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, f"underfoot {' '.join(map(str, args))}: {r.stderr}"
    return r


def payload(path):
    """The JSON payload of a model file (after its one-line header)."""
    text = path.read_text()
    return json.loads(text[text.index("\n") + 1:])


def read_samples(path, channels):
    """(times, rows) of a recording CSV, columns by header name, parsed as the CLI parses them
    (Python's float() and strtod both round correctly)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    ti = header.index("time")
    ci = [header.index(c) for c in channels]
    times = [float(r[ti]) for r in rows[1:] if r]
    values = [[float(r[i]) for i in ci] for r in rows[1:] if r]
    return times, values


def without_latency(records):
    return [{k: v for k, v in r.items() if k != "latency_us"} for r in records]


def replay(stream, inputs):
    """The samples of `inputs` ({stream: (times, values)}, in the CLI's --input order) pushed in time
    order, ties to the earlier input, as `underfoot stream` merges replayed files; each stream ended
    after its last sample, then finish(). Returns every record."""
    records = []
    cursor = {name: 0 for name in inputs}
    while True:
        best = None
        for name, (times, _) in inputs.items():
            i = cursor[name]
            if i < len(times) and (best is None or times[i] < inputs[best][0][cursor[best]]):
                best = name
        if best is None:
            break
        i = cursor[best]
        records += stream.push(best, inputs[best][0][i], inputs[best][1][i])
        cursor[best] += 1
        if cursor[best] == len(inputs[best][0]):
            records += stream.end_stream(best)
    records += stream.finish()
    return records


@pytest.fixture(scope="module")
def trained(boreal):
    recipe, data = boreal
    return underfoot.RecipeModel.train(recipe, data, quick=True)


@pytest.fixture(scope="module")
def saved(trained, tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "boreal.model"
    trained.save(path)
    return path


@pytest.fixture(scope="module")
def ice02(shared_data):
    folder = shared_data / "borealtc_husky" / "ICE"
    return folder / "pro_02.csv", folder / "imu_02.csv"


def test_train_is_the_cli_model(trained, saved, boreal, cli, tmp_path):
    """RecipeModel.train + save writes the payload `underfoot train --recipe --quick` writes."""
    recipe, data = boreal
    cli_model = tmp_path / "cli.model"
    run_cli(cli, "train", "--recipe", recipe, "--data", data, "--quick", "-o", cli_model)
    assert payload(saved) == payload(cli_model)
    assert saved.read_bytes() == cli_model.read_bytes()


def test_properties(trained, boreal):
    recipe_path, _ = boreal
    summary = underfoot.recipes.load_recipe(recipe_path)
    assert trained.classes == ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"]
    assert trained.feature_names == summary["feature_names"]
    assert list(trained.views) == ["full", "required"]
    assert trained.views["full"]["feature_names"] == summary["view_features"]["full"]
    assert trained.views["required"]["feature_names"] == summary["view_features"]["required"]
    assert trained.views["full"]["streams"] == ["wheel", "imu"]
    assert trained.views["required"]["streams"] == ["wheel"]
    assert trained.views["full"]["classifier"] == "random_forest"
    assert math.isclose(sum(trained.views["full"]["priors"]), 1.0)
    with open(recipe_path) as f:
        assert trained.recipe_text == f.read()
    assert trained.recipe["name"] == "borealtc" and trained.name == "borealtc"
    assert [s["name"] for s in trained.streams] == ["wheel", "imu"]
    assert trained.streams[1]["channels"] == list(IMU)
    assert trained.runs == 71 and trained.model_description.startswith("random forest, 20 trees")
    assert "borealtc" in repr(trained)


def test_save_load_and_pickle(trained, saved, shared_data):
    mixed = shared_data / "borealtc_husky" / "MIXED"
    want = trained.predict_run(mixed)
    for back in (underfoot.load(saved), underfoot.RecipeModel.load(str(saved)), pickle.loads(pickle.dumps(trained))):
        assert isinstance(back, underfoot.RecipeModel)
        assert back.classes == trained.classes and back.recipe_text == trained.recipe_text
        assert back.views == trained.views
        assert back.predict_run(mixed) == want


def test_predict_run_is_the_cli_json(trained, saved, shared_data, cli, tmp_path):
    """predict_run on the mixed run (per-sample truth) equals `underfoot predict --json`, number for number."""
    mixed = shared_data / "borealtc_husky" / "MIXED"
    out = tmp_path / "mixed.json"
    run_cli(cli, "predict", "-m", saved, "-i", mixed, "--json", out)
    want = json.loads(out.read_text())
    got = trained.predict_run(mixed)
    assert got == want
    assert got["type"] == "recipe_prediction" and got["windows_classified"] == len(got["windows"]) > 100
    assert got["labelled_windows"] > 0 and got["accuracy"] is not None
    w = got["windows"][0]
    assert set(w) == {"window", "start_s", "end_s", "view", "label", "probabilities", "smoothed_label", "smoothed",
                      "p_value", "unknown", "truth"}
    # The unknown score (docs/open_set.md): a p-value per window, flagged exactly below the view's alpha.
    alpha = trained.views[w["view"]]["unknown"]["alpha"]
    assert all(0 < x["p_value"] <= 1 and x["unknown"] == (x["p_value"] < alpha) for x in got["windows"])
    assert w["view"] == "required"  # the mixed run has no IMU
    # the same run given as stream files (-i wheel=FILE), and the CSV
    assert trained.predict_run({"wheel": mixed / "pro_00.csv", "imu": None})["windows"] == want["windows"]
    csv_out = tmp_path / "mixed.csv"
    run_cli(cli, "predict", "-m", saved, "-i", mixed, "--csv", csv_out)
    assert trained.prediction_csv(mixed) == csv_out.read_text()


def test_predict_run_with_both_streams_and_run_id(trained, saved, shared_data, cli, tmp_path, ice02):
    ice = shared_data / "borealtc_husky" / "ICE"
    out = tmp_path / "ice02.json"
    run_cli(cli, "predict", "-m", saved, "-i", ice, "--run", "02", "--json", out)
    want = json.loads(out.read_text())
    assert trained.predict_run(ice, run="02") == want
    wheel, imu = ice02
    by_files = trained.predict_run({"wheel": wheel, "imu": str(imu)})
    assert by_files["windows"] == want["windows"]
    # the IMU ends 0.45 s before the wheel stream: the last windows fall back to the required view
    assert {w["view"] for w in want["windows"]} == {"full", "required"} and want["windows"][-1]["view"] == "required"
    assert all(w["truth"] == "ICE" for w in want["windows"])


def test_predict_run_errors(trained, shared_data, tmp_path):
    ice = shared_data / "borealtc_husky" / "ICE"
    with pytest.raises(underfoot.DataError, match=r"runs here \(.*\): give one with run=ID"):
        trained.predict_run(ice)
    with pytest.raises(underfoot.DataError, match="no run 99 of the recipe's streams here"):
        trained.predict_run(ice, run="99")
    with pytest.raises(underfoot.DataError, match="no run of the recipe's streams here"):
        trained.predict_run(tmp_path)
    with pytest.raises(underfoot.DataError, match=r'no stream "gps" in the model\'s recipe \(streams: wheel, imu\)'):
        trained.predict_run({"wheel": ice / "pro_02.csv", "gps": ice / "imu_02.csv"})
    with pytest.raises(underfoot.DataError, match="no file for the required stream wheel"):
        trained.predict_run({"imu": ice / "imu_02.csv"})
    with pytest.raises(ValueError, match="run= goes with a run folder"):
        trained.predict_run({"wheel": ice / "pro_02.csv"}, run="02")


def test_save_refuses_to_replace_an_input(trained, boreal):
    recipe, _ = boreal
    with pytest.raises(underfoot.OutputFileError):
        trained.save(recipe)
    assert isinstance(underfoot.OutputFileError("x"), OSError)


def test_stream_is_the_cli_stream(trained, saved, cli, tmp_path, ice02):
    """The stream object fed ICE/02 (wheel + IMU) gives the JSON lines of `underfoot stream`: the same
    records, every number equal (17 significant digits round-trip), and the CLI's health counters."""
    wheel, imu = ice02
    health = tmp_path / "health.json"
    r = run_cli(cli, "stream", "-m", saved, "--input", f"wheel={wheel}", "--input", f"imu={imu}", "--health", health)
    want = [json.loads(line) for line in r.stdout.splitlines() if line.strip()]
    assert len(want) > 100
    stream = trained.stream()
    got = replay(stream, {"wheel": read_samples(wheel, WHEEL), "imu": read_samples(imu, IMU)})
    assert without_latency(got) == without_latency(want)
    assert all(isinstance(g["latency_us"], float) for g in got if "window" in g)
    assert {g["view"] for g in got if "window" in g} == {"full", "required"}
    # the counters are the CLI's health report's
    h = json.loads(health.read_text())["recognizer"]
    c = stream.counters
    for key in ("clock_samples", "windows", "skipped_invalid", "clock_resets", "view_windows"):
        assert c[key] == h[key], key
    for s in h["streams"]:
        mine = c["streams"][s["name"]]
        for key in ("samples", "non_finite", "not_increasing", "duplicate", "overflow_dropped", "after_end", "silences", "silent",
                    "started", "optional_timeout_s"):
            assert mine[key] == s[key], (s["name"], key)
    # live = batch: the windows are predict_run's
    batch = trained.predict_run({"wheel": wheel, "imu": imu})["windows"]
    live = [g for g in got if "window" in g]
    assert [(g["window"], g["time_s"], g["probabilities"], g["smoothed"]) for g in live] == \
        [(b["window"], b["end_s"], b["probabilities"], b["smoothed"]) for b in batch]


def test_stream_notices_are_the_cli_notices(trained, saved, cli, tmp_path, ice02):
    """An IMU silent for 5 s in the middle: the stream_silent / stream_back records and the windows
    around them (required view while it is silent) are the CLI's."""
    wheel, imu = ice02
    lines = imu.read_text().splitlines(keepends=True)
    gappy = tmp_path / "imu_gap.csv"
    gappy.write_text(lines[0] + "".join(line for line in lines[1:] if not 20.0 < float(line.split(",")[0]) < 25.0))
    r = run_cli(cli, "stream", "-m", saved, "--input", f"wheel={wheel}", "--input", f"imu={gappy}")
    want = [json.loads(line) for line in r.stdout.splitlines() if line.strip()]
    got = replay(trained.stream(), {"wheel": read_samples(wheel, WHEEL), "imu": read_samples(gappy, IMU)})
    assert without_latency(got) == without_latency(want)
    events = [g["event"] for g in got if "event" in g]
    assert events == ["stream_silent", "stream_back"]
    silent = next(g for g in got if g.get("event") == "stream_silent")
    assert silent["stream"] == "imu" and silent["view"] == "required" and 19.9 < silent["last_sample_s"] <= 20.0


def test_stream_of_a_loaded_model_and_push_many(saved, ice02):
    """A stream from underfoot.RecipeStream(loaded model) and push_many give the same records."""
    wheel, imu = ice02
    model = underfoot.load(saved)
    one = underfoot.RecipeStream(model)
    many = model.stream()
    w, i = read_samples(wheel, WHEEL), read_samples(imu, IMU)
    a = replay(one, {"wheel": w, "imu": i})
    del model  # the stream keeps its model
    b = many.push_many("imu", np.array(i[0]), np.array(i[1]))
    b += many.end_stream("imu")
    b += many.push_many("wheel", np.array(w[0]), np.array(w[1]))
    b += many.finish()
    assert without_latency(a) == without_latency(b)
    assert many.model.classes == one.model.classes


def test_stream_bad_input_and_counters(trained):
    s = trained.stream()
    assert s.last_verdict is None
    with pytest.raises(ValueError, match=r'push: "gps" is not a stream of the model\'s recipe \(streams: wheel, imu\)'):
        s.push("gps", 0.0, [1.0])
    with pytest.raises(ValueError, match=r"push: stream wheel has 4 channels \(curL, curR, velL, velR\), got values of shape \(3,\)"):
        s.push("wheel", 0.0, [1.0, 2.0, 3.0])
    with pytest.raises(TypeError, match="push: values of stream wheel: expected 4 numbers"):
        s.push("wheel", 0.0, ["a", "b", "c", "d"])
    with pytest.raises(ValueError, match="push: stream wheel: channel velR is missing"):
        s.push("wheel", 0.0, {"curL": 1.0, "curR": 1.0, "velL": 0.0})
    with pytest.raises(ValueError, match="push: stream wheel has no channel 'speed'"):
        s.push("wheel", 0.0, {"curL": 1.0, "curR": 1.0, "velL": 0.0, "velR": 0.0, "speed": 1.0})
    with pytest.raises(ValueError, match=r"end_stream: \"x\" is not a stream"):
        s.end_stream("x")
    with pytest.raises(ValueError, match="push_many: values must be a 2-D array of samples x 6 channels of stream imu"):
        s.push_many("imu", np.zeros(3), np.zeros((3, 4)))
    with pytest.raises(ValueError, match="optional_timeout_s: -1 must be a finite number >= 0"):
        trained.stream(optional_timeout_s=-1.0)
    # NaN in a value or the time: dropped and counted (the recognizer's rule), not an error
    assert s.push("wheel", 0.0, [1.0, math.nan, 0.0, 0.0]) == []
    assert s.last_verdict == "non_finite"
    assert s.push("wheel", math.nan, [1.0, 1.0, 0.0, 0.0]) == []
    assert s.push("wheel", 0.0, {"curL": 1.0, "curR": 1.0, "velL": 0.0, "velR": 0.0}) == []
    assert s.last_verdict == "accepted"
    s.push("wheel", 0.0, [1.0, 1.0, 0.0, 0.0])
    assert s.last_verdict == "duplicate"
    s.push("wheel", -0.5, [1.0, 1.0, 0.0, 0.0])
    assert s.last_verdict == "not_increasing"
    c = s.counters["streams"]["wheel"]
    assert (c["samples"], c["non_finite"], c["duplicate"], c["not_increasing"], c["dropped"]) == (1, 2, 1, 1, 4)
    assert c["first_s"] == 0.0 and c["started"] and not c["ended"]
    assert s.counters["streams"]["imu"]["first_s"] is None
    s.finish()
    s.push("wheel", 1.0, [1.0, 1.0, 0.0, 0.0])
    assert s.last_verdict == "after_end" and s.counters["streams"]["wheel"]["after_end"] == 1


def test_train_errors(boreal, tmp_path):
    recipe, data = boreal
    with pytest.raises(underfoot.DataError):
        underfoot.RecipeModel.train(recipe, tmp_path / "nowhere", quick=True)
    with pytest.raises(ValueError, match="threads: 0 is out of range"):
        underfoot.RecipeModel.train(recipe, data, threads=0)
    with pytest.raises(ValueError, match="not one of full, required, both"):
        underfoot.RecipeModel.train(recipe, data, view="half", quick=True)
    bad = tmp_path / "bad.toml"
    bad.write_text("recipe_version = 1\nname = 'x'\n")
    with pytest.raises(underfoot.RecipeError):
        underfoot.RecipeModel.train(bad, data)


def test_load_refuses_other_kinds(tmp_path):
    not_a_model = tmp_path / "x.model"
    not_a_model.write_text("hello\n")
    with pytest.raises(underfoot.ModelFileError, match="not an Underfoot model file"):
        underfoot.load(not_a_model)
    body = "{}"
    other = tmp_path / "ff.model"
    other.write_text(f"UNDERFOOT-MODEL 1 foot_force {len(body)} 00000000\n{body}")
    with pytest.raises(underfoot.ModelFileError, match="a 'foot_force' model; underfoot.load reads 'recipe_model' and 'classifier'"):
        underfoot.load(other)
