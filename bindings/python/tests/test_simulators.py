"""underfoot.sim: the seeded simulators, and parity with `underfoot simulate <setup>` (docs/python.md).

For the three setups the CLI simulates, the Python result for a seed and settings is compared with
the file the CLI writes for the same seed and settings: exactly where the CLI writes the shortest
round-trip representation (impact-pad and wheel-energy frames), to the printed digits elsewhere.
The skin simulator has no CLI command; its tests check the layout, determinism and physics.
"""

import subprocess

import numpy as np
import pytest

from underfoot import sim


def run_cli(cli, *args):
    result = subprocess.run([str(cli), "-q", *map(str, args)], capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, f"underfoot {' '.join(map(str, args))} failed:\n{result.stdout}\n{result.stderr}"
    return result


def data_lines(path):
    with open(path) as f:
        return [line.rstrip("\n") for line in f if not line.startswith("#")]


# ---- foot_force


def test_foot_force_equals_cli(cli, tmp_path):
    out = tmp_path / "walk.csv"
    run_cli(cli, "simulate", "foot_force", "-o", out, "--seed", 7, "--train-strides", 6, "--test-strides", 4)
    rec = sim.foot_force(seed=7, train_strides=6, test_strides=4)
    lines = data_lines(out)
    assert lines[0] == "time_s,left,right,label,trial"
    rows = [line.split(",") for line in lines[1:]]
    assert len(rows) == rec["signals"].shape[0] > 0
    assert rec["signals"].dtype == np.float64 and rec["signals"].shape[1] == 2
    np.testing.assert_array_equal(np.array([[int(r[1]), int(r[2])] for r in rows], dtype=np.float64), rec["signals"])
    assert [r[3] for r in rows] == [rec["class_names"][k] for k in rec["labels"]]
    assert [int(r[4]) for r in rows] == rec["trials"].tolist()
    assert [r[0] for r in rows] == [f"{t:.3f}" for t in rec["time_s"]]
    assert rec["class_names"] == sim.foot_force_surfaces
    assert rec["channel_names"] == ["left", "right"]


def test_foot_force_seed_and_config_change_the_walk():
    a = sim.foot_force(seed=7, train_strides=6, test_strides=4)
    b = sim.foot_force(seed=8, train_strides=6, test_strides=4)
    c = sim.foot_force(seed=7, train_strides=6, test_strides=4, sensor_noise_counts=0.0)
    again = sim.foot_force(seed=7, train_strides=6, test_strides=4)
    np.testing.assert_array_equal(a["signals"], again["signals"])
    for other in (b, c):
        n = min(len(a["signals"]), len(other["signals"]))
        assert not np.array_equal(a["signals"][:n], other["signals"][:n])
    assert c["config"]["sensor_noise_counts"] == 0.0 and c["config"]["seed"] == 7


def test_foot_force_recording_is_made_of_walks():
    rec = sim.foot_force(seed=5, train_strides=4, test_strides=3)
    for surface, name in enumerate(sim.foot_force_surfaces):
        for trial, strides in ((0, 4), (1, 3)):
            walk = sim.foot_force_walk(name, trial, strides, seed=5)
            rows = (rec["labels"] == surface) & (rec["trials"] == trial)
            np.testing.assert_array_equal(rec["signals"][rows], walk["signals"])
            np.testing.assert_array_equal(rec["time_s"][rows], walk["time_s"])
            assert walk["surface"] == surface and walk["trial"] == trial


def test_foot_force_walk_values():
    walk = sim.foot_force_walk(2, strides=5, sample_rate_hz=40.0)
    x = walk["signals"]
    assert np.all(x == np.round(x)) and x.min() >= 0 and x.max() <= 1023
    assert x.max() > 100  # the feet carry load
    np.testing.assert_allclose(np.diff(walk["time_s"]), 1 / 40.0)
    assert walk["sample_rate_hz"] == 40.0
    # 5 steady + 3 warm-up strides of 190 x 20 ms, about 3.8 s each (+- jitter)
    assert 7.5 * 3.8 * 40 < len(x) < 8.5 * 3.8 * 40


def test_foot_force_defaults_are_the_cpp_ones():
    walk = sim.foot_force_walk(0, strides=1)
    assert walk["config"] == {
        "seed": 1,
        "sample_rate_hz": 20.0,
        "motor_frames_per_stride": 190,
        "frame_period_s": 0.02,
        "stride_period_jitter": 0.02,
        "warmup_strides": 3,
        "sensor_noise_counts": 4.0,
    }
    assert "motor_frames_per_stride=190" in sim.foot_force_walk.__doc__
    assert "train_strides=160, test_strides=110" in sim.foot_force.__doc__


# ---- impact_pad


def parse_impact_pad_csv(path):
    slow, fast = [], []
    for line in data_lines(path)[1:]:
        fields = line.split(",")
        (slow if fields[0] == "s" else fast).append(fields[1:])
    return slow, fast


def test_impact_pad_equals_cli(cli, tmp_path):
    out = tmp_path / "pad.csv"
    run_cli(cli, "simulate", "impact_pad", "-o", out, "--seed", 3, "--terrains", "gravel,rug", "--impacts", 1)
    rec = sim.impact_pad(["gravel", "rug"], seed=3, impacts_per_run=1)
    slow, fast = parse_impact_pad_csv(out)
    for block, rows, width in ((rec["slow"], slow, 16), (rec["fast"], fast, 2)):
        assert block["signals"].shape == (len(rows), width) and len(rows) > 0
        # Times: the shortest round-trip text of the double, so exactly equal.
        np.testing.assert_array_equal(np.array([float(r[0]) for r in rows]), block["time_s"])
        # Values: float32 frames written as their shortest text; the arrays hold them exactly.
        csv_values = np.array([r[1:] for r in rows], dtype=np.float32)
        np.testing.assert_array_equal(csv_values, block["signals"].astype(np.float32))
        np.testing.assert_array_equal(block["signals"], block["signals"].astype(np.float32).astype(np.float64))
    # The ground truth side file.
    truth = data_lines(tmp_path / "pad.truth.csv")
    assert truth[0] == "run,terrain,trial,set,impact,start_s,end_s,peak_force_n"
    imp = rec["impacts"]
    names = rec["class_names"]
    expected = [
        f"{imp['run'][i]},{names[imp['terrain'][i]]},{imp['trial'][i]},{imp['set'][i]},{imp['impact'][i]},"
        f"{imp['start_s'][i]:.6f},{imp['end_s'][i]:.6f},{imp['peak_force_n'][i]:.3f}"
        for i in range(len(imp["run"]))
    ]
    assert truth[1:] == expected and len(expected) == 2
    # Per-frame labels: the run's terrain, switching once, in the gap between the runs.
    gravel, rug = names.index("gravel"), names.index("rug")
    for block in (rec["slow"], rec["fast"]):
        labels = block["labels"]
        switch = np.flatnonzero(np.diff(labels))
        assert len(switch) == 1 and labels[0] == gravel and labels[-1] == rug
        gap = block["time_s"][switch[0] + 1] - block["time_s"][switch[0]]
        assert gap >= rec["config"]["gap_s"]
    np.testing.assert_array_equal(rec["run_terrains"], [gravel, rug])


def test_impact_pad_run_and_session_agree():
    session = sim.impact_pad("metal_plate", seed=4, impacts_per_run=1, trial=2, set=1, tail_s=0.5)
    run = sim.impact_pad_run("metal_plate", 2, 1, seed=4, impacts_per_run=1, tail_s=0.5)
    np.testing.assert_array_equal(session["slow"]["signals"], run["slow"]["signals"])
    np.testing.assert_array_equal(session["fast"]["signals"], run["fast"]["signals"])
    np.testing.assert_array_equal(session["impacts"]["start_s"], run["contacts"]["start_s"])
    by_index = sim.impact_pad(sim.impact_pad_terrains.index("metal_plate"), seed=4, impacts_per_run=1, trial=2, set=1, tail_s=0.5)
    np.testing.assert_array_equal(by_index["fast"]["signals"], session["fast"]["signals"])
    # The session's default simulator settings are training's (tail_s 0.5), the run's the C++ defaults.
    assert session["config"]["tail_s"] == 0.5 and sim.impact_pad_run(0, impacts_per_run=1)["config"]["tail_s"] == 0.0


def test_impact_pad_run_physics():
    run = sim.impact_pad_run("concrete_block", impacts_per_run=2, seed=9)
    slow, fast = run["slow"], run["fast"]
    assert slow["channel_names"][:2] == ["cell0_kpa", "cell1_kpa"]
    assert slow["channel_names"][-4:] == ["ax_g", "ay_g", "az_g", "temperature_c"]
    assert slow["sample_rate_hz"] == 38.0 and fast["sample_rate_hz"] == 44100.0
    np.testing.assert_allclose(np.diff(fast["time_s"]), 1 / 44100.0, rtol=1e-6)
    c = run["contacts"]
    assert len(c["start_s"]) == 2
    assert np.all(c["start_s"] < c["peak_time_s"]) and np.all(c["peak_time_s"] < c["end_s"])
    np.testing.assert_allclose(c["peak_force_n"], 250.0, rtol=0.05)
    # The heel cells are loaded during the contacts, not between them.
    heel = slow["signals"][:, 6:12].mean(axis=1)
    t = slow["time_s"]
    during = (t > c["peak_time_s"][0] - 0.05) & (t < c["end_s"][0] - 0.2)
    before = t < c["start_s"][0] - 0.05
    assert heel[during].mean() > heel[before].mean() + 1.0
    # az is about +1 g at rest.
    assert abs(np.median(slow["signals"][before, 14]) - 1.0) < 0.1


# ---- omni_wheel / wheel_energy


def test_wheel_energy_equals_cli(cli, tmp_path):
    out = tmp_path / "wheel.csv"
    run_cli(cli, "simulate", "wheel_energy", "-o", out, "--seed", 3, "--trial", 9)
    rec = sim.wheel_energy(seed=3, trial=9)
    with open(out) as f:
        lines = [line.rstrip("\n") for line in f]
    comments = [line for line in lines if line.startswith("#")]
    body = [line for line in lines if not line.startswith("#")]
    assert body[0] == "time_s,current_0,current_1,current_2,speed_0,speed_1,speed_2,setpoint_0,setpoint_1,setpoint_2,set_vx,set_vy,surface"
    frames, commands = [], []
    for line in body[1:]:
        if line.startswith("!"):
            commands.append((len(frames), line))
        else:
            frames.append(line.split(","))
    assert rec["signals"].shape == (len(frames), 11)
    assert rec["channel_names"] == body[0].split(",")[1:12]
    # Every value is written as its shortest round-trip text: exactly equal.
    np.testing.assert_array_equal(np.array([float(r[0]) for r in frames]), rec["time_s"])
    np.testing.assert_array_equal(np.array([[float(v) for v in r[1:12]] for r in frames]), rec["signals"])
    names = rec["class_names"]
    assert [r[12] for r in frames] == [names[k] if k >= 0 else "-1" for k in rec["labels"]]
    assert commands == rec["commands"] == [(commands[0][0], "!identify artificial_grass")]
    # The segment comments.
    seg = rec["segments"]
    expected = [
        f"# segment {seg['phase'][i]} {names[seg['surface'][i]]} {seg['direction_deg'][i]:g} {seg['start_s'][i]:.4f} {seg['end_s'][i]:.4f}"
        for i in range(len(seg["phase"]))
    ]
    assert [c for c in comments if c.startswith("# segment ")] == expected and len(expected) == 31
    assert f"unknown surface from {rec['unknown_start_s']:.3f} s" in comments[1]
    assert f"at {rec['identify_start_s']:.3f} s" in comments[1]


def test_wheel_energy_plan_keywords():
    a = sim.wheel_energy(seed=2, known_directions_deg=[45.0], unknown_before_deg=[], unknown_after_deg=[], known_after=[],
                         identification_directions_deg=[0, 90, 180], run_s=1.0)
    seg = a["segments"]
    assert seg["phase"] == ["known"] * 4 + ["identify"] * 3
    np.testing.assert_array_equal(seg["direction_deg"], [45, 45, 45, 45, 0, 90, 180])
    assert a["config"]["identification_directions_deg"] == [0.0, 90.0, 180.0]
    # 4 known runs of 1 s, 3 identification runs of settle 0.6 + 0.5 + margin 0.2 s, at 30 Hz.
    assert len(a["time_s"]) == 4 * 30 + 3 * 39
    # A known run equals the straight run of omni_wheel_linear (same seed, surface, direction, trial).
    run = sim.omni_wheel_linear(0, 45.0, 0.2, 1.0, trial=8, seed=2)
    np.testing.assert_array_equal(a["signals"][:30], run["signals"][:, :11])


def test_omni_wheel_linear_physics():
    run = sim.omni_wheel_linear("laminate", 90.0, speed_m_s=0.3, duration_s=4.0, trial=1, seed=5)
    x = run["signals"]
    assert x.shape == (120, 13) and run["channel_names"][9:] == ["set_vx", "set_vy", "set_omega", "direction_deg"]
    np.testing.assert_allclose(x[:, 12], 90.0)
    np.testing.assert_allclose(x[:, 10], 0.3, atol=1e-12)
    assert np.all(run["labels"] == sim.omni_wheel_surfaces.index("laminate"))
    # The measured wheel speeds follow the set-points once the robot has accelerated.
    steady = slice(60, None)
    np.testing.assert_allclose(x[steady, 3:6], x[steady, 6:9], atol=0.5)
    # The robot moves along +y of the world (heading held at 0).
    assert run["truth"]["y_m"][-1] > 0.8 and abs(run["truth"]["x_m"][-1]) < 0.1


def test_omni_wheel_paths_cross_the_boundary():
    circle = sim.omni_wheel_circle("gray_linoleum", "laminate", laps=1, seed=3)
    square = sim.omni_wheel_square(0, 3, laps=1, seed=3)
    for run in (circle, square):
        labels, wheels = run["labels"], run["truth"]["wheel_surface"]
        assert set(np.unique(labels)) == {-1, 0, 3}
        # -1 exactly while the wheels stand on different surfaces.
        straddle = wheels.min(axis=1) != wheels.max(axis=1)
        np.testing.assert_array_equal(labels == -1, straddle)
        np.testing.assert_array_equal(labels[~straddle], wheels[~straddle, 0])
    assert circle["experiment"] == "circle" and square["experiment"] == "square"
    assert circle["surface_a"] == 0 and circle["surface_b"] == 3


# ---- skin_slide


def test_skin_slide_layout_and_gravity():
    r = sim.skin_slide("glass", 0.5, trial=3, behaviour="grip", seed=2)
    accel, force = r["accel"], r["force"]
    assert accel.shape == (250, 42) and force.shape == (250, 42) and accel.flags.c_contiguous
    assert r["accel_channel_names"][:4] == ["cell0_x", "cell0_y", "cell0_z", "cell1_x"]
    assert r["force_channel_names"][:4] == ["cell0_force0", "cell0_force1", "cell0_force2", "cell1_force0"]
    np.testing.assert_allclose(np.diff(r["time_s"]), 1 / 250.0)
    # Columns 3c..3c+2 are one cell's three axes: their magnitude is gravity's (arms nearly still).
    magnitude = np.sqrt((accel.reshape(250, 14, 3) ** 2).sum(axis=2))
    # (A channel-major misread gives about 8.0 everywhere, an axis-major grouping 6.3 to 11.5.)
    np.testing.assert_allclose(np.median(magnitude, axis=0), 9.81, rtol=0.07)
    assert np.all(force >= 0)
    assert r["slip_onset_s"] == -1.0 and r["sliding_speed_m_s"] == 0.0
    assert r["in_contact"].dtype == bool and r["in_contact"].shape == (14,)
    # Cells in contact carry the grip force; the others only noise.
    per_cell = force.reshape(250, 14, 3).mean(axis=(0, 2))
    assert r["in_contact"].any() and per_cell[r["in_contact"]].min() > per_cell[~r["in_contact"]].max()


def test_skin_slide_sliding_and_determinism():
    a = sim.skin_slide("sand_paper", 1.5, trial=0, seed=4)
    b = sim.skin_slide(0, 1.5, trial=0, seed=4)
    c = sim.skin_slide(0, 1.5, trial=1, seed=4)
    np.testing.assert_array_equal(a["accel"], b["accel"])
    np.testing.assert_array_equal(a["force"], b["force"])
    assert not np.array_equal(a["accel"], c["accel"])
    assert a["behaviour"] == "sliding" and a["texture"] == 0 and a["weight_kg"] == 1.5
    assert a["slip_onset_s"] >= 0 and a["sliding_speed_m_s"] > 0
    longer = sim.skin_slide(0, 1.5, rate_hz=500.0, duration_s=0.5, seed=4)
    assert longer["accel"].shape == (250, 42) and longer["sample_rate_hz"] == 500.0
    quiet = sim.skin_slide(0, 1.5, trial=0, seed=4, noise_scale=0.0)
    assert not np.array_equal(a["accel"], quiet["accel"])


# ---- errors


@pytest.mark.parametrize(
    "call, error, message",
    [
        (lambda: sim.foot_force(sed=3), TypeError, "unexpected keyword argument 'sed'"),
        (lambda: sim.foot_force_walk(0, seed="1"), TypeError, "seed must be a non-negative integer, got str"),
        (lambda: sim.foot_force_walk(0, seed=-1), TypeError, "seed must be a non-negative integer"),
        (lambda: sim.foot_force_walk(0, warmup_strides=2.5), TypeError, "warmup_strides must be an integer"),
        (lambda: sim.foot_force_walk(0, sensor_noise_counts=True), TypeError, "sensor_noise_counts must be a number"),
        (lambda: sim.foot_force_walk(7), ValueError, "surface must be in 0..4, got 7"),
        (lambda: sim.foot_force_walk("ice"), ValueError, "surface: unknown name 'ice'"),
        (lambda: sim.foot_force_walk(0, sample_rate_hz=0.0), ValueError, "config.sample_rate_hz must be in (0, 1000]"),
        (lambda: sim.impact_pad("gravel,lava"), ValueError, "unknown name 'lava'"),
        (lambda: sim.impact_pad([0, 12]), ValueError, "terrain index 12 is not in 0..9"),
        (lambda: sim.impact_pad([0], threads=0), ValueError, "threads = 0 must be in 1..256"),
        (lambda: sim.impact_pad_run(0, impacts_per_run=0), ValueError, "ImpactPadSimConfig.impacts_per_run: must be >= 1"),
        (lambda: sim.impact_pad_run(0, trial=-1), ValueError, "trial -1 < 0"),
        (lambda: sim.omni_wheel_linear(0, 0.0, speed_m_s=2.0), ValueError, "speed_m_s 2.000000 outside (0, 1] m/s"),
        (lambda: sim.omni_wheel_linear(0, 0.0, resistance_ohm=0.0), ValueError, "OmniWheelSimConfig.resistance_ohm"),
        (lambda: sim.omni_wheel_circle(0, 1, radius_m=0.1), ValueError, "radius_m 0.100000 outside [0.3, 20] m"),
        (lambda: sim.wheel_energy(known_directions_deg=[], known_after=[0]), ValueError, "known_after needs known_directions_deg"),
        (lambda: sim.wheel_energy(known_after=[7]), ValueError, "surface 7 out of range 0..4"),
        (lambda: sim.wheel_energy(known_after=["laminate"]), TypeError, "known_after[0] must be an integer"),
        (lambda: sim.wheel_energy(new_surface_name="new grass"), ValueError, "new_surface_name 'new grass'"),
        (lambda: sim.skin_slide(0, behaviour="push"), ValueError, "behaviour must be 'sliding' or 'grip'"),
        (lambda: sim.skin_slide(0, weight_kg=6.0), ValueError, "weight_kg 6.000000 out of range (0, 5]"),
        (lambda: sim.skin_slide(0, internal_oversampling=5), ValueError, "SkinSlideConfig.internal_oversampling"),
    ],
)
def test_errors_name_the_argument(call, error, message):
    with pytest.raises(error) as info:
        call()
    assert message in str(info.value)
