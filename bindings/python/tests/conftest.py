"""Shared fixtures of the Python package tests (docs/python.md).

Run by CTest (python.pytest) with PYTHONPATH pointing at <build>/python, UNDERFOOT_CLI at the
command-line tool of the same build and UNDERFOOT_SOURCE_DIR at the repository; by hand:
    PYTHONPATH=build/release/python UNDERFOOT_CLI=build/release/underfoot \\
        /usr/bin/python3 -m pytest bindings/python/tests
"""

import os
import pathlib
import shutil

import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("UNDERFOOT_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[3]))
SHARED_DATA = SOURCE_DIR.parent / "shared" / "data"


def pytest_configure(config):
    config.addinivalue_line("markers", "heavy: real data through every model, or a Dask cluster (release preset only)")


@pytest.fixture(scope="session")
def source_dir():
    return SOURCE_DIR


@pytest.fixture(scope="session")
def cli():
    """The underfoot command-line tool of the same build (for parity checks)."""
    path = os.environ.get("UNDERFOOT_CLI") or shutil.which("underfoot")
    if not path or not os.access(path, os.X_OK):
        pytest.fail("UNDERFOOT_CLI is not set to the underfoot executable (CTest sets it)")
    return pathlib.Path(path)


@pytest.fixture(scope="session")
def shared_data():
    """../shared/data (the real recordings, read in place); tests needing it are skipped without it."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"{SHARED_DATA} is missing")
    return SHARED_DATA


@pytest.fixture(scope="session")
def boreal(shared_data, source_dir):
    """(recipe, data folder) of BorealTC."""
    return str(source_dir / "recipes" / "borealtc.toml"), str(shared_data / "borealtc_husky")


@pytest.fixture(scope="session")
def hapmat(shared_data, source_dir):
    """(recipe, data folder) of HapMat."""
    return str(source_dir / "recipes" / "hapmat.toml"), str(shared_data / "hapmat_imu_texture")
