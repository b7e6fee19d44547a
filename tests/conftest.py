"""Fixtures shared by the test modules (helpers to import by name are in apphelpers.py).

Each keeps module scope where its set-up is dear: one chromium per browser module, one
local Ray cluster per cluster module (a test there may kill its workers)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
CHROMIUM = "/usr/bin/chromium"
CLUSTER_START_S = 120.0      # generous: CI is a loaded 2-core machine


@pytest.fixture(scope="module")
def browser():
    """Debian's chromium through Playwright (never a downloaded browser), one per module."""
    if not os.path.exists(CHROMIUM):
        raise RuntimeError("Debian's chromium is not installed: apt-get install -y chromium")
    import playwright.sync_api as playwright_sync

    from studio.app.screenshots import CHROMIUM_ARGS

    with playwright_sync.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def cluster():
    """A local Ray cluster (``ray start --head --block``: 2 CPUs on loopback, token auth off)
    whose workers can import the test modules' task functions. Its teardown fails if any
    process of it is left."""
    from apphelpers import alive

    from studio.evaluate.ray_cluster import LocalCluster

    c = LocalCluster(num_cpus=2, startup_timeout_s=CLUSTER_START_S, extra_pythonpath=[str(TESTS)])
    c.start()
    try:
        yield c
    finally:
        members = c.pids()  # gcs_server, raylet, agents and the ray:: workers
        assert len(members) >= 4, members
        c.stop()            # raises if any process of the cluster outlived it
        assert not any(alive(pid) for pid in members) and c.pids() == set()


@pytest.fixture(scope="module")
def ray_ex(cluster):
    """This process connected to the module's cluster."""
    from studio.evaluate.executors import RayExecutor

    with RayExecutor(cluster.address) as ex:
        yield ex


#: Test modules that start a local Ray cluster: under pytest-xdist they run in one worker,
#: one cluster at a time (two raylets on one machine would share Ray's worker ports).
RAY_MODULES = {"test_cluster", "test_cluster_lost", "test_executors"}


def pytest_collection_modifyitems(config, items):
    """Each module's tests in one pytest-xdist worker (``--dist loadgroup``), so a module's
    fixtures (a chromium, a cluster, a simulated map) are set up once; the Ray modules
    share one group."""
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1]
        item.add_marker(pytest.mark.xdist_group("ray" if module in RAY_MODULES else module))


@pytest.fixture(scope="session", autouse=True)
def own_store(tmp_path_factory):
    """The default store of this test process (each xdist worker its own): a test that does
    not name a store writes here, never in the checkout's sessions/."""
    with pytest.MonkeyPatch.context() as mp:
        if not os.environ.get("STUDIO_SESSIONS"):
            mp.setenv("STUDIO_SESSIONS", str(tmp_path_factory.mktemp("default-sessions")))
        yield
