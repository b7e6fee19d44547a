"""``--executor local|ray`` and ``--ray-address HOST:PORT``: where a command's evaluations
run (``studio.evaluate.executors.make_executor`` builds the executor)."""

from __future__ import annotations

import argparse

from studio.evaluate.executors import INSTALL_HINT, KINDS, LocalExecutor, RayExecutor, make_executor


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """``--executor local|ray`` and ``--ray-address HOST:PORT`` for a command that runs many
    evaluations."""
    parser.add_argument("--executor", choices=KINDS, default="local",
                        help="where evaluations run: local processes (default) or an "
                             f"existing Ray cluster ({INSTALL_HINT})")
    parser.add_argument("--ray-address", default=None, metavar="HOST:PORT",
                        help="the Ray cluster's head, as `ray start --head --port PORT` "
                             "printed; run on a machine of the cluster")


def executor_from_args(args: argparse.Namespace,
                       workers: int | None = None) -> LocalExecutor | RayExecutor:
    """The executor that a command's ``--executor``/``--ray-address`` answer asks for."""
    return make_executor(args.executor, args.ray_address, workers)
