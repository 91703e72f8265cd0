"""underfoot.descriptors against independent numpy/scipy references (docs/descriptors.md).

Every binding is compared with the formula written out in numpy or with scipy on seeded random
signals that are not trivial (an offset, a sine, noise, spikes); the streaming classes must equal the
batch functions exactly, and bad input must raise ValueError naming the argument.
"""

import numpy as np
import pytest
import scipy.signal
import scipy.stats

from underfoot import descriptors as D

FS = 200.0


def signal(n, seed):
    """An accelerometer-like axis: 9.81 offset, two tones, noise and a few spikes."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    x = 9.81 + 0.7 * np.sin(2 * np.pi * 3.1 * t) + 0.2 * np.sin(2 * np.pi * 41.0 * t + 0.3) + 0.15 * rng.standard_normal(n)
    spikes = rng.choice(n, size=max(1, n // 500), replace=False)
    x[spikes] += rng.normal(0.0, 3.0, spikes.size)
    return x


def cut(x, length, hop):
    return np.lib.stride_tricks.sliding_window_view(x, length)[::hop]


def ref_zcr(w):
    d = w - w.mean(axis=1, keepdims=True)
    cross = ((d[:, 1:] < 0) & (d[:, :-1] > 0)) | ((d[:, 1:] > 0) & (d[:, :-1] < 0))
    return cross.sum(axis=1) / (w.shape[1] - 1)


def ref_mobility(w):
    return np.sqrt(np.diff(w, axis=1).var(axis=1) / w.var(axis=1))


REFERENCES = {
    "mean": lambda w: w.mean(axis=1),
    "std": lambda w: w.std(axis=1),
    "min": lambda w: w.min(axis=1),
    "max": lambda w: w.max(axis=1),
    "rms": lambda w: np.sqrt(np.mean(w**2, axis=1)),
    "mav": lambda w: np.mean(np.abs(w), axis=1),
    "waveform_length": lambda w: np.sum(np.abs(np.diff(w, axis=1)), axis=1),
    "skewness": lambda w: scipy.stats.skew(w, axis=1, bias=True),
    "kurtosis": lambda w: scipy.stats.kurtosis(w, axis=1, fisher=True, bias=True),
    "zero_crossing_rate": ref_zcr,
    "hjorth_activity": lambda w: w.var(axis=1),
    "hjorth_mobility": ref_mobility,
    "hjorth_complexity": lambda w: ref_mobility(np.diff(w, axis=1)) / ref_mobility(w),
}
# Recipe names (window_stats) of the functions above.
RECIPE_NAMES = {"waveform_length": "wl", "zero_crossing_rate": "zcr"}


def ref_power(w, nfft=None, taper="rectangular"):
    n = w.shape[1]
    nfft = nfft or max(2, 1 << (n - 1).bit_length())
    c = w - w.mean(axis=1, keepdims=True)
    if taper == "hann":
        c = c * scipy.signal.get_window("hann", n)
    return np.abs(np.fft.rfft(c, n=nfft, axis=1)) ** 2 / n, np.arange(nfft // 2 + 1) * FS / nfft


# ---------------------------------------------------------------------------------------------
# Window statistics


@pytest.mark.parametrize("name", sorted(REFERENCES))
def test_each_statistic_matches_numpy_per_window(name):
    x = signal(5003, seed=1)
    got = getattr(D, name)(x, 256, 100)
    want = REFERENCES[name](cut(x, 256, 100))
    assert got.shape == ((5003 - 256) // 100 + 1,)
    if name == "zero_crossing_rate":
        np.testing.assert_array_equal(got, want)
    else:
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-12)


@pytest.mark.parametrize("name", sorted(REFERENCES))
def test_whole_signal_and_rows_forms_agree_with_windows(name):
    x = signal(1500, seed=2)
    f = getattr(D, name)
    whole = f(x)
    assert isinstance(whole, float)
    np.testing.assert_allclose(whole, REFERENCES[name](x[None, :])[0], rtol=1e-11, atol=1e-12)
    rows = np.ascontiguousarray(cut(x, 128, 37))
    np.testing.assert_array_equal(f(rows), f(x, 128, 37))


def test_default_hop_is_the_window_length():
    x = signal(1000, seed=3)
    np.testing.assert_array_equal(D.rms(x, 100), D.rms(x, 100, 100))
    assert D.rms(x, 100).shape == (10,)


def test_window_stats_equals_the_single_functions_bit_for_bit():
    x = signal(4000, seed=4)
    names = [n for n in D.window_stat_names if n != "spectral_centroid"]
    table = D.window_stats(x, 256, 128)
    assert table.shape == ((4000 - 256) // 128 + 1, len(names))
    by_function = {RECIPE_NAMES.get(f, f): f for f in REFERENCES}
    for j, n in enumerate(names):
        np.testing.assert_array_equal(table[:, j], getattr(D, by_function[n])(x, 256, 128))
    with_centroid = D.window_stats(x, 256, 128, sample_rate_hz=FS)
    assert with_centroid.shape[1] == len(D.window_stat_names)
    np.testing.assert_array_equal(with_centroid[:, -1], D.spectral_centroid(x, 256, 128, sample_rate_hz=FS))
    chosen = D.window_stats(x, 256, 128, stats=["kurtosis", "mean", "kurtosis"])
    np.testing.assert_array_equal(chosen[:, 0], chosen[:, 2])
    np.testing.assert_allclose(chosen[:, 1], cut(x, 256, 128).mean(axis=1), rtol=1e-13)


def test_window_stats_of_a_whole_signal_is_one_row():
    x = signal(700, seed=5)
    v = D.window_stats(x, stats=["std", "rms"])
    assert v.shape == (2,)
    np.testing.assert_allclose(v, [x.std(), np.sqrt(np.mean(x**2))], rtol=1e-13)


def test_constant_window_conventions():
    x = np.full(64, 3.25)
    assert D.mean(x) == 3.25
    for name in ("std", "skewness", "kurtosis", "zero_crossing_rate", "hjorth_mobility", "hjorth_complexity"):
        assert getattr(D, name)(x) == 0.0, name
    assert D.spectral_centroid(x, sample_rate_hz=FS) == 0.0


def test_large_offset_keeps_the_digits_of_the_variance():
    rng = np.random.default_rng(6)
    x = 1e8 + rng.standard_normal(4096) * 1e-3
    exact = np.var((x - 1e8).astype(np.longdouble))
    np.testing.assert_allclose(D.hjorth_activity(x), float(exact), rtol=1e-7)


def test_spectral_centroid_matches_rfft_reference():
    x = signal(3000, seed=7)
    for taper in ("rectangular", "hann"):
        for nfft in (0, 1024):
            got = D.spectral_centroid(x, 300, 150, sample_rate_hz=FS, nfft=nfft, taper=taper)
            p, f = ref_power(cut(x, 300, 150), nfft or None, taper)
            np.testing.assert_allclose(got, (p * f).sum(axis=1) / p.sum(axis=1), rtol=1e-11)


def test_power_spectrum_matches_rfft_and_frequencies():
    x = signal(2048, seed=8)
    for taper in ("rectangular", "hann"):
        got = D.power_spectrum(x, 200, 64, taper=taper)
        want, f = ref_power(cut(x, 200, 64), None, taper)
        assert got.shape == want.shape == (29, 129)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * want.max())
    np.testing.assert_allclose(D.spectrum_frequencies(200, FS), f, rtol=1e-15)
    np.testing.assert_allclose(D.spectrum_frequencies(200, FS, nfft=512), np.arange(257) * FS / 512, rtol=1e-15)
    whole = D.power_spectrum(x[:100], nfft=256)
    np.testing.assert_allclose(whole, ref_power(x[None, :100], 256)[0][0], rtol=1e-9, atol=1e-12 * whole.max())


def test_band_energies_sum_the_bins_of_each_band():
    x = signal(4000, seed=9)
    bands = [(0.0, 5.0), (5.0, 40.0), (40.0, 45.0), (45.0, FS / 2)]
    got = D.band_energies(x, 256, 128, sample_rate_hz=FS, bands=bands, taper="hann")
    p, f = ref_power(cut(x, 256, 128), None, "hann")
    want = np.stack(
        [p[:, (f >= lo) & ((f < hi) | ((hi == FS / 2) & (f <= hi)))].sum(axis=1) for lo, hi in bands], axis=1
    )
    np.testing.assert_allclose(got, want, rtol=1e-9)
    # Bands that tile [0, fs/2] count every bin once (the Nyquist bin included).
    np.testing.assert_allclose(got.sum(axis=1), p.sum(axis=1), rtol=1e-9)
    np.testing.assert_array_equal(D.band_energies(x, 256, 128, sample_rate_hz=FS, bands=np.array(bands), taper="hann"), got)


def test_pearson_correlation_matches_corrcoef():
    x = signal(3000, seed=10)
    rng = np.random.default_rng(11)
    y = 0.6 * x + rng.standard_normal(x.size) * 0.4 - 2.0
    got = D.pearson_correlation(x, y, 250, 125)
    want = [np.corrcoef(a, b)[0, 1] for a, b in zip(cut(x, 250, 125), cut(y, 250, 125))]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)
    assert -1.0 < got.min() and got.max() < 1.0 and got.std() > 0.01
    np.testing.assert_allclose(D.pearson_correlation(x, -y), -np.corrcoef(x, y)[0, 1], rtol=1e-12)
    assert D.pearson_correlation(x[:100], np.full(100, 2.0)) == 0.0


def test_non_float64_and_non_contiguous_inputs_are_converted():
    x = signal(2000, seed=12)
    x32 = x.astype(np.float32)
    np.testing.assert_allclose(D.rms(x32, 100), REFERENCES["rms"](cut(x32.astype(float), 100, 100)), rtol=1e-13)
    strided = np.repeat(x, 2)[::2]
    np.testing.assert_array_equal(D.std(strided, 100, 50), D.std(x, 100, 50))
    np.testing.assert_array_equal(D.mean(list(x[:10])), D.mean(x[:10]))


def test_window_stats_stream_equals_batch():
    x = signal(6000, seed=13)
    stats = ["mean", "std", "kurtosis", "hjorth_complexity", "spectral_centroid"]
    batch = D.window_stats(x, 256, 100, stats=stats, sample_rate_hz=FS)
    s = D.WindowStatsStream(256, 100, stats=stats, sample_rate_hz=FS)
    assert s.stats == stats
    rows = []
    for chunk in np.array_split(x, [1, 255, 256, 257, 1000, 4001]):
        rows.append(s.push_many(chunk))
    np.testing.assert_array_equal(np.concatenate(rows), batch)
    assert s.windows_completed == batch.shape[0] and s.samples_pushed == x.size
    np.testing.assert_array_equal(s.window, x[-256:])
    s.reset()
    one = [s.push(v) for v in x[:456]]
    assert all(r is None for r in one[:255]) and one[255] is not None and one[355] is not None
    np.testing.assert_array_equal(one[255], batch[0])
    np.testing.assert_array_equal(one[355], batch[1])
    assert sum(r is not None for r in one) == 3


# ---------------------------------------------------------------------------------------------
# Window errors


def test_errors_name_the_argument_and_the_window():
    x = signal(1000, seed=14)
    bad = x.copy()
    bad[300] = np.nan
    with pytest.raises(ValueError, match=r"x, window 1 \(samples 100\.\.356\): x must be finite"):
        D.std(bad, 256, 100)
    with pytest.raises(ValueError, match=r"x, row 3: x must be finite"):
        D.rms(np.ascontiguousarray(cut(bad, 100, 100)))
    with pytest.raises(ValueError, match=r"^x must be finite"):
        D.mean(bad)
    with pytest.raises(ValueError, match=r"window_length \(1200\) is longer than x \(1000 samples\)"):
        D.mean(x, 1200)
    with pytest.raises(ValueError, match=r"hop must be >= 1, got 0"):
        D.mean(x, 100, 0)
    with pytest.raises(ValueError, match=r"window_length must be >= 1, got -3"):
        D.mean(x, -3)
    with pytest.raises(ValueError, match=r"hop: given without window_length"):
        D.mean(x, hop=10)
    with pytest.raises(ValueError, match=r"x: expected a 1-D signal or a 2-D array of windows .* got 3-D"):
        D.mean(np.zeros((2, 3, 4)))
    with pytest.raises(ValueError, match=r"x is 2-D \(one window per row\)"):
        D.mean(np.zeros((2, 4)), 2)
    with pytest.raises(ValueError, match=r"wl needs a window of at least 2 samples"):
        D.waveform_length(x, 1)
    with pytest.raises(ValueError, match=r"hjorth_complexity needs a window of at least 3 samples"):
        D.window_stats(x, 2, stats=["mean", "hjorth_complexity"])
    with pytest.raises(ValueError, match=r"stats: unknown descriptor 'median' \(known: mean, std"):
        D.window_stats(x, 100, stats=["median"])
    with pytest.raises(ValueError, match=r"stats: spectral_centroid needs sample_rate_hz"):
        D.window_stats(x, 100, stats=["spectral_centroid"])
    with pytest.raises(ValueError, match=r"SpectralConfig.nfft must be a power of two >= max\(window length, 2\)"):
        D.spectral_centroid(x, 100, sample_rate_hz=FS, nfft=100)
    with pytest.raises(ValueError, match=r"SpectralConfig.nfft must be a power of two"):
        D.power_spectrum(x, 300, nfft=256)
    with pytest.raises(ValueError, match=r"SpectralConfig.sample_rate_hz must be finite and > 0"):
        D.spectral_centroid(x, 100, sample_rate_hz=-1.0)
    with pytest.raises(ValueError, match=r"bands: each band needs 0 <= lo_hz < hi_hz <= sample_rate_hz / 2"):
        D.band_energies(x, 100, sample_rate_hz=FS, bands=[(10.0, 150.0)])
    with pytest.raises(ValueError, match=r"bands: expected a non-empty sequence of \(lo_hz, hi_hz\) pairs"):
        D.band_energies(x, 100, sample_rate_hz=FS, bands=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"taper: expected 'rectangular' or 'hann', got 'hamming'"):
        D.power_spectrum(x, 100, taper="hamming")
    with pytest.raises(ValueError, match=r"y must have the length of x: x has shape \(1000,\), y \(999,\)"):
        D.pearson_correlation(x, x[:-1], 100)
    with pytest.raises(ValueError, match=r"y, window 3 \(samples 300\.\.400\): y must be finite"):
        D.pearson_correlation(x, bad, 100)


def test_stream_errors():
    with pytest.raises(ValueError, match=r"WindowStreamConfig.window_length must be in 1..kMaxLen \(kMaxLen = 8192"):
        D.WindowStatsStream(10000)
    with pytest.raises(ValueError, match=r"hop must be >= 1, got 0"):
        D.WindowStatsStream(10, 0)
    s = D.WindowStatsStream(4, 2, stats=["std"])
    s.push_many(np.array([1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match=r"x is not finite \(inf\); the sample was not pushed"):
        s.push(np.inf)
    with pytest.raises(ValueError, match=r"x: sample 1 of the block is not finite \(nan\); nothing of the block was pushed"):
        s.push_many(np.array([1.0, np.nan]))
    assert s.samples_pushed == 3
    assert s.push(4.0)[0] == pytest.approx(np.std([1.0, 2.0, 3.0, 4.0]), rel=1e-15)
    big = D.WindowStatsStream(4, 2, stats=["std"])
    big.push_many(np.full(3, 1e200))
    overflow = r"window 0 \(samples 0\.\.4 of the stream\): x must be finite \(a sample is NaN or infinite, or the sums overflow\)"
    with pytest.raises(ValueError, match=overflow):
        big.push(-1e200)


# ---------------------------------------------------------------------------------------------
# Foot-force descriptors


def adc_signal(n, seed):
    """Two-phase gait force in 10-bit ADC counts (stance plateaus, swing near zero, noise)."""
    rng = np.random.default_rng(seed)
    phase = (np.arange(n) % 76) / 76.0
    force = np.where(phase < 0.6, 700 + 150 * np.sin(2 * np.pi * phase / 0.6), 20.0)
    return np.clip(np.round(force + rng.normal(0, 25, n)), 0, 1023).astype(np.int32)


def ref_foot_force(x, n):
    """Row i: the descriptors of x[max(0, i-n+1) : i+1] (rms, mav, var, wl, var_centred)."""
    x = np.asarray(x, dtype=float)
    out = np.zeros((x.size, 5))
    for i in range(x.size):
        w = x[max(0, i - n + 1) : i + 1]
        k = w.size
        out[i, 0] = np.sqrt(np.mean(w**2))
        out[i, 1] = np.mean(np.abs(w))
        out[i, 2] = np.sum(w**2) / (k - 1) if k > 1 else 0.0
        out[i, 3] = np.sum(np.abs(np.diff(w)))
        out[i, 4] = np.sum((w - w.mean()) ** 2) / (k - 1) if k > 1 else 0.0
    return out


ALL_FF = ["rms", "mav", "var", "wl", "var_centred"]


def test_foot_force_names():
    assert D.foot_force_descriptor_names == tuple(ALL_FF)
    assert D.published_foot_force_descriptors == ("rms", "mav", "var", "wl")


def test_foot_force_integer_curve_matches_reference():
    x = adc_signal(2000, seed=20)
    got = D.foot_force_descriptors(x, 38, descriptors=ALL_FF)
    assert got.shape == (2000, 5)
    np.testing.assert_allclose(got, ref_foot_force(x, 38), rtol=1e-13, atol=1e-9)
    published = D.foot_force_descriptors(x, 38)
    np.testing.assert_array_equal(published, got[:, :4])


def test_foot_force_float_curve_matches_reference():
    rng = np.random.default_rng(21)
    x = 40.0 + 15.0 * np.sin(np.arange(3000) / 7.0) + rng.standard_normal(3000)
    got = D.foot_force_descriptors(x, 50, descriptors=ALL_FF)
    np.testing.assert_allclose(got, ref_foot_force(x, 50), rtol=1e-10)


def test_foot_force_hop_gives_the_full_windows():
    x = adc_signal(1000, seed=22)
    curve = D.foot_force_descriptors(x, 38, descriptors=ALL_FF)
    windows = D.foot_force_descriptors(x, 38, 19, descriptors=ALL_FF)
    assert windows.shape == ((1000 - 38) // 19 + 1, 5)
    np.testing.assert_array_equal(windows, curve[37::19])
    w = cut(x.astype(float), 38, 19)
    np.testing.assert_allclose(windows[:, 0], np.sqrt(np.mean(w**2, axis=1)), rtol=1e-13)
    np.testing.assert_allclose(windows[:, 4], w.var(axis=1, ddof=1), rtol=1e-12)


def test_foot_force_integer_and_float_paths():
    x = adc_signal(1500, seed=23)
    exact = D.foot_force_descriptors(x, 40)
    np.testing.assert_array_equal(D.foot_force_descriptors(x.astype(np.float64), 40, integer=True), exact)
    np.testing.assert_array_equal(D.foot_force_descriptors(x.astype(np.uint16), 40), exact)
    floating = D.foot_force_descriptors(x, 40, integer=False)
    np.testing.assert_allclose(floating, exact, rtol=1e-12)


@pytest.mark.parametrize("integer", [False, True])
def test_foot_force_stream_equals_batch(integer):
    x = adc_signal(1200, seed=24)
    data = x if integer else x * 0.173 + 0.5
    batch = D.foot_force_descriptors(data, 38, descriptors=ALL_FF, integer=integer)
    s = D.FootForceStream(38, descriptors=ALL_FF, integer=integer)
    assert s.integer == integer and s.descriptors == ALL_FF and s.window_length == 38
    rows = np.array([s.push(float(v)) for v in data[:500]])
    np.testing.assert_array_equal(rows, batch[:500])
    np.testing.assert_array_equal(s.values, batch[499])
    assert s.count == 38 and s.full
    np.testing.assert_array_equal(s.window, data[462:500].astype(float))
    np.testing.assert_array_equal(s.push_many(data[500:777]), batch[500:777])
    np.testing.assert_array_equal(s.push_many(data[777:]), batch[777:])
    s.reset()
    assert s.count == 0 and not s.full
    np.testing.assert_array_equal(s.push_many(data[:100]), batch[:100])


def test_quantise_foot_force_matches_reference():
    x = adc_signal(800, seed=25)
    for name in ALL_FF:
        v = D.foot_force_descriptors(x, 38, descriptors=[name])[:, 0]
        full = {"rms": 1023.0, "mav": 1023.0, "var": 1023.0**2 * 38 / 37, "var_centred": 1023.0**2 * 38 / (4 * 37), "wl": 1023.0 * 37}[name]
        assert D.foot_force_full_scale(name, 38) == pytest.approx(full, rel=1e-15)
        q = D.quantise_foot_force(v, name, 38)
        assert q.dtype == np.uint8 and q.shape == v.shape
        want = np.clip(np.floor(255 * v / full + 0.5), 0, 255).astype(np.uint8)
        np.testing.assert_array_equal(q, want)
    assert D.quantise_foot_force(np.array([[2000.0, -1.0]]), "rms", 38).tolist() == [[255, 0]]


def test_foot_force_errors():
    x = adc_signal(300, seed=26)
    with pytest.raises(ValueError, match=r"x: sample 5 is not finite \(nan\)"):
        y = x.astype(float)
        y[5] = np.nan
        D.foot_force_descriptors(y, 38)
    with pytest.raises(ValueError, match=r"window_length \(400\) is longer than x \(300 samples\)"):
        D.foot_force_descriptors(x, 400)
    with pytest.raises(ValueError, match=r"SlidingWindowConfig.window_length must be in 1..kMaxWindow \(kMaxWindow = 4096"):
        D.foot_force_descriptors(np.zeros(5000), 4097)
    with pytest.raises(ValueError, match=r"descriptors: unknown foot-force descriptor 'zc' \(known: rms, mav, var, wl, var_centred\)"):
        D.foot_force_descriptors(x, 38, descriptors=["rms", "zc"])
    with pytest.raises(ValueError, match=r"x: sample 1 \(2147483648\) is outside \+-"):
        D.foot_force_descriptors(np.array([1, 2**31, 3], dtype=np.int64), 2)
    with pytest.raises(ValueError, match=r"x: sample 2 \(1.5\) is not a whole number"):
        D.foot_force_descriptors(np.array([1.0, 2.0, 1.5]), 2, integer=True)
    with pytest.raises(ValueError, match=r"x: expected a 1-D signal, got 2-D"):
        D.foot_force_descriptors(np.zeros((3, 3)), 2)
    s = D.FootForceStream(38, integer=True)
    with pytest.raises(ValueError, match=r"x \(0.5\) is not a whole number"):
        s.push(0.5)
    with pytest.raises(ValueError, match=r"x is not finite \(nan\)"):
        D.FootForceStream(38).push(np.nan)
    with pytest.raises(ValueError, match=r"x: sample 1 \(1e\+200\) is too large for the float64 window sums"):
        D.foot_force_descriptors(np.array([1.0, 1e200, 2.0]), 2)
    f = D.FootForceStream(38)
    with pytest.raises(ValueError, match=r"x \(-1e\+200\) is too large for the float64 window sums"):
        f.push(-1e200)
    assert f.count == 0
    with pytest.raises(ValueError, match=r"window_length must be >= 1, got 0"):
        D.FootForceStream(0)
    with pytest.raises(ValueError, match=r"values: value 1 \(flat index\) is not finite"):
        D.quantise_foot_force(np.array([1.0, np.nan]), "rms", 38)
    with pytest.raises(ValueError, match=r"adc_max must be finite and > 0"):
        D.foot_force_full_scale("var", 38, adc_max=0.0)


# ---------------------------------------------------------------------------------------------
# Skin descriptors


def skin_record(arms, cells, n, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 250.0
    base = np.sin(2 * np.pi * 17.0 * t)
    rec = np.empty((arms * cells * 3, n))
    for ch in range(rec.shape[0]):
        rec[ch] = rng.uniform(0.2, 1.5) * base + rng.standard_normal(n) * rng.uniform(0.1, 1.0) + rng.normal(0, 2)
    return rec


def ref_skin(rec, arms, cells):
    n = rec.shape[1]
    cube = rec.reshape(arms, cells, 3, n)
    act = cube.var(axis=3)
    dx = np.diff(cube, axis=3)
    mob = np.sqrt(dx.var(axis=3) / act)
    comp = np.sqrt(np.diff(dx, axis=3).var(axis=3) / dx.var(axis=3)) / mob
    corr = np.empty((arms, cells, 3))
    for a in range(arms):
        for c in range(cells):
            m = np.corrcoef(cube[a, c])
            corr[a, c] = [m[0, 1], m[0, 2], m[1, 2]]
    return np.concatenate([p.mean(axis=1).reshape(-1) for p in (act, mob, comp, corr)])


def test_skin_descriptors_match_reference():
    rec = skin_record(2, 7, 600, seed=30)
    got = D.skin_descriptors(rec)
    assert got.shape == (24,)
    np.testing.assert_allclose(got, ref_skin(rec, 2, 7), rtol=1e-11)
    np.testing.assert_array_equal(D.skin_descriptors(rec.reshape(14, 3, 600), 2, 7), got)
    rec3 = skin_record(3, 2, 100, seed=31)
    np.testing.assert_allclose(D.skin_descriptors(rec3, arms=3, cells_per_arm=2), ref_skin(rec3, 3, 2), rtol=1e-11)


def test_skin_descriptor_names_follow_the_layout():
    names = D.skin_descriptor_names(2)
    assert len(names) == 24 and names[0] == "activity.arm0.x" and names[3] == "activity.arm1.x"
    assert names[-1] == "correlation.arm1.yz" and names[18] == "correlation.arm0.xy"


def test_skin_windows_equal_whole_records_of_each_window():
    rec = skin_record(2, 7, 1000, seed=32)
    got = D.skin_descriptors(rec, window_length=250, hop=125)
    assert got.shape == (7, 24)
    for k in range(7):
        np.testing.assert_array_equal(got[k], D.skin_descriptors(np.ascontiguousarray(rec[:, k * 125 : k * 125 + 250])))
    np.testing.assert_allclose(got[3], ref_skin(rec[:, 375:625], 2, 7), rtol=1e-11)


def test_skin_stream_equals_batch():
    rec = skin_record(2, 7, 900, seed=33)
    batch = D.skin_descriptors(rec, window_length=250, hop=100)
    s = D.SkinDescriptorStream(2, 7, 250, 100)
    frames = np.ascontiguousarray(rec.T)
    first = [s.push(f) for f in frames[:350]]
    assert all(r is None for r in first[:249]) and first[249] is not None
    np.testing.assert_array_equal(first[249], batch[0])
    np.testing.assert_array_equal(first[349], batch[1])
    np.testing.assert_array_equal(s.push_many(frames[350:]), batch[2:])
    assert s.windows_completed == batch.shape[0]
    s.reset()
    assert s.windows_completed == 0
    np.testing.assert_array_equal(s.push_many(frames), batch)


def test_select_skin_descriptors():
    rec = skin_record(2, 7, 300, seed=34)
    full = D.skin_descriptors(rec)
    names = np.array(D.skin_descriptor_names(2))
    assert "activity+correlation" in D.skin_descriptor_sets and len(D.skin_descriptor_sets) == 11
    for s in D.skin_descriptor_sets:
        parts = s.split("+")
        cols = [i for i, n in enumerate(names) if n.split(".")[0] in parts]
        np.testing.assert_array_equal(D.select_skin_descriptors(full, 2, s), full[cols])
    table = np.stack([full, full * 2])
    np.testing.assert_array_equal(D.select_skin_descriptors(table, 2, "mobility+complexity"), table[:, 6:18])


def test_skin_errors():
    rec = skin_record(2, 7, 100, seed=35)
    with pytest.raises(ValueError, match=r"record: channels must hold arms \* cells_per_arm \* 3 spans: expected 42 rows"):
        D.skin_descriptors(rec[:40])
    bad = rec.copy()
    bad[5, 17] = np.nan
    with pytest.raises(ValueError, match=r"record, channel 5 \(arm 0, cell 1, axis z\), sample 17: not finite"):
        D.skin_descriptors(bad)
    with pytest.raises(ValueError, match=r"a skin record needs at least 3 samples per channel"):
        D.skin_descriptors(np.ascontiguousarray(rec[:, :2]))
    with pytest.raises(ValueError, match=r"SkinLayout: arms \* cells_per_arm exceeds kMaxSkinCells"):
        D.skin_descriptors(np.zeros((65 * 3, 10)), arms=1, cells_per_arm=65)
    with pytest.raises(ValueError, match=r"arms: SkinLayout.arms must be >= 1"):
        D.skin_descriptors(rec, arms=0)
    with pytest.raises(ValueError, match=r"window_length \(200\) is longer than record \(100 samples\)"):
        D.skin_descriptors(rec, window_length=200)
    with pytest.raises(ValueError, match=r"descriptor_set: unknown part 'hardness'"):
        D.select_skin_descriptors(np.zeros(24), 2, "activity+hardness")
    with pytest.raises(ValueError, match=r"values: full must hold SkinDescriptorLength\(arms\) values: 24"):
        D.select_skin_descriptors(np.zeros(23), 2, "activity")
    with pytest.raises(ValueError, match=r"arms must be in 1..64 \(kMaxSkinCells\), got 0"):
        D.skin_descriptor_names(0)
    with pytest.raises(ValueError, match=r"window_length must be >= 3 samples"):
        D.SkinDescriptorStream(2, 7, 2)
    with pytest.raises(ValueError, match=r"window_length must be in 1..kMaxLen \(kMaxLen = 256"):
        D.SkinDescriptorStream(2, 7, 300)
    with pytest.raises(ValueError, match=r"at most 16 cells in a SkinDescriptorStream"):
        D.SkinDescriptorStream(3, 7, 100)
    s = D.SkinDescriptorStream(2, 7, 50)
    with pytest.raises(ValueError, match=r"frame: frame must hold arms \* cells_per_arm \* 3 values: 42, got 41"):
        s.push(np.zeros(41))
    frame = np.zeros(42)
    frame[40] = np.inf
    with pytest.raises(ValueError, match=r"frame, channel 40 \(arm 1, cell 6, axis y\): not finite"):
        s.push(frame)
