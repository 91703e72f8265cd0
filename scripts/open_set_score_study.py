#!/usr/bin/python3
"""Which unknown score (docs/open_set.md, "Which score"): candidate nonconformity scores compared by
AUROC on windows exported by `underfoot evaluate --export-windows`, each class in turn held out of
training, 5 folds grouped by run over the known classes, a scikit-learn random forest of 30 trees.

Scores: the classifier's doubt (1 - max p) and entropy; the mean distance to the 5 nearest reference
windows (128 per class, z-scaled) of the predicted class or of any class, unweighted, weighted by the
forest's importances, or in a shrunk LDA space; and combinations of calibrated parts (each part
mapped through the known windows' distribution). Each score is averaged over the last n windows of a
run (n = 1, 30, 100).

Usage: /usr/bin/python3 scripts/open_set_score_study.py WINDOWS.csv {full,required}
(the BorealTC recipe's columns: the required view keeps the wheel stream's features.)
"""
import csv
import sys

import numpy as np
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
from sklearn.ensemble import RandomForestClassifier
from sklearn.metrics import roc_auc_score
from sklearn.neighbors import NearestNeighbors

if len(sys.argv) != 3 or sys.argv[2] not in ('full', 'required'):
    sys.exit(__doc__)
path, view = sys.argv[1], sys.argv[2]
hdr = open(path).readline().strip().split(',')
rows = list(csv.reader(open(path)))[1:]
runs = np.unique([r[0] for r in rows], return_inverse=True)[1]
labels = np.unique([r[1] for r in rows], return_inverse=True)[1]
A = np.array([[float(v) if v else np.nan for v in r[2:]] for r in rows])  # from column "partition"
first = hdr.index('fold_b_required') + 1
wheel = ('curL', 'curR', 'velL', 'velR', 'powerL', 'powerR', 'cpsL', 'cpsR', 'speed')
feat = list(range(first, len(hdr)))
if view == 'required':
    feat = [i for i in feat if hdr[i].split('.')[0] in wheel]
    keep = np.ones(len(rows), bool)
else:
    keep = A[:, hdr.index('all_streams') - 2] == 1
X = A[keep][:, [i - 2 for i in feat]]
y, run = labels[keep], runs[keep]
rng = np.random.default_rng(1)
R, K, NS = 128, 5, (1, 30, 100)


def folds(group_ids, k):
    u = np.unique(group_ids)
    rng.shuffle(u)
    return {g: i % k for i, g in enumerate(u)}


def smooth(s, idx, n):
    """Mean of the score over the last n windows of the same run (rows in run and time order)."""
    out, r = np.empty_like(s), run[idx]
    for i in range(len(s)):
        j0 = max(0, i - n + 1)
        while r[j0] != r[i]:
            j0 += 1
        out[i] = s[j0:i + 1].mean()
    return out


def scores(model, Xt, yt, Xq):
    P = model.predict_proba(Xq)
    pred = model.classes_[P.argmax(1)]
    out = {'doubt': 1 - P.max(1), 'entropy': -(P * np.log(P + 1e-12)).sum(1)}
    mu, sd = Xt.mean(0), Xt.std(0)
    sd[sd < 1e-12] = 1
    Zt, Zq = (Xt - mu) / sd, (Xq - mu) / sd
    w = np.sqrt(model.feature_importances_ * len(mu))
    lda = LinearDiscriminantAnalysis(solver='eigen', shrinkage='auto').fit(Zt, yt)
    spaces = {'z': (Zt, Zq), 'importance': (Zt * w, Zq * w), 'lda': (lda.transform(Zt), lda.transform(Zq))}
    for name, (St, Sq) in spaces.items():
        dpred, dany = np.zeros(len(Xq)), np.full(len(Xq), np.inf)
        for c in np.unique(yt):
            idx = np.where(yt == c)[0]
            if len(idx) > R:
                idx = rng.choice(idx, R, replace=False)
            d = NearestNeighbors(n_neighbors=5).fit(St[idx]).kneighbors(Sq)[0].mean(1)
            dpred[pred == c] = d[pred == c]
            dany = np.minimum(dany, d)
        out['distance_pred_' + name] = dpred
        if name == 'z':
            out['distance_any_z'] = dany
    return out


results = {}
for u in np.unique(y):
    known = y != u
    fk = folds(run[known], K)
    parts, truth = {}, []
    for f in range(K):
        tr = known & np.array([fk.get(r, -1) != f for r in run])
        te = known & ~tr
        model = RandomForestClassifier(30, n_jobs=2, random_state=1).fit(X[tr], y[tr])
        for mask, is_unknown in ((te, 0), (~known, 1)):
            idx = np.where(mask)[0]
            for key, v in scores(model, X[tr], y[tr], X[idx]).items():
                for n in NS:
                    parts.setdefault((key, n), []).append(smooth(v, idx, n) if n > 1 else v)
            truth.append(np.full(len(idx), is_unknown))
    truth = np.concatenate(truth)
    cat = {k: np.concatenate(v) for k, v in parts.items()}
    for n in NS:
        q = {}
        for key in ('doubt', 'entropy', 'distance_pred_z'):
            ref = np.sort(cat[(key, n)][truth == 0])
            q[key] = np.searchsorted(ref, cat[(key, n)]) / len(ref)
        cat[('mean(doubt, distance)', n)] = (q['doubt'] + q['distance_pred_z']) / 2
        cat[('mean(entropy, distance)', n)] = (q['entropy'] + q['distance_pred_z']) / 2
        cat[('max(entropy, distance)', n)] = np.maximum(q['entropy'], q['distance_pred_z'])
        cat[('fisher(entropy, distance)', n)] = -np.log(1 - q['entropy'] + 1e-4) - np.log(1 - q['distance_pred_z'] + 1e-4)
    for k, v in cat.items():
        results.setdefault(k, []).append(roc_auc_score(truth, v))
    print(f'held out class {u} done', file=sys.stderr, flush=True)
for (key, n), v in sorted(results.items()):
    print(f'{view:8} {key:28} n={n:<3} ' + ' '.join(f'{a:.3f}' for a in v) + f'  mean {np.mean(v):.3f}')
