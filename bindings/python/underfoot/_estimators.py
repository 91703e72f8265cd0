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
"""

from __future__ import annotations

import json
import math
import numbers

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


class _UnderfootClassifier(ClassifierMixin, BaseEstimator):
    """Shared fit / predict of the estimators; subclasses set ``_type`` and their parameters."""

    _type = ""
    _rename = {}  # Python parameter name -> [model] table key (``lambda`` is a Python keyword)

    def _table(self):
        params = {self._rename.get(k, k): v for k, v in self.get_params(deep=False).items()}
        return model_table(self._type, params)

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

    def fit(self, X, y):
        X, y = self._validate_data(X, y, dtype=np.float64, order="C", force_all_finite=False)
        self._finite(X)
        check_classification_targets(y)
        self.classes_, encoded = np.unique(y, return_inverse=True)
        model = _core.Classifier(self._table(), type(self).__name__)
        model.fit(X, encoded.astype(np.int32), len(self.classes_))
        self.model_ = model
        return self

    def predict_proba(self, X):
        check_is_fitted(self, "model_")
        return self.model_.predict_proba(self._check_X(X))

    def predict(self, X):
        check_is_fitted(self, "model_")
        return self.classes_[self.model_.predict(self._check_X(X))]

    def save(self, path):
        """Write the fitted model as an underfoot model file (kind 'classifier'); the CLI reads it."""
        check_is_fitted(self, "model_")
        self.model_.save(str(path))

    @classmethod
    def load(cls, path, classes=None):
        """An estimator around a model file written by ``save`` or the CLI; ``classes`` are its labels
        (default 0..k-1)."""
        model = _core.Classifier.load(str(path))
        if model.kind != cls._type:
            raise ValueError(f"{path}: holds a '{model.kind}' model, not a '{cls._type}' one")
        params = model.params
        names = cls._get_param_names()
        inverse = {v: k for k, v in cls._rename.items()}
        est = cls(**{inverse.get(k, k): v for k, v in params.items() if inverse.get(k, k) in names})
        est.model_ = model
        est.classes_ = np.arange(model.num_classes) if classes is None else np.asarray(classes)
        if len(est.classes_) != model.num_classes:
            raise ValueError(f"{len(est.classes_)} class labels given, the model has {model.num_classes} classes")
        est.n_features_in_ = model.dim
        return est

    def _more_tags(self):
        return {"requires_y": True}


class RandomForestClassifier(_UnderfootClassifier):
    """Random forest (Breiman 2001; the trainer of docs/models.md), probabilities = mean leaf fractions."""

    _type = "random_forest"

    def __init__(self, num_trees=100, max_depth=0, min_samples_split=2, min_samples_leaf=1, max_features=0, bootstrap=True, seed=1,
                 threads=2):
        self.num_trees = num_trees
        self.max_depth = max_depth
        self.min_samples_split = min_samples_split
        self.min_samples_leaf = min_samples_leaf
        self.max_features = max_features
        self.bootstrap = bootstrap
        self.seed = seed
        self.threads = threads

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
    """k nearest neighbours (Euclidean; ties to the earlier row), optionally on z-scored features."""

    _type = "knn"

    def __init__(self, k=3, standardize=True):
        self.k = k
        self.standardize = standardize


class SVMClassifier(_UnderfootClassifier):
    """RBF C-SVC by libsvm with Platt probabilities (``seed`` seeds their internal cross-validation); gamma 0 means
    1 / (features x variance), sklearn's 'scale'."""

    _type = "svm"

    def __init__(self, C=1.0, gamma=0.0, standardize=True, seed=1):
        self.C = C
        self.gamma = gamma
        self.standardize = standardize
        self.seed = seed


class MLPClassifier(_UnderfootClassifier):
    """ReLU network with softmax output trained by Adam with dropout."""

    _type = "mlp"

    def __init__(self, hidden=(32, 32), dropout=0.05, learning_rate=1e-3, alpha=1e-4, batch_size=32, epochs=200, standardize=True,
                 seed=1):
        self.hidden = hidden
        self.dropout = dropout
        self.learning_rate = learning_rate
        self.alpha = alpha
        self.batch_size = batch_size
        self.epochs = epochs
        self.standardize = standardize
        self.seed = seed


class LogisticRegressionClassifier(_UnderfootClassifier):
    """Multinomial L2 logistic regression (scikit-learn's objective) fitted by L-BFGS."""

    _type = "logistic_regression"

    def __init__(self, C=1.0, max_iter=10000, standardize=True):
        self.C = C
        self.max_iter = max_iter
        self.standardize = standardize

    def fit(self, X, y):
        super().fit(X, y)
        self.n_iter_ = np.array([json.loads(self.model_.to_json())["iterations"]])  # L-BFGS iterations, as sklearn's
        return self


class DecisionTreeClassifier(_UnderfootClassifier):
    """One CART tree; probabilities are the leaf's class fractions."""

    _type = "decision_tree"

    def __init__(self, max_depth=0, min_samples_split=2, min_samples_leaf=1, max_bins=256, seed=1):
        self.max_depth = max_depth
        self.min_samples_split = min_samples_split
        self.min_samples_leaf = min_samples_leaf
        self.max_bins = max_bins
        self.seed = seed

    @property
    def feature_importances_(self):
        check_is_fitted(self, "model_")
        return self.model_.feature_importances


class XGBoostClassifier(_UnderfootClassifier):
    """Gradient-boosted trees by libxgboost (multi:softprob); ``reg_lambda`` is the table's ``lambda``."""

    _type = "xgboost"
    _rename = {"reg_lambda": "lambda"}

    def __init__(self, num_rounds=100, max_depth=6, eta=0.3, subsample=1.0, colsample=1.0, min_child_weight=1.0, reg_lambda=1.0, seed=1,
                 nthread=1, tree_method="hist"):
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
