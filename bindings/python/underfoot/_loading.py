"""underfoot.load: any model file Python can use, by the kind its header names (docs/python.md)."""

from __future__ import annotations

import os

from . import _estimators
from . import _underfoot as _core

__all__ = ["load"]

# Every estimator class by its model type (one per C++ classifier kind: test_estimators checks).
_ESTIMATORS = {cls._type: cls for cls in _estimators._UnderfootClassifier.__subclasses__()}


def load(path, classes=None):
    """The model in an underfoot model file:

    - kind ``recipe_model`` (``underfoot train --recipe``, ``RecipeModel.save``): a ``RecipeModel``;
    - kind ``classifier`` (``Estimator.save``, the CLI's classifier files): the fitted scikit-learn
      estimator of its model type (``RandomForestClassifier``, ...), with the class and feature names
      the file keeps (``classes`` overrides the labels, as ``Estimator.load``).

    Other kinds (foot_force, impact_pad, wheel_energy, surface databases) are the CLI's; they raise
    ``underfoot.ModelFileError`` saying so, as does a file that is not a model file.
    """
    path = os.fspath(path)
    kind = _core.model_file_kind(path)
    if kind == "recipe_model":
        if classes is not None:
            raise ValueError(f"{path}: a recipe model's classes are its recipe's; classes= is for classifier files")
        return _core.RecipeModel.load(path)
    if kind == "classifier":
        model = _core.Classifier.load(path)
        return _ESTIMATORS[model.kind]._from_model(model, path, classes)
    raise _core.ModelFileError(f"{path}: a '{kind}' model; underfoot.load reads 'recipe_model' and 'classifier' files (the CLI's "
                               f"evaluate, stream and export take the others)")
