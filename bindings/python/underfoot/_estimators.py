"""scikit-learn estimators over the C++ classifiers (docs/python.md).

Each class is a thin scikit-learn ``BaseEstimator`` + ``ClassifierMixin``: its constructor
arguments are the keys of a recipe's ``[model]`` table (docs/recipes.md) with the same defaults,
``fit`` writes them as that table's text and hands it to the C++ parser, so a parameter that is
out of range is refused with the recipe's message (``underfoot.RecipeError``, a ``ValueError``).
Labels may be any values numpy can sort; they are mapped to 0..k-1 and back (``classes_``).
X is used in place when it is a C-contiguous float64 array, converted once otherwise.
Input is validated as every scikit-learn estimator does (``_validate_data``: 2-D, not sparse, not
complex, the number of features seen in fit); NaN or Inf in X is refused with sklearn's wording
and the place (``Input X contains NaN: X[row 3, column 1] = nan is not finite``).

scikit-learn's parameter names are accepted too (``_aliases``), so code written for sklearn runs
unchanged: ``n_estimators`` (num_trees / num_rounds), ``random_state`` (seed), ``n_jobs``
(threads / nthread; -1 = every core, -2 = all but one, as joblib), ``n_neighbors`` (k),
``hidden_layer_sizes``, ``learning_rate_init``, ``max_iter`` (MLP epochs), ``learning_rate`` and
``colsample_bytree`` (xgboost), ``max_depth=None`` (unlimited; xgboost: its default 6, as
xgboost's own sklearn API), ``max_features="sqrt"|"log2"|None|fraction``, ``gamma="scale"|"auto"``,
``batch_size="auto"``. An alias left at None does nothing; given, it sets its parameter (giving
both with different values is refused). ``n_jobs`` (kNN, logistic regression) and
``random_state`` (logistic regression) are accepted where sklearn has them and change nothing
here (one thread; L-BFGS draws no random numbers).

Model files keep the class names (string labels) and feature names (``feature_names_in_``: from a
DataFrame, or ``fit(X, y, feature_names=[...])``); ``load`` gives them back.
"""

from __future__ import annotations

import inspect
import json
import math
import numbers
import os
import warnings

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted

from . import _underfoot as _core

__all__ = [
    "RandomForestClassifier",
    "GaussianNBClassifier",
    "KNNClassifier",
    "SVMClassifier",
    "MLPClassifier",
    "LogisticRegressionClassifier",
    "DecisionTreeClassifier",
    "XGBoostClassifier",
    "KNNVoteClassifier",
    "model_table",
]


def _toml_value(name, value):
    """A parameter value as TOML text; refuses what a [model] table cannot hold."""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(name, v) for v in value) + "]"
    raise TypeError(f"parameter {name!r}: {type(value).__name__} {value!r} cannot be a model parameter")


def model_table(model_type, params):
    """The text of a recipe [model] table (without its header) for ``model_type`` and ``params``."""
    lines = [f"type = {_toml_value('type', model_type)}"]
    lines += [f"{k} = {_toml_value(k, v)}" for k, v in params.items()]
    return "\n".join(lines) + "\n"


def _n_jobs(value):
    """joblib's meaning of n_jobs: a positive count, or -1 = every core, -2 = all but one, ..."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"n_jobs: expected an integer or None, got {value!r}")
    value = int(value)
    if value == 0:
        raise ValueError("n_jobs: 0 is not a number of threads (a positive count, -1 = every core, or None)")
    if value < 0:
        return max(1, (os.cpu_count() or 1) + 1 + value)
    return value


def _seed(value):
    """random_state as the C++ trainers' integer seed."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ValueError(f"random_state: the C++ trainers take an integer seed (or None for the default); got {value!r}")
    return int(value)


def _same(a, b):
    norm = lambda v: tuple(v) if isinstance(v, (list, tuple, np.ndarray)) else v  # noqa: E731
    return norm(a) == norm(b)


class _UnderfootClassifier(ClassifierMixin, BaseEstimator):
    """Shared fit / predict of the estimators; subclasses set ``_type`` and their parameters."""

    _type = ""
    _rename = {}  # Python parameter name -> [model] table key (``lambda`` is a Python keyword)
    _aliases = {}  # scikit-learn's parameter name -> ours (``n_estimators`` -> ``num_trees``)
    _no_effect = ()  # scikit-learn parameters accepted that change nothing here
    _none_means = {}  # parameter -> the value None stands for (``max_depth``: 0 = unlimited)
    _alias_values = {"n_jobs": _n_jobs, "random_state": _seed}
    _fixed = {}  # [model] keys this estimator always writes (a recipe's choice that has no meaning here)

    @classmethod
    def _native_param_names(cls):
        """The parameters of the C++ model (the [model] table's keys, before renaming)."""
        return [n for n in cls._get_param_names() if n not in cls._aliases and n not in cls._no_effect]

    def _prepare(self, params, defaults):
        """Hook: sklearn values of our own parameters that must be read before the aliases apply."""
        return params

    def _resolve(self, params, n_samples, n_features):
        """Hook: values that depend on the data (``max_features="sqrt"``, ``gamma="auto"``)."""
        return params

    def _model_params(self, n_samples, n_features):
        """The C++ model's parameters: aliases resolved, None replaced, data-dependent values computed."""
        defaults = inspect.signature(type(self).__init__).parameters
        params = self._prepare(self.get_params(deep=False), defaults)
        for alias, native in self._aliases.items():
            value = params.pop(alias)
            if value is None:
                continue
            convert = self._alias_values.get(alias)
            value = convert(value) if convert else value
            if not _same(params[native], defaults[native].default) and not _same(params[native], value):
                raise ValueError(f"{type(self).__name__}: {native}={params[native]!r} and {alias}={value!r} set the same parameter; "
                                 f"give one of them")
            params[native] = value
        for name in self._no_effect:
            params.pop(name)
        for name, value in self._none_means.items():
            if params[name] is None:
                params[name] = value
        return self._resolve(params, n_samples, n_features)

    def _table(self, n_samples=0, n_features=0):
        params = {self._rename.get(k, k): v for k, v in self._model_params(n_samples, n_features).items()}
        return model_table(self._type, {**params, **self._fixed})

    def _finite(self, X):
        """Refuses NaN and Inf in X with sklearn's wording and the C++ code's place (row, column)."""
        if not np.isfinite(X).all():
            r, c = np.argwhere(~np.isfinite(X))[0]
            what = "NaN" if np.isnan(X[r, c]) else "infinity"
            raise ValueError(f"Input X contains {what}: X[row {r}, column {c}] = {X[r, c]} is not finite")
        return X

    def _check_X(self, X):
        """X for predict: 2-D, float64, C-contiguous (no copy when it already is), finite, as many features as in fit."""
        X = self._validate_data(X, reset=False, dtype=np.float64, order="C", force_all_finite=False)
        return self._finite(X)

    def _check_feature_names(self, X, *, reset):
        # Names given to fit as a list (or kept by a model file): a plain array carries no names to
        # compare with, which is not the mismatch sklearn warns about.
        if not reset and getattr(self, "_feature_names_given", False) and not hasattr(X, "columns"):
            return
        super()._check_feature_names(X, reset=reset)

    def fit(self, X, y, feature_names=None):
        """Fit on X (rows x features) and labels y of any sortable type. ``feature_names``: one name
        per column (``feature_names_in_``, kept by ``save``); a DataFrame's columns are used otherwise."""
        X, y = self._validate_data(X, y, dtype=np.float64, order="C", force_all_finite=False)
        self._finite(X)
        check_classification_targets(y)
        self._feature_names_given = False
        if feature_names is not None:
            names = np.asarray(list(feature_names), dtype=object)
            if names.ndim != 1 or len(names) != X.shape[1] or not all(isinstance(n, str) for n in names):
                raise ValueError(f"feature_names: expected {X.shape[1]} strings (one per column of X), got {list(feature_names)!r}")
            self.feature_names_in_ = names
            self._feature_names_given = True
        self.classes_, encoded = np.unique(y, return_inverse=True)
        model = _core.Classifier(self._table(*X.shape), type(self).__name__)
        model.fit(X, encoded.astype(np.int32), len(self.classes_))
        self.model_ = model
        return self

    def predict_proba(self, X):
        check_is_fitted(self, "model_")
        return self.model_.predict_proba(self._check_X(X))

    def predict(self, X):
        check_is_fitted(self, "model_")
        return self.classes_[self.model_.predict(self._check_X(X))]

    def _file_class_names(self):
        """classes_ as the model file's class names: strings are kept; 0..k-1 need none."""
        classes = list(self.classes_)
        if all(isinstance(c, str) for c in classes):
            return [str(c) for c in classes]
        if np.issubdtype(np.asarray(self.classes_).dtype, np.integer) and np.array_equal(self.classes_, np.arange(len(classes))):
            return []
        warnings.warn(f"{type(self).__name__}.save: the labels {classes!r} are not strings; the model file keeps their order only "
                      f"(load gives 0..{len(classes) - 1} unless classes= is passed)", UserWarning, stacklevel=3)
        return []

    def save(self, path):
        """Write the fitted model as an underfoot model file (kind 'classifier'); the CLI reads it. String
        class labels and ``feature_names_in_`` are kept in the file (the names must pass the names rule
        of docs/formats.md, else underfoot.ModelFileError)."""
        check_is_fitted(self, "model_")
        features = getattr(self, "feature_names_in_", None)
        self.model_.save(str(path), class_names=self._file_class_names(),
                         feature_names=[] if features is None else [str(f) for f in features])

    @classmethod
    def load(cls, path, classes=None):
        """An estimator around a model file written by ``save`` or the CLI; ``classes`` are its labels
        (default: the class names the file keeps, else 0..k-1)."""
        return cls._from_model(_core.Classifier.load(str(path)), path, classes)

    @classmethod
    def _from_model(cls, model, path, classes):
        """An estimator around a loaded ``underfoot.Classifier`` (``load``, ``underfoot.load``)."""
        if model.kind != cls._type:
            raise ValueError(f"{path}: holds a '{model.kind}' model, not a '{cls._type}' one")
        params = model.params
        names = cls._native_param_names()
        inverse = {v: k for k, v in cls._rename.items()}
        est = cls(**{inverse.get(k, k): v for k, v in params.items() if inverse.get(k, k) in names})
        est.model_ = model
        if classes is not None:
            est.classes_ = np.asarray(classes)
        elif model.class_names is not None:
            est.classes_ = np.asarray(model.class_names)
        else:
            est.classes_ = np.arange(model.num_classes)
        if len(est.classes_) != model.num_classes:
            raise ValueError(f"{len(est.classes_)} class labels given, the model has {model.num_classes} classes")
        est.n_features_in_ = model.dim
        est._feature_names_given = model.feature_names is not None
        if est._feature_names_given:
            est.feature_names_in_ = np.asarray(model.feature_names, dtype=object)
        return est

    def _more_tags(self):
        return {"requires_y": True}


def _max_features(value, n_features):
    """sklearn's max_features as the forest's feature count (0 = sqrt of the features)."""
    if isinstance(value, str):
        if value == "sqrt":
            return 0
        if value == "log2":
            return max(1, int(math.log2(n_features))) if n_features > 0 else 0
        raise ValueError(f"max_features: {value!r} is not 'sqrt', 'log2', None, a count or a fraction in (0, 1]")
    if value is None:
        return n_features
    if isinstance(value, numbers.Real) and not isinstance(value, numbers.Integral):
        if not 0.0 < value <= 1.0:
            raise ValueError(f"max_features: the fraction {value!r} must be in (0, 1]")
        return max(1, int(value * n_features))
    return value


class RandomForestClassifier(_UnderfootClassifier):
    """Random forest (Breiman 2001; the trainer of docs/models.md), probabilities = hard vote shares (votes / trees).

    scikit-learn names: n_estimators (num_trees), random_state (seed), n_jobs (threads),
    max_depth=None (unlimited), max_features='sqrt' | 'log2' | None | a fraction."""

    _type = "random_forest"
    _aliases = {"n_estimators": "num_trees", "random_state": "seed", "n_jobs": "threads"}
    _none_means = {"max_depth": 0}

    def __init__(self, num_trees=100, max_depth=0, min_samples_split=2, min_samples_leaf=1, max_features=0, bootstrap=True, seed=1,
                 threads=2, n_estimators=None, random_state=None, n_jobs=None):
        self.num_trees = num_trees
        self.max_depth = max_depth
        self.min_samples_split = min_samples_split
        self.min_samples_leaf = min_samples_leaf
        self.max_features = max_features
        self.bootstrap = bootstrap
        self.seed = seed
        self.threads = threads
        self.n_estimators = n_estimators
        self.random_state = random_state
        self.n_jobs = n_jobs

    def _resolve(self, params, n_samples, n_features):
        params["max_features"] = _max_features(params["max_features"], n_features)
        return params

    @property
    def feature_importances_(self):
        check_is_fitted(self, "model_")
        return self.model_.feature_importances


class GaussianNBClassifier(_UnderfootClassifier):
    """Gaussian naive Bayes with scikit-learn's variance smoothing."""

    _type = "gaussian_nb"

    def __init__(self, var_smoothing=1e-9):
        self.var_smoothing = var_smoothing


class KNNClassifier(_UnderfootClassifier):
    """k nearest neighbours (Euclidean; ties to the earlier row), optionally on z-scored features;
    ``precision="float"`` keeps the rows in float32 and measures in float32, as an exported model does;
    ``references="class_means"`` keeps one mean pattern per class instead of every row.

    scikit-learn names: n_neighbors (k); n_jobs is accepted and changes nothing (one thread)."""

    _type = "knn"
    _aliases = {"n_neighbors": "k"}
    _no_effect = ("n_jobs",)

    def __init__(self, k=3, standardize=True, precision="double", references="rows", n_neighbors=None, n_jobs=None):
        self.k = k
        self.standardize = standardize
        self.precision = precision
        self.references = references
        self.n_neighbors = n_neighbors
        self.n_jobs = n_jobs


class KNNVoteClassifier(_UnderfootClassifier):
    """The foot-force method's fused vote: one kNN per group of feature columns (``groups``: the
    group 0..G-1 of each column; empty: one group of every column, the plain kNN), fused per row by
    the method's rule (the class most groups confirm, else the most predicted class, else a draw
    seeded by ``seed`` and the row). predict_proba gives the groups' mean vote shares, so predict
    can differ from its argmax. A recipe fills the groups from its feature names (``vote_by``,
    docs/recipes.md); here they are given."""

    _type = "knn_vote"
    _aliases = {"n_neighbors": "k", "random_state": "seed"}
    _no_effect = ("n_jobs",)
    _fixed = {"vote_by": "given"}

    def __init__(self, k=3, standardize=True, groups=(), seed=1, precision="double", references="rows", n_neighbors=None,
                 random_state=None, n_jobs=None):
        self.k = k
        self.standardize = standardize
        self.groups = groups
        self.seed = seed
        self.precision = precision
        self.references = references
        self.n_neighbors = n_neighbors
        self.random_state = random_state
        self.n_jobs = n_jobs

    def _resolve(self, params, n_samples, n_features):
        if len(params["groups"]) == 0:
            del params["groups"]  # a [model] table writes no empty list: the default, one group
        return params


class SVMClassifier(_UnderfootClassifier):
    """RBF C-SVC by libsvm with Platt probabilities (``seed`` seeds their internal cross-validation); gamma 0 means
    1 / (features x variance), sklearn's 'scale'.

    scikit-learn names: random_state (seed), gamma='scale' (0) | 'auto' (1 / features)."""

    _type = "svm"
    _aliases = {"random_state": "seed"}

    def __init__(self, C=1.0, gamma=0.0, standardize=True, seed=1, random_state=None):
        self.C = C
        self.gamma = gamma
        self.standardize = standardize
        self.seed = seed
        self.random_state = random_state

    def _resolve(self, params, n_samples, n_features):
        gamma = params["gamma"]
        if isinstance(gamma, str):
            if gamma == "scale":
                params["gamma"] = 0.0
            elif gamma == "auto":
                params["gamma"] = 1.0 / n_features if n_features > 0 else 0.0
            else:
                raise ValueError(f"gamma: {gamma!r} is not 'scale', 'auto' or a number >= 0")
        return params


class MLPClassifier(_UnderfootClassifier):
    """ReLU network with softmax output trained by Adam with dropout.

    scikit-learn names: hidden_layer_sizes (hidden), learning_rate_init (learning_rate), max_iter
    (epochs), random_state (seed), batch_size='auto' (min(200, rows)), learning_rate='constant'
    (sklearn's schedule name; the step is learning_rate_init)."""

    _type = "mlp"
    _aliases = {"hidden_layer_sizes": "hidden", "learning_rate_init": "learning_rate", "max_iter": "epochs", "random_state": "seed"}

    def __init__(self, hidden=(32, 32), dropout=0.05, learning_rate=1e-3, alpha=1e-4, batch_size=32, epochs=200, standardize=True,
                 seed=1, hidden_layer_sizes=None, learning_rate_init=None, max_iter=None, random_state=None):
        self.hidden = hidden
        self.dropout = dropout
        self.learning_rate = learning_rate
        self.alpha = alpha
        self.batch_size = batch_size
        self.epochs = epochs
        self.standardize = standardize
        self.seed = seed
        self.hidden_layer_sizes = hidden_layer_sizes
        self.learning_rate_init = learning_rate_init
        self.max_iter = max_iter
        self.random_state = random_state

    def fit(self, X, y, feature_names=None):
        super().fit(X, y, feature_names=feature_names)
        self.n_iter_ = int(self.model_.params["epochs"])  # epochs run (every one: no early stopping), as sklearn's
        return self

    def _prepare(self, params, defaults):
        # sklearn's learning_rate is the step schedule ('constant'; the step is learning_rate_init);
        # Adam's step here is constant.
        if isinstance(params["learning_rate"], str):
            if params["learning_rate"] != "constant":
                raise ValueError(f"learning_rate: the schedule {params['learning_rate']!r} is not available; the Adam step is "
                                 f"constant ('constant', with learning_rate_init as the step)")
            params["learning_rate"] = defaults["learning_rate"].default
        return params

    def _resolve(self, params, n_samples, n_features):
        if isinstance(params["batch_size"], str):
            if params["batch_size"] != "auto":
                raise ValueError(f"batch_size: {params['batch_size']!r} is not 'auto' or a count")
            params["batch_size"] = max(1, min(200, n_samples))
        if isinstance(params["hidden"], numbers.Integral):
            params["hidden"] = (params["hidden"],)  # sklearn takes hidden_layer_sizes=100 for one layer
        return params


class LogisticRegressionClassifier(_UnderfootClassifier):
    """Multinomial L2 logistic regression (scikit-learn's objective) fitted by L-BFGS.

    scikit-learn names: n_jobs and random_state are accepted and change nothing (L-BFGS, one thread)."""

    _type = "logistic_regression"
    _no_effect = ("n_jobs", "random_state")

    def __init__(self, C=1.0, max_iter=10000, standardize=True, n_jobs=None, random_state=None):
        self.C = C
        self.max_iter = max_iter
        self.standardize = standardize
        self.n_jobs = n_jobs
        self.random_state = random_state

    def fit(self, X, y, feature_names=None):
        super().fit(X, y, feature_names=feature_names)
        self.n_iter_ = np.array([json.loads(self.model_.to_json())["iterations"]])  # L-BFGS iterations, as sklearn's
        return self


class DecisionTreeClassifier(_UnderfootClassifier):
    """One CART tree; probabilities are the leaf's class fractions.

    scikit-learn names: random_state (seed), max_depth=None (unlimited)."""

    _type = "decision_tree"
    _aliases = {"random_state": "seed"}
    _none_means = {"max_depth": 0}

    def __init__(self, max_depth=0, min_samples_split=2, min_samples_leaf=1, max_bins=256, seed=1, random_state=None):
        self.max_depth = max_depth
        self.min_samples_split = min_samples_split
        self.min_samples_leaf = min_samples_leaf
        self.max_bins = max_bins
        self.seed = seed
        self.random_state = random_state

    @property
    def feature_importances_(self):
        check_is_fitted(self, "model_")
        return self.model_.feature_importances


class XGBoostClassifier(_UnderfootClassifier):
    """Gradient-boosted trees by libxgboost (multi:softprob); ``reg_lambda`` is the table's ``lambda``.

    xgboost's scikit-learn names: n_estimators (num_rounds), learning_rate (eta), colsample_bytree
    (colsample), random_state (seed), n_jobs (nthread), max_depth=None (xgboost's default 6)."""

    _type = "xgboost"
    _rename = {"reg_lambda": "lambda"}
    _aliases = {"n_estimators": "num_rounds", "learning_rate": "eta", "colsample_bytree": "colsample", "random_state": "seed",
                "n_jobs": "nthread"}
    _none_means = {"max_depth": 6}

    def __init__(self, num_rounds=100, max_depth=6, eta=0.3, subsample=1.0, colsample=1.0, min_child_weight=1.0, reg_lambda=1.0, seed=1,
                 nthread=1, tree_method="hist", n_estimators=None, learning_rate=None, colsample_bytree=None, random_state=None,
                 n_jobs=None):
        self.num_rounds = num_rounds
        self.max_depth = max_depth
        self.eta = eta
        self.subsample = subsample
        self.colsample = colsample
        self.min_child_weight = min_child_weight
        self.reg_lambda = reg_lambda
        self.seed = seed
        self.nthread = nthread
        self.tree_method = tree_method
        self.n_estimators = n_estimators
        self.learning_rate = learning_rate
        self.colsample_bytree = colsample_bytree
        self.random_state = random_state
        self.n_jobs = n_jobs
