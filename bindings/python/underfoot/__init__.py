"""Underfoot: terrain and surface recognition from a robot's own body signals (docs/python.md).

The C++ library through pybind11 (``underfoot._underfoot``), with numpy arrays in and out:
scikit-learn estimators over every host classifier, model files shared with the ``underfoot``
command-line tool, recipe models (``RecipeModel``: train, save, load, predict a recording, and
``RecipeStream``, the live recognizer) and the errors of the C++ code as Python exceptions with the
same messages.
"""

from . import _underfoot
from ._estimators import (
    DecisionTreeClassifier,
    GaussianNBClassifier,
    KNNClassifier,
    KNNVoteClassifier,
    LogisticRegressionClassifier,
    MLPClassifier,
    RandomForestClassifier,
    SVMClassifier,
    XGBoostClassifier,
    model_table,
)
from ._loading import load
from ._underfoot import Classifier, ModelFileError, OutputFileError, RecipeError, RecipeModel, RecipeStream, model_file_kind, model_params
from ._underfoot import descriptors, evaluation, filters, recipes, sim
from ._underfoot.recipes import DataError

#: The version of the C++ project (CMake's project version), as ``underfoot --version`` prints it.
__version__ = _underfoot.__version__
__license__ = "BSD-3-Clause"

__all__ = [
    "Classifier",
    "DataError",
    "DecisionTreeClassifier",
    "GaussianNBClassifier",
    "KNNClassifier",
    "KNNVoteClassifier",
    "LogisticRegressionClassifier",
    "MLPClassifier",
    "ModelFileError",
    "OutputFileError",
    "RandomForestClassifier",
    "RecipeError",
    "RecipeModel",
    "RecipeStream",
    "SVMClassifier",
    "XGBoostClassifier",
    "descriptors",
    "evaluation",
    "filters",
    "load",
    "model_file_kind",
    "model_params",
    "model_table",
    "recipes",
    "sim",
]
