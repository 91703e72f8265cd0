"""A recipe's evaluation on a Dask distributed cluster: one task per recording (docs/python.md).

``evaluate_recipe(recipe, data_dir, client)`` splits ``underfoot evaluate --recipe R --data D``
into its two phases (``pipelines/recipe_eval.hpp``):

1. **per run, on the cluster**: one task per run (:func:`underfoot.recipes.extract_run`) reads the
   run's files, puts them on the recipe's clock, cuts the windows and computes their features. The
   tasks are pure functions of pickled arguments (the recipe path, the data folder and a
   :class:`underfoot.recipes.Run`), so Dask may run, retry or move them anywhere;
2. **once, here**: the parts are gathered in run order and
   :func:`underfoot.recipes.evaluate_extracted` runs the views, the cross-validation (a) and (b)
   and the mixed run (c).

The result is the dict the CLI writes with ``--json``, with the same numbers: the windows, run
indices and partition ids of the merged parts are those of a single-machine run, and phase 2 is
the same code (only the ``timing`` values differ; ``timing.read_s`` and ``features_s`` are the
tasks' own seconds summed over runs, ``total_s`` the wall time of this call).

On this machine, with a local cluster::

    from dask.distributed import Client, LocalCluster
    import underfoot.dask

    if __name__ == "__main__":  # in a script: the worker processes import the main module again
        with LocalCluster(n_workers=2, processes=True, threads_per_worker=1) as cluster, Client(cluster) as client:
            result = underfoot.dask.evaluate_recipe("recipes/borealtc.toml", "../shared/data/borealtc_husky",
                                                    client, quick=True)
        print(result["views"]["full"]["protocols"]["b"]["accuracy"])

In production, against a running scheduler (``dask scheduler`` on host ``scheduler``, workers
started with ``dask worker tcp://scheduler:8786``)::

    from dask.distributed import Client
    import underfoot.dask

    client = Client("tcp://scheduler:8786")
    result = underfoot.dask.evaluate_recipe("/srv/recipes/borealtc.toml", "/srv/data/borealtc_husky", client)
    # or let it connect (and disconnect) itself:
    result = underfoot.dask.evaluate_recipe("/srv/recipes/borealtc.toml", "/srv/data/borealtc_husky",
                                            "tcp://scheduler:8786")

What the workers need: the same ``underfoot`` package (importable, same build: a part made with
other extraction settings is refused by its fingerprint), the recipe file and the recordings on a
file system they can read. The tasks receive absolute paths; where the workers mount the data or
the recipe elsewhere than this machine, pass ``worker_data_dir`` / ``worker_recipe`` (a Run names
its files relative to the data folder, so it means the same run under any mount point). This
process needs the data too: it discovers the runs and reads the mixed run of (c).

Where the time goes: phase 2 (the cross-validation) runs in this process and usually dominates
(BorealTC: about 0.7 s of extraction for 5 s of cross-validation under ``quick``), so the cluster
pays off for datasets whose reading and features are the expensive part: many or long recordings,
spectral features, slow storage. The parts travel to this process once (BorealTC: 54 MB).
"""

from __future__ import annotations

import os
import time

from . import _underfoot

recipes = _underfoot.recipes

__all__ = ["evaluate_recipe", "extract_runs"]


def _extract(recipe_path, data_dir, run):
    """One Dask task: :func:`underfoot.recipes.extract_run` (a module-level Python function, so that
    the task pickles by reference on any worker that imports ``underfoot``)."""
    return recipes.extract_run(recipe_path, data_dir, run)


def _connect(client):
    """(client, whether we opened it) for a Client, a scheduler address or None (the default client)."""
    from distributed import Client, get_client

    if client is None:
        try:
            return get_client(), False
        except ValueError:
            raise ValueError(
                "no Dask client: pass client= (a distributed.Client, or a scheduler address such as "
                "'tcp://scheduler:8786'), or create a Client first") from None
    if isinstance(client, str):
        return Client(client), True
    return client, False


def extract_runs(recipe, data_dir, client, *, runs=None, worker_recipe=None, worker_data_dir=None, progress=None):
    """Phase 1 on the cluster: one :func:`underfoot.recipes.extract_run` task per run.

    ``runs`` defaults to :func:`underfoot.recipes.discover_runs` here. Returns the
    :class:`underfoot.recipes.ExtractedRun` parts in run order (the order of ``runs``), ready for
    :func:`underfoot.recipes.evaluate_extracted` or :func:`underfoot.recipes.windows`. A task's
    error (``underfoot.recipes.DataError`` naming the file, ...) is raised here. ``progress(stage,
    done, total)`` is called as tasks finish.
    """
    from dask.base import tokenize
    from distributed import as_completed

    client, opened = _connect(client)
    try:
        if runs is None:
            runs = recipes.discover_runs(recipe, data_dir)
        runs = list(runs)
        recipe_w = worker_recipe or os.path.abspath(recipe)
        data_w = worker_data_dir or os.path.abspath(data_dir)
        # Deterministic keys: the same run, recipe (its extraction fingerprint) and folder are the same task.
        fingerprint = recipes.load_recipe(recipe)["fingerprint"]
        keys = [f"underfoot-extract-{tokenize(recipe_w, data_w, fingerprint, run)}" for run in runs]
        futures = client.map(_extract, [recipe_w] * len(runs), [data_w] * len(runs), runs, key=keys, pure=True)
        try:
            if progress is not None:
                for done, _ in enumerate(as_completed(futures), 1):
                    progress("extract runs (dask)", done, len(futures))
            return client.gather(futures)  # in the order of `futures`, i.e. run order
        finally:
            for f in futures:
                f.release()
    finally:
        if opened:
            client.close()


def evaluate_recipe(recipe, data_dir, client=None, *, quick=False, threads=2, model=None, worker_recipe=None,
                    worker_data_dir=None, progress=None):
    """The evaluation of ``underfoot evaluate --recipe recipe --data data_dir [--quick] [--model M]
    [--threads N] --json``, with the runs extracted on a Dask cluster, one task per run.

    ``client``: a ``distributed.Client``, a scheduler address (``"tcp://scheduler:8786"``: connected
    for this call and closed after) or None (the current default client). ``quick``, ``threads``
    (of phase 2, in this process) and ``model`` are the CLI's options. ``worker_recipe`` and
    ``worker_data_dir``: the recipe and data folder as the workers see them (default: the absolute
    paths here). ``progress(stage, done, total)`` is called as runs are extracted and during phase 2.

    Returns the dict of the CLI's ``--json`` output (``underfoot.recipes.evaluate_extracted``).
    Raises ``underfoot.RecipeError`` for a bad recipe and ``underfoot.recipes.DataError`` for bad
    data, with the messages of the C++ code.
    """
    start = time.perf_counter()
    recipes.load_recipe(recipe)  # a bad recipe is refused here, before any task
    parts = extract_runs(recipe, data_dir, client, worker_recipe=worker_recipe, worker_data_dir=worker_data_dir,
                         progress=progress)
    result = recipes.evaluate_extracted(recipe, data_dir, parts, quick=quick, threads=threads, model=model,
                                        progress=progress)
    result["timing"]["total_s"] = time.perf_counter() - start
    return result
