"""The scikit-learn estimators over the C++ classifiers (bindings/python/underfoot/_estimators.py).

Checked: defaults equal the C++ defaults; sklearn's clone, cross_val_score, Pipeline and
GridSearchCV accept every estimator; predictions agree with scikit-learn's own models where the
method is the same (Gaussian naive Bayes, kNN, logistic regression); labels of any type round
trip; model files round trip and are the CLI's format, keeping class and feature names (and the
CLI reads them); scikit-learn's parameter names give the same models as ours; errors carry the C++
messages.
"""

import json
import os
import pickle
import re
import subprocess
import unittest
import warnings
import zlib

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.datasets import load_iris, make_classification
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import GridSearchCV, StratifiedKFold, cross_val_score
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

import underfoot

ESTIMATORS = [
    underfoot.RandomForestClassifier(num_trees=30),
    underfoot.GaussianNBClassifier(),
    underfoot.KNNClassifier(k=5),
    underfoot.SVMClassifier(C=10.0),
    underfoot.MLPClassifier(hidden=(16,), epochs=300),
    underfoot.LogisticRegressionClassifier(),
    underfoot.DecisionTreeClassifier(max_depth=5),
    underfoot.XGBoostClassifier(num_rounds=20, max_depth=3),
    underfoot.KNNVoteClassifier(k=5),
]
IDS = [type(e).__name__ for e in ESTIMATORS]


@pytest.fixture(scope="module")
def iris():
    X, y = load_iris(return_X_y=True)
    return np.ascontiguousarray(X), y


@pytest.mark.parametrize("est", ESTIMATORS, ids=IDS)
def test_defaults_are_the_cpp_defaults(est):
    """An estimator made without arguments has the C++ struct's defaults for every parameter."""
    cls = type(est)
    default = cls()
    cpp = underfoot.model_params(underfoot.model_table(cls._type, {}))
    for name in cls._native_param_names():
        value = default.get_params()[name]
        key = cls._rename.get(name, name)
        assert key in cpp, f"{name} is not a parameter of the C++ {cls._type}"
        want = cpp[key]
        assert (list(value) if isinstance(value, tuple) else value) == want, f"{cls.__name__}.{name}: {value!r} != C++ {want!r}"


@pytest.mark.parametrize("est", ESTIMATORS, ids=IDS)
def test_cross_val_score_pipeline_and_clone(est, iris):
    X, y = iris
    cv = StratifiedKFold(5, shuffle=True, random_state=0)
    scores = cross_val_score(clone(est), X, y, cv=cv)
    assert scores.shape == (5,)
    assert scores.mean() > 0.85, f"{type(est).__name__}: {scores}"  # iris: every method here gets > 0.9
    pipe = Pipeline([("scale", StandardScaler()), ("model", clone(est))])
    piped = cross_val_score(pipe, X, y, cv=cv)
    assert piped.mean() > 0.85
    # clone copies the parameters, not the fit
    fitted = clone(est).fit(X, y)
    assert not hasattr(clone(fitted), "model_")
    assert clone(fitted).get_params() == est.get_params()


@pytest.mark.parametrize("est", ESTIMATORS, ids=IDS)
def test_fit_predict_proba_and_pickle(est, iris):
    X, y = iris
    m = clone(est).fit(X, y)
    p = m.predict_proba(X)
    assert p.shape == (len(X), 3) and p.dtype == np.float64
    np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-9)
    pred = m.predict(X)
    np.testing.assert_array_equal(pred, m.classes_[np.argmax(p, axis=1)])
    assert m.score(X, y) > 0.9
    again = pickle.loads(pickle.dumps(m))
    np.testing.assert_array_equal(again.predict_proba(X), p)


def test_grid_search_sets_params():
    X, y = make_classification(n_samples=300, n_features=8, n_informative=5, n_classes=3, random_state=1)
    gs = GridSearchCV(underfoot.KNNClassifier(), {"k": [1, 5, 15]}, cv=3).fit(X, y)
    assert gs.best_params_["k"] in (1, 5, 15)
    assert gs.best_estimator_.k == gs.best_params_["k"]
    assert len(gs.cv_results_["mean_test_score"]) == 3


def test_gaussian_nb_equals_sklearn(iris):
    from sklearn.naive_bayes import GaussianNB

    X, y = iris
    ours = underfoot.GaussianNBClassifier().fit(X, y)
    ref = GaussianNB().fit(X, y)
    np.testing.assert_allclose(ours.predict_proba(X), ref.predict_proba(X), rtol=1e-9, atol=1e-12)


def test_knn_equals_sklearn_without_standardisation():
    from sklearn.neighbors import KNeighborsClassifier

    rng = np.random.default_rng(3)
    X = rng.normal(size=(400, 6))
    y = (X[:, 0] + 0.5 * X[:, 1] + rng.normal(scale=0.5, size=400) > 0).astype(int) + (X[:, 2] > 1)
    Xq = rng.normal(size=(200, 6))
    for k in (1, 4, 7):
        ours = underfoot.KNNClassifier(k=k, standardize=False).fit(X, y)
        ref = KNeighborsClassifier(n_neighbors=k).fit(X, y)
        np.testing.assert_allclose(ours.predict_proba(Xq), ref.predict_proba(Xq), atol=1e-12)
        assert (ours.predict(Xq) == ref.predict(Xq)).mean() > 0.97  # ties of the vote may break differently


def test_every_classifier_kind_has_an_estimator():
    """One estimator per C++ classifier kind (kClassifierKinds), each tested here, and load knows them all."""
    from underfoot._loading import _ESTIMATORS

    kinds = set(underfoot._underfoot.classifier_kinds)
    assert len(kinds) == len(underfoot._underfoot.classifier_kinds) >= 9
    assert set(_ESTIMATORS) == kinds
    assert {type(e)._type for e in ESTIMATORS} == kinds


def test_knn_vote_is_the_method_rule_over_sklearn_knns():
    """KNNVoteClassifier: predict_proba is the mean of each group's scikit-learn kNN shares; predict is the
    method's rule on those shares (the class confirmed by most groups, then the most predicted) wherever the
    rule leaves no tie to draw."""
    from sklearn.neighbors import KNeighborsClassifier

    rng = np.random.default_rng(11)
    X = rng.normal(size=(300, 6))
    y = (X[:, 0] > 0).astype(int) + (X[:, 2] + X[:, 4] > 0.5) + (X[:, 5] > 1)
    Xq = rng.normal(size=(250, 6))
    groups = (0, 1, 0, 2, 1, 2)
    ours = underfoot.KNNVoteClassifier(k=3, standardize=False, groups=groups).fit(X, y)
    classes = np.unique(y)
    shares = np.stack([KNeighborsClassifier(n_neighbors=3).fit(X[:, cols], y).predict_proba(Xq[:, cols])
                       for cols in ([0, 2], [1, 4], [3, 5])])  # groups x rows x classes
    np.testing.assert_allclose(ours.predict_proba(Xq), shares.mean(axis=0), atol=1e-12)
    got = ours.predict(Xq)
    unique = 0
    for r in range(len(Xq)):
        confirmed = (shares[:, r, :] >= 1.0).sum(axis=0)
        predicted = np.bincount(shares[:, r, :].argmax(axis=1), minlength=len(classes))
        candidates = confirmed == confirmed.max()
        best = predicted[candidates].max()
        winners = np.flatnonzero(candidates & (predicted == best))
        if len(winners) == 1:
            unique += 1
            assert got[r] == classes[winners[0]], r
        else:
            assert got[r] in classes[winners], r
    assert unique > 200
    # The same rows give the same labels every time (the draw is seeded by the row), and a saved model too.
    assert (ours.predict(Xq) == got).all()
    # Groups that do not fit the columns are refused by name.
    with pytest.raises(ValueError, match="groups"):
        underfoot.KNNVoteClassifier(groups=(0, 1)).fit(X, y)


def test_logistic_regression_close_to_sklearn(iris):
    from sklearn.linear_model import LogisticRegression

    X, y = iris
    ours = underfoot.LogisticRegressionClassifier(C=1.0, standardize=False).fit(X, y)
    ref = LogisticRegression(C=1.0, tol=1e-10, max_iter=10000).fit(X, y)
    np.testing.assert_allclose(ours.predict_proba(X), ref.predict_proba(X), atol=1e-4)


def test_any_labels_round_trip(iris):
    X, y = iris
    names = np.array(["asphalt", "grass", "ice"])[y]
    m = underfoot.RandomForestClassifier(num_trees=10).fit(X, names)
    assert list(m.classes_) == ["asphalt", "grass", "ice"]
    assert set(m.predict(X)) <= set(names)
    assert m.feature_importances_.shape == (4,)
    np.testing.assert_allclose(m.feature_importances_.sum(), 1.0)


def test_model_file_round_trip(tmp_path, iris):
    X, y = iris
    m = underfoot.XGBoostClassifier(num_rounds=5).fit(X, y)
    path = tmp_path / "m.model"
    m.save(path)
    assert path.read_bytes().startswith(b"UNDERFOOT-MODEL")
    back = underfoot.XGBoostClassifier.load(path)
    np.testing.assert_array_equal(back.predict_proba(X), m.predict_proba(X))
    assert back.get_params()["num_rounds"] == 5
    with pytest.raises(ValueError, match="holds a 'xgboost' model, not a 'knn' one"):
        underfoot.KNNClassifier.load(path)
    data = bytearray(path.read_bytes())
    data[-10] ^= 0x01
    path.write_bytes(bytes(data))
    with pytest.raises(underfoot.ModelFileError, match="checksum mismatch"):
        underfoot.XGBoostClassifier.load(path)


def test_class_and_feature_names_round_trip(tmp_path, iris):
    """A model fitted on string labels (and feature names) keeps them in its file: loaded back, by the
    class or by underfoot.load, it has the same classes_ and feature_names_in_ and predicts strings."""
    X, y = iris
    labels = np.array(["asphalt", "grass", "ice"])[y]
    features = ["sepal length", "sepal width", "petal length", "petal width"]
    for est in (underfoot.RandomForestClassifier(num_trees=10), underfoot.KNNClassifier(), underfoot.XGBoostClassifier(num_rounds=5)):
        m = est.fit(X, labels, feature_names=features)
        assert list(m.feature_names_in_) == features
        path = tmp_path / f"{m._type}.model"
        m.save(path)
        file = json.loads(path.read_text().split("\n", 1)[1])
        assert file["class_names"] == ["asphalt", "grass", "ice"] and file["feature_names"] == features
        for back in (type(m).load(path), underfoot.load(path)):
            assert type(back) is type(m)
            assert list(back.classes_) == ["asphalt", "grass", "ice"]
            assert back.classes_.dtype.kind == "U"
            assert list(back.feature_names_in_) == features
            np.testing.assert_array_equal(back.predict(X), m.predict(X))
            np.testing.assert_array_equal(back.predict_proba(X), m.predict_proba(X))
            assert back.model_.class_names == ["asphalt", "grass", "ice"]
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # names given as a list: an array X has none to compare, no warning
            back.predict(X)
        assert list(type(m).load(path, classes=["a", "b", "c"]).classes_) == ["a", "b", "c"]
    # labels 0..k-1 need no names; other non-string labels are kept in order only, with a warning
    plain = underfoot.GaussianNBClassifier().fit(X, y)
    plain.save(tmp_path / "plain.model")
    assert "class_names" not in json.loads((tmp_path / "plain.model").read_text().split("\n", 1)[1])
    back = underfoot.load(tmp_path / "plain.model")
    np.testing.assert_array_equal(back.classes_, [0, 1, 2])
    assert not hasattr(back, "feature_names_in_") and back.model_.class_names is None and back.model_.feature_names is None
    shifted = underfoot.GaussianNBClassifier().fit(X, y + 10)
    with pytest.warns(UserWarning, match="are not strings; the model file keeps their order only"):
        shifted.save(tmp_path / "shifted.model")


def test_names_are_checked_as_the_loader_checks_them(tmp_path, iris):
    X, y = iris
    with pytest.raises(ValueError, match="feature_names: expected 4 strings"):
        underfoot.KNNClassifier().fit(X, y, feature_names=["a", "b"])
    bad = underfoot.KNNClassifier().fit(X, np.array(["a/b", "c", "d"])[y])
    path = tmp_path / "bad.model"
    with pytest.raises(underfoot.ModelFileError,
                       match=r"bad\.model: classifier payload: class_names\[0\]: class name 'a/b' contains a path separator"):
        bad.save(path)
    assert not path.exists()
    m = underfoot.KNNClassifier().fit(X, y)
    with pytest.raises(underfoot.ModelFileError, match="field 'feature_names' has 2 names, the model has 4 features"):
        m.model_.save(str(path), feature_names=["a", "b"])
    with pytest.raises(underfoot.ModelFileError, match="class_names\\[1\\]: class name 'x' is given twice"):
        m.model_.save(str(path), class_names=["x", "x", "y"])


def envelope(kind, payload_dict):
    """A model file image around a payload, as io::WriteModelFile writes it (size and CRC-32 of the body)."""
    body = json.dumps(payload_dict, indent=1)
    data = body.encode()
    return f"UNDERFOOT-MODEL 1 {kind} {len(data)} {zlib.crc32(data):08x}\n".encode() + data


def test_the_cli_reads_files_with_and_without_names(tmp_path, iris, cli):
    """The CLI (export of an SVM classifier file) reads a file with names and one without (the old
    format), and refuses one whose names break the rule, naming the file."""
    X, y = iris
    m = underfoot.SVMClassifier().fit(X, np.array(["asphalt", "grass", "ice"])[y], feature_names=["a", "b", "c", "d"])
    named, old, hostile = tmp_path / "named.model", tmp_path / "old.model", tmp_path / "hostile.model"
    m.save(named)
    m.model_.save(str(old), class_names=[], feature_names=[])
    assert "class_names" not in json.loads(old.read_text().split("\n", 1)[1])
    payload = json.loads(m.model_.to_json())
    payload["class_names"] = ["asphalt", "..", "ice"]
    hostile.write_bytes(envelope("classifier", payload))
    payload["class_names"] = ["asphalt", "grass", "ice"]
    (tmp_path / "rebuilt.model").write_bytes(envelope("classifier", payload))
    assert list(underfoot.load(tmp_path / "rebuilt.model").classes_) == ["asphalt", "grass", "ice"]  # the envelope above is right
    for path in (named, old):
        header = tmp_path / (path.stem + ".hpp")
        r = subprocess.run([str(cli), "-q", "export", "-m", str(path), "-o", str(header)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    # the same header (after its first line, which names the model file)
    assert (tmp_path / "named.hpp").read_text().split("\n", 1)[1] == (tmp_path / "old.hpp").read_text().split("\n", 1)[1]
    r = subprocess.run([str(cli), "-q", "export", "-m", str(hostile), "-o", str(tmp_path / "h.hpp")], capture_output=True, text=True)
    assert r.returncode != 0 and "hostile.model: classifier payload: class_names[1]: class name '..' contains '..'" in r.stderr
    with pytest.raises(underfoot.ModelFileError, match=r"hostile\.model: classifier payload: class_names\[1\]"):
        underfoot.load(hostile)


# scikit-learn's parameter names: (estimator with sklearn names, the same with ours)
ALIASES = [
    (underfoot.RandomForestClassifier(n_estimators=7, random_state=3, n_jobs=1),
     underfoot.RandomForestClassifier(num_trees=7, seed=3, threads=1)),
    (underfoot.RandomForestClassifier(num_trees=5, max_depth=None, max_features="sqrt"),
     underfoot.RandomForestClassifier(num_trees=5, max_depth=0, max_features=0)),
    (underfoot.RandomForestClassifier(num_trees=5, max_features=None), underfoot.RandomForestClassifier(num_trees=5, max_features=4)),
    (underfoot.RandomForestClassifier(num_trees=5, max_features=0.5), underfoot.RandomForestClassifier(num_trees=5, max_features=2)),
    (underfoot.RandomForestClassifier(num_trees=5, max_features="log2"), underfoot.RandomForestClassifier(num_trees=5, max_features=2)),
    (underfoot.KNNClassifier(n_neighbors=7, n_jobs=-1), underfoot.KNNClassifier(k=7)),
    (underfoot.DecisionTreeClassifier(max_depth=None, random_state=5), underfoot.DecisionTreeClassifier(max_depth=0, seed=5)),
    (underfoot.SVMClassifier(random_state=4, gamma="scale"), underfoot.SVMClassifier(seed=4, gamma=0.0)),
    (underfoot.SVMClassifier(gamma="auto"), underfoot.SVMClassifier(gamma=0.25)),
    (underfoot.MLPClassifier(hidden_layer_sizes=(8,), learning_rate_init=0.01, max_iter=20, random_state=2, learning_rate="constant"),
     underfoot.MLPClassifier(hidden=(8,), learning_rate=0.01, epochs=20, seed=2)),
    (underfoot.MLPClassifier(hidden_layer_sizes=8, epochs=10, batch_size="auto"),
     underfoot.MLPClassifier(hidden=(8,), epochs=10, batch_size=150)),
    (underfoot.LogisticRegressionClassifier(n_jobs=2, random_state=0), underfoot.LogisticRegressionClassifier()),
    (underfoot.XGBoostClassifier(n_estimators=6, learning_rate=0.2, colsample_bytree=0.8, random_state=3, n_jobs=2, max_depth=None),
     underfoot.XGBoostClassifier(num_rounds=6, eta=0.2, colsample=0.8, seed=3, nthread=2, max_depth=6)),
]


@pytest.mark.parametrize("sk,ours", ALIASES, ids=[f"{type(a).__name__}-{i}" for i, (a, _) in enumerate(ALIASES)])
def test_sklearn_parameter_names(sk, ours, iris):
    """An estimator made with scikit-learn's names is the one made with ours: the same [model] table and
    the same fitted model; get_params, set_params and clone keep the names as given."""
    X, y = iris
    assert sk._table(*X.shape) == ours._table(*X.shape)
    a, b = clone(sk).fit(X, y), clone(ours).fit(X, y)
    assert a.model_.to_json() == b.model_.to_json()
    np.testing.assert_array_equal(a.predict_proba(X), b.predict_proba(X))
    assert clone(sk).get_params() == sk.get_params()
    again = type(sk)().set_params(**sk.get_params())
    assert again.get_params() == sk.get_params()
    assert again._table(*X.shape) == ours._table(*X.shape)


def test_sklearn_names_in_grid_search_and_conflicts(iris):
    X, y = iris
    gs = GridSearchCV(underfoot.KNNClassifier(), {"n_neighbors": [1, 9]}, cv=3).fit(X, y)
    assert gs.best_params_["n_neighbors"] in (1, 9) and gs.best_estimator_.n_neighbors == gs.best_params_["n_neighbors"]
    with pytest.raises(ValueError, match="num_trees=50 and n_estimators=10 set the same parameter; give one of them"):
        underfoot.RandomForestClassifier(num_trees=50, n_estimators=10).fit(X, y)
    underfoot.RandomForestClassifier(num_trees=10, n_estimators=10).fit(X, y)  # the same value twice is fine
    cores = os.cpu_count() or 1
    assert "threads = %d" % cores in underfoot.RandomForestClassifier(n_jobs=-1)._table(*X.shape)
    assert "threads = %d" % max(1, cores - 1) in underfoot.RandomForestClassifier(n_jobs=-2)._table(*X.shape)
    with pytest.raises(ValueError, match="n_jobs: 0 is not a number of threads"):
        underfoot.RandomForestClassifier(n_jobs=0).fit(X, y)
    with pytest.raises(ValueError, match="random_state: the C\\+\\+ trainers take an integer seed"):
        underfoot.RandomForestClassifier(random_state=np.random.RandomState(0)).fit(X, y)
    with pytest.raises(ValueError, match="max_features: 'half' is not"):
        underfoot.RandomForestClassifier(max_features="half").fit(X, y)
    with pytest.raises(ValueError, match="learning_rate: the schedule 'adaptive' is not available"):
        underfoot.MLPClassifier(learning_rate="adaptive").fit(X, y)
    with pytest.raises(underfoot.RecipeError, match="model.max_depth"):
        underfoot.XGBoostClassifier(max_depth=0).fit(X, y)  # xgboost's depth has no "unlimited": None is its default 6


def test_errors_carry_the_cpp_messages(iris):
    X, y = iris
    with pytest.raises(underfoot.RecipeError, match=r"model\.k: 0 is out of range \[1, 1000\]"):
        underfoot.KNNClassifier(k=0).fit(X, y)
    with pytest.raises(underfoot.RecipeError, match=r"model\.num_trees"):
        underfoot.RandomForestClassifier(num_trees=-3).fit(X, y)
    bad = X.copy()
    bad[7, 2] = np.nan
    with pytest.raises(ValueError, match=r"row 7.*col(umn)? 2|column 2.*row 7"):
        underfoot.GaussianNBClassifier().fit(bad, y)
    with pytest.raises(NotFittedError):
        underfoot.KNNClassifier().predict(X)
    m = underfoot.KNNClassifier().fit(X, y)
    with pytest.raises(ValueError, match="X has 3 features, but KNNClassifier is expecting 4 features"):
        m.predict(X[:, :3])  # sklearn's check, as for its own estimators
    with pytest.raises(ValueError, match="X has 3 features, but the classifier was fitted with 4"):
        m.model_.predict(np.ascontiguousarray(X[:, :3]))  # the binding's own check underneath
    with pytest.raises(ValueError, match="Expected 2D array, got 1D array"):
        m.predict(X[0])
    with pytest.raises(ValueError, match="X: expected a 2-D array"):
        m.model_.predict(X[0])
    with pytest.raises(TypeError, match="cannot be a model parameter"):
        underfoot.KNNClassifier(k={"a": 1}).fit(X, y)


def test_no_copy_of_a_contiguous_float64_input(iris):
    """A C-contiguous float64 X reaches C++ as is (numpy shares the buffer, nothing is converted)."""
    X, y = iris
    est = underfoot.GaussianNBClassifier()
    assert est._check_X(X) is X
    Xf = X.astype(np.float32)
    assert est._check_X(Xf).dtype == np.float64



# scikit-learn's own estimator checks (sklearn.utils.estimator_checks, 1.2), every one of them.
# One deviation: fitting one sample is refused by the C++ trainers with their own messages, which do
# not contain the phrases the check looks for ("1 sample", ...); those messages are asserted below.
CHECKED = [
    underfoot.GaussianNBClassifier(),
    underfoot.KNNClassifier(),
    underfoot.RandomForestClassifier(num_trees=10),
    underfoot.DecisionTreeClassifier(),
    underfoot.LogisticRegressionClassifier(),
    underfoot.SVMClassifier(),
    underfoot.XGBoostClassifier(num_rounds=10),
    underfoot.MLPClassifier(hidden=(16,), epochs=100),
]
ONE_SAMPLE_MESSAGE = {
    "GaussianNBClassifier": "variance of feature 0 in class 0 is 0 even after smoothing",
    "KNNClassifier": "k = 3 must be in 1..min(kMaxK = 64, rows = 1)",
}


@pytest.mark.parametrize("est", CHECKED, ids=[type(e).__name__ for e in CHECKED])
def test_sklearn_estimator_checks(est):
    import warnings

    from sklearn.utils.estimator_checks import check_estimator

    name = type(est).__name__
    failed = []
    for e, check in check_estimator(est, generate_only=True):
        check_name = getattr(check, "func", check).__name__
        if check_name == "check_fit2d_1sample" and name in ONE_SAMPLE_MESSAGE:
            with pytest.raises(ValueError, match=re.escape(ONE_SAMPLE_MESSAGE[name])):
                clone(e).fit(np.random.default_rng(0).random((1, 10)), np.array([1]))
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                check(e)
        except unittest.SkipTest:
            # scikit-learn skips a check whose optional dependency is missing (pandas: not among
            # the Debian packages scripts/install_deps.sh installs).
            continue
        except Exception as ex:  # noqa: BLE001 - collect every failing check, then report them all
            failed.append(f"{check_name}: {str(ex).splitlines()[0] if str(ex) else type(ex).__name__}")
    assert not failed, "\n".join(failed)
