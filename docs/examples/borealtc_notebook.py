# %% [markdown]
# # BorealTC from Python: recipe, windows, grouped cross-validation, confusion matrix
#
# The BorealTC recordings (a Husky A200 on five terrains; ../shared/data/INDEX.md) read through the
# Python bindings: `underfoot.recipes` loads `recipes/borealtc.toml` and cuts the runs into windows
# with the recipe's features (the same code and numbers as `underfoot evaluate --recipe`); a
# scikit-learn-style `underfoot.RandomForestClassifier` is cross-validated with folds grouped by run
# (sklearn `GroupKFold` + `cross_val_predict`: no window of a test run is ever in training), and the
# confusion matrix is drawn with matplotlib.
#
# Cells are separated by `# %%` (VS Code, Jupytext, Spyder run them one by one). As a script:
#
#     PYTHONPATH=build/release/python /usr/bin/python3 docs/examples/borealtc_notebook.py [out.png]
#
# writes the figure to out.png (default /tmp/borealtc_confusion.png).

# %%
import pathlib
import sys
import time

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt
import numpy as np
from sklearn.metrics import accuracy_score, confusion_matrix
from sklearn.model_selection import GroupKFold, cross_val_predict

import underfoot
from underfoot import recipes

REPO = pathlib.Path(__file__).resolve().parents[2]
RECIPE = REPO / "recipes" / "borealtc.toml"
DATA = REPO.parent / "shared" / "data" / "borealtc_husky"
PNG = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path("/tmp/borealtc_confusion.png")

# %% [markdown]
# ## The recipe
# Streams, clock, windows and features as the TOML file states them.

# %%
recipe = recipes.load_recipe(RECIPE)
classes = recipe["classes"]
print(f"recipe {recipe['name']}: classes {', '.join(classes)}")
print(f"streams: {', '.join(s['name'] for s in recipe['streams'])}; clock {recipe['clock_rate_hz']:g} Hz; "
      f"windows {recipe['window_s']:g} s every {recipe['hop_s']:g} s; {len(recipe['feature_names'])} features")

# %% [markdown]
# ## Windows
# The "full" view: the runs that have both the wheel and the IMU stream, on every feature.
# `groups` is the run index of each window, which is what grouped cross-validation needs.

# %%
t0 = time.perf_counter()
w = recipes.windows(RECIPE, DATA, view="full")
X, y, groups = w["X"], w["y"], w["groups"]
print(f"{X.shape[0]} windows x {X.shape[1]} features from {len(np.unique(groups))} runs "
      f"({time.perf_counter() - t0:.1f} s)")
for c, name in enumerate(classes):
    print(f"  {name:<11} {np.count_nonzero(y == c):6d} windows in {len(np.unique(groups[y == c])):2d} runs")

# %% [markdown]
# ## Cross-validation grouped by run
# Five folds of whole runs; every window is predicted by the forest that never saw its run.

# %%
t0 = time.perf_counter()
model = underfoot.RandomForestClassifier(num_trees=50, seed=1)
predicted = cross_val_predict(model, X, y, groups=groups, cv=GroupKFold(n_splits=5))
accuracy = accuracy_score(y, predicted)
print(f"grouped by run, 5 folds: accuracy {100 * accuracy:.1f} % ({time.perf_counter() - t0:.1f} s)")

# %% [markdown]
# ## Confusion matrix
# Rows: the true terrain; columns: the predicted one; colour = share of the row, text = windows.

# %%
counts = confusion_matrix(y, predicted, labels=np.arange(len(classes)))
shares = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1)
fig, ax = plt.subplots(figsize=(6.4, 5.2))
image = ax.imshow(shares, cmap="Blues", vmin=0.0, vmax=1.0)
ax.set_xticks(range(len(classes)), classes, rotation=30, ha="right")
ax.set_yticks(range(len(classes)), classes)
ax.set_xlabel("predicted")
ax.set_ylabel("true")
ax.set_title(f"BorealTC, runs with IMU + wheel data: accuracy {100 * accuracy:.1f} %\n"
             f"random forest (50 trees), 5 folds grouped by run")
for i in range(len(classes)):
    for j in range(len(classes)):
        ax.text(j, i, str(counts[i, j]), ha="center", va="center", color="white" if shares[i, j] > 0.5 else "black")
fig.colorbar(image, ax=ax, label="share of the true class")
fig.tight_layout()
PNG.parent.mkdir(parents=True, exist_ok=True)
fig.savefig(PNG, dpi=120)
print(f"confusion matrix: {PNG}")
