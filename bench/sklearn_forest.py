#!/usr/bin/python3
"""A fitted scikit-learn RandomForestClassifier as an Underfoot forest (issue 26), so that Underfoot and
its peers can be timed on the very same trees.

As a module: `ForestFromSklearn(clf)` returns the Underfoot arrays, `WriteUfrf(path, forest)` writes
them in the UFRF file that bench/forest_bench_driver.cpp (--forest) and bench/forest_peers_harness.cpp
read, `HardVotes(clf, forest, x)` gives the votes the Underfoot forest must produce (from
scikit-learn's own `apply`, so it checks the conversion). As a script it fits nothing: it converts a
pickled forest:
    /usr/bin/python3 bench/sklearn_forest.py FOREST.pickle OUT.ufrf

The conversion (models/random_forest.hpp: a flat node array, tree t at [tree_roots[t], ...), root
first, children after their parent, leaf feature = -1):
  - scikit-learn's nodes are already in that order (depth first, children after the parent), so a
    node keeps its index inside its tree and the trees are concatenated;
  - the split: scikit-learn sends a row left if float32(x[f]) <= threshold (it casts X to float32, and
    its threshold is a float64 midpoint of two float32 values). The Underfoot threshold is the largest
    float32 value t <= threshold, so that for every float32 value v, v <= t exactly when
    v <= threshold: on float32-representable inputs (the bench rounds its data to float32, as
    scikit-learn does) both make the same decision at every node; the Underfoot trainer's thresholds
    are float32 values too, so the forest's float32 copy (NodesF32) is exact;
  - a node's value is its class: the argmax of tree_.value (first index on ties, numpy's argmax),
    which is each leaf's vote in Underfoot's hard vote. With fully grown trees every leaf is pure and
    the hard vote equals scikit-learn's soft vote; with max_depth or min_samples_leaf the leaves mix
    classes and scikit-learn's predict (the mean of the leaves' class shares) may differ from the
    hard vote, which is what Underfoot and emlearn (leaf_bits=0) compute.
"""
import pickle
import struct
import sys

import numpy as np

LEAF = -1


def _Float32AtMost(t):
    """The largest float32 value <= t (t a float64)."""
    f = np.float32(t)
    if float(f) > t:
        f = np.nextafter(f, np.float32(-np.inf))
    return float(f)


def ForestFromSklearn(clf):
    """dict(dim, num_classes, threshold, feature, left, right, value, tree_roots) of numpy arrays."""
    classes = np.asarray(clf.classes_)
    if not np.array_equal(classes, np.arange(classes.size)):
        raise ValueError(f"the forest's classes must be 0..C-1 (got {classes[:10]} ...)")
    thr, feat, left, right, value, roots = [], [], [], [], [], []
    base = 0
    for est in clf.estimators_:
        t = est.tree_
        n = t.node_count
        roots.append(base)
        cl = t.children_left
        cr = t.children_right
        leaf = cl == -1
        feat.append(np.where(leaf, LEAF, t.feature).astype(np.int32))
        thr.append(np.array([0.0 if leaf[i] else _Float32AtMost(float(t.threshold[i])) for i in range(n)]))
        left.append(np.where(leaf, -1, cl + base).astype(np.int32))
        right.append(np.where(leaf, -1, cr + base).astype(np.int32))
        value.append(np.argmax(t.value[:, 0, :], axis=1).astype(np.int32))
        if np.any(~leaf & ((cl <= np.arange(n)) | (cr <= np.arange(n)))):
            raise ValueError("a scikit-learn child precedes its parent (not the depth-first order)")
        base += n
    return {"dim": int(clf.n_features_in_), "num_classes": int(classes.size),
            "threshold": np.concatenate(thr), "feature": np.concatenate(feat), "left": np.concatenate(left),
            "right": np.concatenate(right), "value": np.concatenate(value),
            "tree_roots": np.array(roots, dtype=np.uint32)}


def WriteUfrf(path, f):
    """UFRF: "UFRF", uint64 dim, num_classes, num_trees, num_nodes, uint32 tree_roots[num_trees], then
    per node float64 threshold, int32 feature, left, right, value (little endian, packed)."""
    n = f["threshold"].size
    node = np.zeros(n, dtype=np.dtype([("t", "<f8"), ("f", "<i4"), ("l", "<i4"), ("r", "<i4"), ("v", "<i4")]))
    node["t"], node["f"], node["l"], node["r"], node["v"] = (f["threshold"], f["feature"], f["left"], f["right"],
                                                             f["value"])
    with open(path, "wb") as out:
        out.write(b"UFRF" + struct.pack("<QQQQ", f["dim"], f["num_classes"], f["tree_roots"].size, n))
        out.write(f["tree_roots"].astype("<u4").tobytes())
        out.write(node.tobytes())


def HardVotes(clf, f, x):
    """rows x num_classes vote counts of the hard vote, each tree's leaf taken from scikit-learn's own
    apply (so they are what the converted forest must give if its splits are scikit-learn's)."""
    leaves = clf.apply(np.asarray(x, dtype=np.float32))  # rows x trees, node index inside each tree
    votes = np.zeros((leaves.shape[0], f["num_classes"]), dtype=np.int64)
    for t in range(leaves.shape[1]):
        cls = f["value"][f["tree_roots"][t] + leaves[:, t]]
        np.add.at(votes, (np.arange(leaves.shape[0]), cls), 1)
    return votes


def Main():
    if len(sys.argv) != 3:
        sys.exit("usage: sklearn_forest.py FOREST.pickle OUT.ufrf")
    with open(sys.argv[1], "rb") as fh:
        clf = pickle.load(fh)
    WriteUfrf(sys.argv[2], ForestFromSklearn(clf))
    return 0


if __name__ == "__main__":
    sys.exit(Main())
