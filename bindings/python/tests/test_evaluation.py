"""underfoot.evaluation: metrics against scikit-learn, fold assignments against their documented
algorithm and properties, and the foot-force evaluation against `underfoot evaluate` (docs/python.md)."""

import json
import subprocess
import warnings

import numpy as np
import pytest
from sklearn import metrics

from underfoot import evaluation as ev
from underfoot import sim

# ---- metrics


@pytest.mark.parametrize("seed", range(6))
def test_metrics_equal_sklearn(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 9))
    n = int(rng.integers(1, 400))
    y_true = rng.integers(0, k, n)
    # Mostly right, so the per-class numbers are not all alike; some classes may be missing.
    y_pred = np.where(rng.random(n) < 0.6, y_true, rng.integers(0, k, n))
    m = ev.ConfusionMatrix(y_true, y_pred, num_classes=k)
    labels = list(range(k))
    np.testing.assert_array_equal(m.counts, metrics.confusion_matrix(y_true, y_pred, labels=labels))
    assert m.counts.dtype == np.int64 and m.num_classes == k and m.total == n
    np.testing.assert_array_equal(ev.confusion_matrix(y_true, y_pred, k), m.counts)
    assert m.accuracy == pytest.approx(metrics.accuracy_score(y_true, y_pred), abs=1e-15)
    p, r, f, s = metrics.precision_recall_fscore_support(y_true, y_pred, labels=labels, zero_division=0)
    np.testing.assert_allclose(m.precision, p, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(m.recall, r, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(m.f1, f, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(m.support, s)
    assert m.average_precision == pytest.approx(
        metrics.precision_score(y_true, y_pred, labels=labels, average="macro", zero_division=0), abs=1e-14)
    with np.errstate(invalid="ignore", divide="ignore"):
        np.testing.assert_allclose(m.row_normalised, np.nan_to_num(m.counts / m.counts.sum(axis=1, keepdims=True)), rtol=1e-15)
    # Mean of the diagonal over all k classes; sklearn's balanced accuracy averages over the classes
    # present in y_true only.
    present = np.unique(y_true)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "y_pred contains classes not in y_true"
        balanced = metrics.balanced_accuracy_score(y_true, y_pred)
    assert m.mean_diagonal_accuracy == pytest.approx(balanced * len(present) / k, abs=1e-14)


def test_mean_diagonal_equals_balanced_accuracy_when_every_class_is_present():
    rng = np.random.default_rng(11)
    y_true = np.repeat(np.arange(5), [3, 50, 20, 7, 100])
    y_pred = np.where(rng.random(len(y_true)) < 0.7, y_true, rng.integers(0, 5, len(y_true)))
    m = ev.ConfusionMatrix(y_true, y_pred)
    assert m.num_classes == 5
    assert m.mean_diagonal_accuracy == pytest.approx(metrics.balanced_accuracy_score(y_true, y_pred), abs=1e-14)
    assert m.mean_diagonal_accuracy != pytest.approx(m.accuracy, abs=1e-3)  # unequal classes: they differ


def test_confusion_accepts_lists_and_int_dtypes_and_infers_classes():
    a = ev.ConfusionMatrix([0, 1, 2, 2], np.array([0, 2, 2, 1], dtype=np.uint8))
    np.testing.assert_array_equal(a.counts, [[1, 0, 0], [0, 0, 1], [0, 1, 1]])
    assert ev.ConfusionMatrix([], []).num_classes == 0
    assert ev.ConfusionMatrix([1], [4]).counts.shape == (5, 5)  # the largest label of either array
    assert "num_classes=3" in repr(a)


@pytest.mark.parametrize(
    "args, message",
    [
        (([0, 1, 2], [0, 1]), "y_pred has 2 elements, y_true has 3"),
        (([0, 1, 5], [0, 1, 2], 3), "y_true[2] = 5 is outside 0..2 (num_classes = 3)"),
        (([0, 1, 2], [0, -1, 2], 3), "y_pred[1] = -1 is negative"),
        (([0.0, 1.5], [0, 1]), "y_true: expected integers, got dtype float64"),
        (([True, False], [0, 1]), "y_true: expected integers, got dtype bool"),
        ((np.zeros((2, 2), dtype=int), [0, 1]), "y_true: expected a 1-D array, got 2-D"),
        (([0, 1], [0, 1], 0), "num_classes = 0 must be in 1..65536"),
        (([0, 2**40], [0, 1]), "y_true[1] = 1099511627776 exceeds the int32 range"),
    ],
)
def test_confusion_errors(args, message):
    with pytest.raises(ValueError) as info:
        ev.ConfusionMatrix(*args)
    assert message in str(info.value)


# ---- folds: a reference of the documented algorithm (SplitMix64, Fisher-Yates, round-robin)

M64 = (1 << 64) - 1


class SplitMix64:
    def __init__(self, seed):
        self.state = seed & M64

    def next(self):
        self.state = (self.state + 0x9E3779B97F4A7C15) & M64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
        return z ^ (z >> 31)

    def uniform_index(self, n):
        return ((self.next() >> 32) * n) >> 32


def shuffled(members, rng):
    v = list(members)
    for i in range(len(v), 1, -1):
        j = rng.uniform_index(i)
        v[i - 1], v[j] = v[j], v[i - 1]
    return v


def reference_stratified(labels, folds, seed):
    rng = SplitMix64(seed)
    out = [0] * len(labels)
    nxt = 0
    for c in sorted(set(labels)):
        for g in shuffled([g for g, l in enumerate(labels) if l == c], rng):
            out[g] = nxt
            nxt = (nxt + 1) % folds
    return out


def reference_balanced(labels, sizes, folds, seed):
    rng = SplitMix64(seed)
    out = [0] * len(labels)
    load = [0] * folds
    for c in sorted(set(labels)):
        members = sorted(shuffled([g for g, l in enumerate(labels) if l == c], rng), key=lambda g: -sizes[g])
        class_load = [0] * folds
        for g in members:
            best = min(range(folds), key=lambda f: (class_load[f], load[f], f))
            out[g] = best
            class_load[best] += sizes[g]
            load[best] += sizes[g]
    return out


@pytest.mark.parametrize("seed", [1, 2, 12345, 2**64 - 1])
def test_stratified_group_folds_follow_the_algorithm(seed):
    rng = np.random.default_rng(seed % 1000)
    labels = rng.integers(0, 4, 37)
    for folds in (2, 3, 5):
        got = ev.stratified_group_folds(labels, folds, seed)
        assert got.dtype == np.int64 and got.shape == labels.shape
        assert got.tolist() == reference_stratified(labels.tolist(), folds, seed)
        # Stratified: per class the folds differ by at most one group; overall too.
        for c in np.unique(labels):
            counts = np.bincount(got[labels == c], minlength=folds)
            assert counts.max() - counts.min() <= 1
        counts = np.bincount(got, minlength=folds)
        assert counts.max() - counts.min() <= 1


def test_fold_makers_are_deterministic_and_seeded():
    labels = np.repeat(np.arange(3), 12)
    sizes = np.random.default_rng(0).integers(1, 50, len(labels))
    a = ev.stratified_group_folds(labels, 4, seed=9)
    np.testing.assert_array_equal(a, ev.stratified_group_folds(labels, 4, seed=9))
    assert not np.array_equal(a, ev.stratified_group_folds(labels, 4, seed=10))
    b = ev.balanced_group_folds(labels, sizes, 4, seed=9)
    np.testing.assert_array_equal(b, ev.balanced_group_folds(labels, sizes, 4, seed=9))
    assert not np.array_equal(b, ev.balanced_group_folds(labels, sizes, 4, seed=10))
    # Only the order of the labels matters: large or sparse label ids give the same folds.
    np.testing.assert_array_equal(a, ev.stratified_group_folds(labels * 1000003 + 7, 4, seed=9))
    np.testing.assert_array_equal(b, ev.balanced_group_folds(labels * 1000003 + 7, sizes, 4, seed=9))


@pytest.mark.parametrize("seed", [1, 77])
def test_balanced_group_folds_follow_the_algorithm(seed):
    rng = np.random.default_rng(seed)
    labels = rng.integers(0, 3, 40)
    sizes = rng.integers(1, 200, 40)
    for folds in (2, 4, 5):
        got = ev.balanced_group_folds(labels, sizes, folds, seed)
        assert got.tolist() == reference_balanced(labels.tolist(), sizes.tolist(), folds, seed)
        # Balanced by size within each class: greedy largest-first keeps the spread within the
        # largest group of the class.
        for c in np.unique(labels):
            load = np.bincount(got[labels == c], weights=sizes[labels == c], minlength=folds)
            assert load.max() - load.min() <= sizes[labels == c].max()


@pytest.mark.parametrize("folds, repeats", [(2, 1), (5, 3), (10, 2)])
def test_repeated_stratified_folds(folds, repeats):
    rng = np.random.default_rng(folds * 10 + repeats)
    y = np.concatenate([np.full(n, c) for c, n in enumerate([10, 23, 31, 14])])
    rng.shuffle(y)
    got = ev.repeated_stratified_folds(y, folds, repeats, seed=42)
    assert got.shape == (repeats, len(y)) and got.dtype == np.int64
    seeds = SplitMix64(42)
    for r in range(repeats):
        assert got[r].tolist() == reference_stratified(y.tolist(), folds, seeds.next())
        for c in np.unique(y):
            counts = np.bincount(got[r][y == c], minlength=folds)
            assert counts.max() - counts.min() <= 1 and counts.min() >= 1
    if repeats > 1:
        assert not np.array_equal(got[0], got[1])
    np.testing.assert_array_equal(got, ev.repeated_stratified_folds(y, folds, repeats, seed=42))


@pytest.mark.parametrize("balanced", [True, False])
def test_group_folds_never_split_a_group(balanced):
    rng = np.random.default_rng(5)
    # 30 runs of 3 classes, 5..60 windows each, windows shuffled; one run with a minority label.
    run_label = np.arange(30) % 3
    run_size = rng.integers(5, 60, 30)
    groups = np.repeat(np.arange(30) * 7 - 50, run_size)  # any integer ids, negative too
    y = np.repeat(run_label, run_size)
    y[0] = 2  # run 0 stays of class 0 (its majority)
    order = rng.permutation(len(y))
    groups, y = groups[order], y[order]
    folds = ev.group_folds(y, groups, 5, seed=3, balanced=balanced)
    assert folds.shape == y.shape
    for g in np.unique(groups):
        assert len(np.unique(folds[groups == g])) == 1
    # Every index exactly once over the test sets; train is the rest.
    splits = ev.fold_splits(folds)
    assert len(splits) == 5
    test_all = np.concatenate([test for _, test in splits])
    np.testing.assert_array_equal(np.sort(test_all), np.arange(len(y)))
    for train, test in splits:
        assert len(np.intersect1d(train, test)) == 0 and len(train) + len(test) == len(y)
        assert len(np.intersect1d(groups[train], groups[test])) == 0
    # Through the group-level fold maker: groups in id order, labelled by their majority.
    ids = np.unique(groups)
    labels = np.array([np.bincount(y[groups == g]).argmax() for g in ids])
    sizes = np.array([np.sum(groups == g) for g in ids])
    per_group = ev.balanced_group_folds(labels, sizes, 5, 3) if balanced else ev.stratified_group_folds(labels, 5, 3)
    np.testing.assert_array_equal(folds, per_group[np.searchsorted(ids, groups)])


def test_fold_splits_work_as_sklearn_cv():
    from sklearn.model_selection import cross_val_score
    from sklearn.neighbors import KNeighborsClassifier

    rng = np.random.default_rng(0)
    y = np.repeat([0, 1], 30)
    X = y[:, None] + 0.1 * rng.standard_normal((60, 2))
    folds = ev.repeated_stratified_folds(y, 3, 1, seed=1)[0]
    scores = cross_val_score(KNeighborsClassifier(1), X, y, cv=ev.fold_splits(folds))
    assert len(scores) == 3 and scores.min() == 1.0
    assert len(ev.fold_splits([0, 0, 1], n_folds=4)[3][1]) == 0  # an empty fold when asked for


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: ev.stratified_group_folds([0, 1, -2], 2), "group_labels[2] = -2 is negative"),
        (lambda: ev.stratified_group_folds([0, 1], 1), "n_folds = 1 must be >= 2"),
        (lambda: ev.balanced_group_folds([0, 1], [3], 2), "group_sizes has 1 elements, group_labels has 2"),
        (lambda: ev.balanced_group_folds([0, 1], [3, -1], 2), "group_sizes[1] = -1 is negative"),
        (lambda: ev.repeated_stratified_folds([0, 0, 0, 7, 7], 3), "y: class 7 has 2 rows, fewer than n_folds = 3"),
        (lambda: ev.repeated_stratified_folds([0, 0], 2, 0), "n_repeats = 0 must be >= 1"),
        (lambda: ev.group_folds([0, 1, 1], [4, 4], 2), "groups has 2 elements, y has 3"),
        (lambda: ev.group_folds([0, 1], [0.5, 1.0], 2), "groups: expected integers, got dtype float64"),
        (lambda: ev.fold_splits([0, 3], n_folds=2), "folds holds fold 3, outside 0..1 (n_folds = 2)"),
    ],
)
def test_fold_errors(call, message):
    with pytest.raises(ValueError) as info:
        call()
    assert message in str(info.value)


# ---- the foot-force evaluation


def cli_evaluate(cli, tmp_path, *args):
    out = tmp_path / "evaluation.json"
    result = subprocess.run([str(cli), "-q", "evaluate", "--setup", "foot_force", "--json", str(out), "--html", "", *map(str, args)],
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr
    with open(out) as f:
        j = json.load(f)
    assert j.pop("source").startswith("simulated walk")
    return j


def test_evaluate_foot_force_equals_cli(cli, tmp_path):
    expected = cli_evaluate(cli, tmp_path, "--seed", 3)
    rec = sim.foot_force(seed=3)
    got = ev.evaluate_foot_force(rec["signals"], rec["labels"], rec["trials"], rec["class_names"], seed=3)
    assert got == expected
    assert got["strides_extracted"] > 1000 and set(got["multiclass"]) >= {"rms", "fused", "online_fused"}
    # The accuracies are those of its confusion matrices.
    fused = got["multiclass"]["fused"]
    counts = np.array(fused["confusion_counts"])
    y_true = np.repeat(np.arange(len(counts)), counts.sum(axis=1))
    y_pred = np.concatenate([np.repeat(np.arange(len(counts)), row) for row in counts])
    assert ev.ConfusionMatrix(y_true, y_pred).mean_diagonal_accuracy == pytest.approx(fused["accuracy"], abs=1e-15)


def test_evaluate_foot_force_options_equal_cli(cli, tmp_path):
    args = ["--seed", 4, "--train-strides", 155, "--test-strides", 105, "--points", 10, "--window", 30, "--feet", "left",
            "--segmentation", "fixed", "--warmup-strides", 3]
    expected = cli_evaluate(cli, tmp_path, *args)
    rec = sim.foot_force(seed=4, train_strides=155, test_strides=105)
    got = ev.evaluate_foot_force(rec["signals"], rec["labels"], rec["trials"], rec["class_names"], seed=4, points=10, window=30,
                                 feet="left", segmentation="fixed", warmup_strides=3)
    assert got == expected
    assert got["points_per_foot"] == 10 and got["feature_dim"] == 10
    default = ev.evaluate_foot_force(rec["signals"], rec["labels"], rec["trials"], rec["class_names"], seed=4)
    assert default["feature_dim"] == 40 and default["multiclass"] != got["multiclass"]


def test_evaluate_foot_force_protocol_keywords():
    rec = sim.foot_force(seed=2, train_strides=40, test_strides=30)
    got = ev.evaluate_foot_force(rec["signals"], rec["labels"], rec["trials"], rec["class_names"], binary_train_per_class=30,
                                 binary_test_per_class=20, multi_train_per_class=30, multi_test_per_class=10, ks=[1, 5],
                                 multi_k=5, descriptors=["rms", "wl"], positive="soft_rough_carpet")
    p = got["protocol"]
    assert p["descriptors"] == ["rms", "wl"] and p["ks"] == [1, 5] and p["positive"] == "soft_rough_carpet"
    assert len(got["one_vs_one"]) == 4 * 2 * 2
    assert all(b["tp"] + b["fn"] == 20 and b["tn"] + b["fp"] == 20 for b in got["one_vs_one"])
    assert sum(map(sum, got["multiclass"]["rms"]["confusion_counts"])) == 5 * 10


@pytest.fixture(scope="module")
def default_walk():
    return sim.foot_force(seed=1)


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(signals=0.5), "signals[0, 0] = 0.5 is not an integer ADC count 0..1023"),
        (dict(labels=9), "labels[0] = 9 is outside 0..4 (num_classes = 5)"),
        (dict(trials=-1), "trials[0] = -1 is not a trial id"),
        (dict(kw=dict(ks=[1, 301])), "ks: k = 301 exceeds the 300 training strides"),
        (dict(kw=dict(descriptors=["rms", "fft"])), "unknown descriptor 'fft'"),
        (dict(kw=dict(feet="middle")), "feet must be 'left', 'right' or 'both'"),
        (dict(kw=dict(window=80)), "window = 80 exceeds the stride length stride_samples = 76"),
        (dict(kw=dict(positive="ice")), "the positive surface 'ice' is not in the recording"),
        (dict(kw=dict(multi_test_per_class=200)), "the protocol needs 150 and 200"),
    ],
)
def test_evaluate_foot_force_errors(default_walk, change, message):
    rec = default_walk
    signals, labels, trials = rec["signals"].copy(), rec["labels"].copy(), rec["trials"].copy()
    if "signals" in change:
        signals[0, 0] = change["signals"]
    if "labels" in change:
        labels[0] = change["labels"]
    if "trials" in change:
        trials[0] = change["trials"]
    with pytest.raises(ValueError) as info:
        ev.evaluate_foot_force(signals, labels, trials, rec["class_names"], **change.get("kw", {}))
    assert message in str(info.value)


def test_evaluate_foot_force_refuses_a_resumed_trial():
    rec = sim.foot_force(seed=1, train_strides=3, test_strides=3)
    labels, trials = rec["labels"], rec["trials"]
    first = np.flatnonzero((labels == 0) & (trials == 0))
    second = np.flatnonzero((labels == 0) & (trials == 1))
    rest = np.flatnonzero(labels != 0)
    order = np.concatenate([first[:10], second, first[10:], rest])  # trial 0 interrupted by trial 1
    with pytest.raises(ValueError) as info:
        ev.evaluate_foot_force(rec["signals"][order], labels[order], trials[order], rec["class_names"])
    assert f"row {10 + len(second)}: trial 0 of 'soft_smooth_foam' started at row 0 and resumes here" in str(info.value)
