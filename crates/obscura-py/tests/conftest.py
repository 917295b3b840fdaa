"""Shared fixtures of the Python tests: the test meshes (the repository's data/ folder; a test
that needs them fails loudly when they are missing) and the `obscura` CLI
binary the bit-identity tests run (OBSCURA_CLI, else target/release/obscura)."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
SHARED = pathlib.Path(os.environ.get("OBSCURA_SHARED_DATA", REPO / "data"))
MESHES = SHARED / "meshes"
REFERENCE = SHARED / "reference"
MESH_NAMES = ["cow", "fandisk", "nefertiti", "rocker-arm", "spot", "stanford-bunny",
              "suzanne", "teapot"]


def mesh_path(name):
    p = MESHES / f"{name}.obj"
    if not p.is_file():
        pytest.fail(f"test mesh {p} is missing: the tests need the repository's data/ "
                    f"folder (or OBSCURA_SHARED_DATA)")
    return p


@pytest.fixture(scope="session")
def cli():
    """Path of the obscura CLI binary; fails (never skips) when it has not been built."""
    p = pathlib.Path(os.environ.get("OBSCURA_CLI", REPO / "target" / "release" / "obscura"))
    if not p.is_file():
        pytest.fail(f"the obscura CLI {p} is missing: build it with "
                    f"`cargo build --release -p obscura-cli` or set OBSCURA_CLI")
    return p


def run_cli(cli, *args):
    """Runs the CLI quietly; returns the completed process (stderr kept for messages)."""
    r = subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True)
    return r
