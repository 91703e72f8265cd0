"""Underfoot: terrain and surface recognition from a robot's own body signals (docs/python.md).

The C++ library through pybind11 (``underfoot._underfoot``), with numpy arrays in and out:
scikit-learn estimators over every host classifier, model files shared with the ``underfoot``
command-line tool, and the errors of the C++ code as Python exceptions with the same messages.
"""

from . import _underfoot
from ._estimators import (
    DecisionTreeClassifier,
    GaussianNBClassifier,
    KNNClassifier,
    LogisticRegressionClassifier,
    MLPClassifier,
    RandomForestClassifier,
    SVMClassifier,
    XGBoostClassifier,
    model_table,
)
from ._underfoot import Classifier, ModelFileError, RecipeError, model_params
from ._underfoot import descriptors, evaluation, filters, recipes, sim
from ._underfoot.recipes import DataError

__all__ = [
    "Classifier",
    "DataError",
    "DecisionTreeClassifier",
    "GaussianNBClassifier",
    "KNNClassifier",
    "LogisticRegressionClassifier",
    "MLPClassifier",
    "ModelFileError",
    "RandomForestClassifier",
    "RecipeError",
    "SVMClassifier",
    "XGBoostClassifier",
    "descriptors",
    "evaluation",
    "filters",
    "model_params",
    "model_table",
    "recipes",
    "sim",
]
