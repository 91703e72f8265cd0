"""underfoot.dask on a local Dask cluster (docs/python.md): 2 worker processes, 1 thread each.

The distributed evaluation (one extract_run task per run, gathered in run order, evaluated here)
must give the single-process numbers exactly; errors of a task reach the caller with their message.
Skipped without ../shared/data.
"""

import os

import pytest

pytest.importorskip("distributed")
import dask  # noqa: E402
from distributed import Client, LocalCluster, get_task_stream  # noqa: E402

import underfoot  # noqa: E402
import underfoot.dask  # noqa: E402
from underfoot import recipes  # noqa: E402

from test_recipes import assert_same_numbers  # noqa: E402

# Debian's tornado 6.2 under distributed 2022.12 (not ours).
# heavy: a LocalCluster of 2 worker processes and real data (release preset)
pytestmark = [pytest.mark.heavy, pytest.mark.filterwarnings("ignore:make_current is deprecated:DeprecationWarning")]


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    # The workers inherit this process's environment, so they import the same underfoot build. Their
    # scratch folder (dask-worker-space) goes in pytest's folder, not in TMPDIR (scripts/test.sh
    # fails when the suite leaves anything there).
    scratch = str(tmp_path_factory.mktemp("dask"))
    with dask.config.set({"temporary-directory": scratch}):
        with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None,
                          local_directory=scratch) as cluster:
            with Client(cluster) as c:
                yield c


def test_dask_equals_single_process_borealtc(client, boreal):
    runs = recipes.discover_runs(*boreal)
    seen = []
    with get_task_stream(client) as stream:
        got = underfoot.dask.evaluate_recipe(*boreal, client, quick=True, progress=lambda s, d, t: seen.append((s, d, t)))
    tasks = [t for t in stream.data if str(t["key"]).startswith("underfoot-extract-")]
    assert len(tasks) == len(runs)  # one task per run
    assert len({t["worker"] for t in tasks}) == 2  # spread over both worker processes
    assert ("extract runs (dask)", len(runs), len(runs)) in seen
    want = recipes.evaluate(*boreal, quick=True)
    assert_same_numbers(got, want)
    assert got["timing"]["total_s"] > 0


def test_dask_by_scheduler_address_hapmat(client, hapmat):
    address = client.scheduler.address
    got = underfoot.dask.evaluate_recipe(*hapmat, address, quick=True)
    assert_same_numbers(got, recipes.evaluate(*hapmat, quick=True))


def test_extract_runs_gives_the_local_parts(client, hapmat):
    parts = underfoot.dask.extract_runs(*hapmat, client)
    local = [recipes.extract_run(*hapmat, run) for run in recipes.discover_runs(*hapmat)]
    assert [p.name for p in parts] == [p.name for p in local]
    for a, b in zip(parts, local):
        assert (a.features.tobytes(), a.labels.tolist(), a.partitions.tolist()) == (b.features.tobytes(), b.labels.tolist(),
                                                                                  b.partitions.tolist())


def test_task_errors_reach_the_caller(client, hapmat, tmp_path):
    for name in os.listdir(hapmat[1]):
        if name.endswith(".csv"):
            (tmp_path / name).write_bytes(open(os.path.join(hapmat[1], name), "rb").read())
    target = tmp_path / "Paper_1.csv"
    lines = target.read_text().splitlines()
    lines[9] = lines[9].replace(",", ",,", 1)  # one field too many
    target.write_text("\n".join(lines) + "\n")
    run = next(r for r in recipes.discover_runs(hapmat[0], tmp_path) if r.name.startswith("Paper"))
    with pytest.raises(recipes.DataError) as local:
        recipes.extract_run(hapmat[0], tmp_path, run)
    with pytest.raises(recipes.DataError) as remote:
        underfoot.dask.evaluate_recipe(hapmat[0], str(tmp_path), client, quick=True)
    assert str(remote.value) == str(local.value) and f"{target}:10" in str(remote.value)


def test_bad_recipe_is_refused_before_any_task(client, tmp_path, hapmat):
    with pytest.raises(underfoot.RecipeError, match="cannot open: No such file or directory"):
        underfoot.dask.evaluate_recipe(str(tmp_path / "nope.toml"), hapmat[1], client)


def test_module_docstring_has_both_examples():
    doc = underfoot.dask.__doc__
    assert "LocalCluster" in doc and 'Client("tcp://scheduler:8786")' in doc
    assert underfoot.dask.evaluate_recipe.__doc__ and underfoot.dask.extract_runs.__doc__
