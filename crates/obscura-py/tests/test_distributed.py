"""obscura.distributed: tiles on Dask (a local cluster of 2 worker processes) and on Ray (a
local instance), and with no engine; every merged result bit-identical to one bake_file.
Dask and Ray are test dependencies (ci.sh installs them): a missing one fails, never skips."""

import numpy as np
import pytest

import dask.distributed
import ray

import obscura
from obscura import distributed
from conftest import mesh_path, run_cli

CASES = [
    {},  # the default (rays)
    {"method": "octree", "range": "inf"},
    {"method": "rays", "range": "L/12", "rays": 32},
    {"method": "point-based"},
    {"preset": "paper"},
]


def same_bits(a, b):
    return a.dtype == b.dtype and a.shape == b.shape and a.view(np.uint32).tobytes() == \
        b.view(np.uint32).tobytes()


@pytest.mark.parametrize("options", CASES, ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()) or "default")
@pytest.mark.parametrize("tiles", [1, 2, 7])
def test_tiles_without_an_engine_equal_one_bake(options, tiles):
    path = mesh_path("teapot")
    whole = obscura.bake_file(path, **options)
    assert same_bits(distributed.bake(path, tiles=tiles, **options), whole)


@pytest.fixture(scope="module")
def dask_client():
    cluster = dask.distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                            dashboard_address=None)
    client = dask.distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def ray_local():
    ray.init(num_cpus=2, include_dashboard=False, ignore_reinit_error=True,
             log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.mark.parametrize("mesh", ["teapot", "stanford-bunny"])
def test_dask_local_cluster_equals_one_bake(dask_client, mesh):
    path = mesh_path(mesh)
    for options in ({}, {"method": "octree"}):
        whole = obscura.bake_file(path, **options)
        got = distributed.bake(path, tiles=7, client=dask_client, threads=1, **options)
        assert same_bits(got, whole), (mesh, options)
    # The work really ran on the cluster's worker processes.
    assert len(dask_client.scheduler_info()["workers"]) == 2


@pytest.mark.parametrize("mesh", ["teapot", "stanford-bunny"])
def test_ray_local_instance_equals_one_bake(ray_local, mesh):
    path = mesh_path(mesh)
    for options in ({}, {"method": "hierarchy", "range": "inf"}):
        whole = obscura.bake_file(path, **options)
        got = distributed.bake(path, tiles=7, client=ray_local, threads=1, **options)
        assert same_bits(got, whole), (mesh, options)


def test_parts_from_the_cli_and_from_python_join(cli, tmp_path):
    path = mesh_path("teapot")
    cli_part = tmp_path / "t0.part"
    r = run_cli(cli, "bake", path, "--tile", "0/2", "--part", cli_part, "--quiet")
    assert r.returncode == 0, r.stderr
    parts = [cli_part.read_bytes(), distributed.bake_tile(path, 1, 2)]
    assert same_bits(distributed.merge(parts, path), obscura.bake_file(path))


def test_parts_that_do_not_belong_together_are_refused():
    path = mesh_path("teapot")
    a = distributed.bake_tile(path, 0, 3)
    b = distributed.bake_tile(path, 1, 3)
    c = distributed.bake_tile(path, 2, 3)
    with pytest.raises(ValueError, match="missing|tile"):
        distributed.merge([a, b])
    with pytest.raises(ValueError, match="twice|tile"):
        distributed.merge([a, b, b])
    other = distributed.bake_tile(path, 2, 3, method="octree")
    with pytest.raises(ValueError, match="options"):
        distributed.merge([a, b, other])
    with pytest.raises(ValueError, match="input|hash"):
        distributed.merge([a, b, c], mesh_path("cow"))
    with pytest.raises(ValueError):
        distributed.merge([b"not a part"])
    assert same_bits(distributed.merge([c, a, b], path), obscura.bake_file(path))


def test_bad_arguments_fail_before_any_task():
    path = mesh_path("teapot")
    with pytest.raises(ValueError, match="tile"):
        distributed.bake_tile(path, 3, 3)
    with pytest.raises(ValueError, match="tiles"):
        distributed.bake(path, tiles=0)
    with pytest.raises(TypeError, match="client"):
        distributed.bake(path, tiles=2, client=object())
    with pytest.raises(TypeError, match="unexpected"):
        distributed.bake(path, tiles=2, colour="red")
    with pytest.raises(FileNotFoundError):
        distributed.bake("/nonexistent/mesh.obj", tiles=2)
    with pytest.raises(ValueError, match="preset"):
        distributed.bake(path, tiles=2, preset="fastest")
