"""Reader of the exported-windows CSV (`underfoot evaluate --export-windows`, format in
docs/recipes.md), shared by tools/borealtc_sklearn_baseline.py and bench/compare_borealtc.py."""
import csv

import numpy as np

META_COLUMNS = ("run", "label", "partition", "start_s", "end_s", "all_streams",
                "fold_a_full", "fold_b_full", "fold_a_required", "fold_b_required")


def ReadWindowsCsv(path):
    """Columns as arrays: run, label (object), partition, start_s, end_s, every fold column (int),
    X (rows x features, NaN for an empty cell), plus header and features (the feature names).
    Raises ValueError naming the file when a metadata column is missing."""
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        rows = list(r)
    missing = [c for c in META_COLUMNS if c not in header]
    if missing:
        raise ValueError(f"{path}: missing columns {missing} (docs/recipes.md, exported windows)")
    ix = {c: i for i, c in enumerate(header)}
    feat = [c for c in header if c not in META_COLUMNS]
    fi = [ix[c] for c in feat]
    X = np.array([[float(row[j]) if row[j] != "" else np.nan for j in fi] for row in rows],
                 dtype=np.float64).reshape(len(rows), len(feat))
    out = {"header": header, "features": feat, "X": X,
           "run": np.array([row[ix["run"]] for row in rows], dtype=object),
           "label": np.array([row[ix["label"]] for row in rows], dtype=object),
           "partition": np.array([int(row[ix["partition"]]) for row in rows]),
           "start_s": np.array([float(row[ix["start_s"]]) for row in rows]),
           "end_s": np.array([float(row[ix["end_s"]]) for row in rows])}
    for c in META_COLUMNS[6:]:
        out[c] = np.array([int(row[ix[c]]) for row in rows], dtype=np.int64)
    return out
