"""The package's identity: underfoot.__version__ is the CLI's `underfoot --version` (both from
CMake's project version), and the licence is stated (docs/python.md)."""

import re
import subprocess

import underfoot


def test_version_is_the_cli_version(cli):
    r = subprocess.run([str(cli), "--version"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"underfoot {underfoot.__version__}"
    assert re.fullmatch(r"\d+\.\d+\.\d+", underfoot.__version__)
    assert underfoot._underfoot.__version__ == underfoot.__version__


def test_licence():
    assert underfoot.__license__ == "BSD-3-Clause"


def test_public_names():
    for name in underfoot.__all__:
        assert hasattr(underfoot, name), name
    for name in ("RecipeModel", "RecipeStream", "load", "OutputFileError", "model_file_kind"):
        assert name in underfoot.__all__
