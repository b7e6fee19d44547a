"""Ask a Ray cluster what it offers, from a short-lived process: its CPUs, or one line why not.

``probe_cluster("HOST:PORT")`` runs ``python -m studio.evaluate.cluster_probe HOST:PORT``,
which joins the cluster (``RayExecutor``), prints one JSON line and exits, so the
calling process (the studio server, for its Jobs tab) never joins a cluster itself: a
process joined to a Ray cluster dies when the cluster's head goes away. It takes a few
seconds (the import of Ray and the connection); call it off the UI thread.
"""

from __future__ import annotations

import json
import subprocess
import sys
from typing import NamedTuple

from studio.evaluate.executors import ExecutorError, check_address

PROBE_TIMEOUT_S = 60.0


class ClusterProbe(NamedTuple):
    """ok: the cluster can take jobs from this machine. cpus, nodes: what it has (None when
    not ok). message: one line for people, e.g. 'Ray cluster at 10.0.0.5:6379, 64 CPUs on
    4 node(s)', or why it cannot be used."""

    ok: bool
    cpus: int | None
    nodes: int | None
    message: str


def probe_cluster(address: str, timeout_s: float = PROBE_TIMEOUT_S) -> ClusterProbe:
    """What the Ray cluster at ``address`` offers, asked by a subprocess (see the module)."""
    try:
        check_address(address)
    except ExecutorError as exc:
        return ClusterProbe(False, None, None, str(exc))
    address = address.strip()
    try:
        r = subprocess.run([sys.executable, "-m", "studio.evaluate.cluster_probe", address],
                           stdin=subprocess.DEVNULL, capture_output=True, text=True,
                           timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return ClusterProbe(False, None, None, f"the Ray cluster at {address} did not answer "
                            f"within {timeout_s:.0f} s")
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("{")]
    try:
        d = json.loads(lines[-1])
        return ClusterProbe(bool(d["ok"]), d.get("cpus"), d.get("nodes"), str(d["message"]))
    except (IndexError, KeyError, ValueError):
        err = [ln.strip() for ln in r.stderr.splitlines() if ln.strip()]
        why = err[-1] if err else f"exit status {r.returncode}"
        return ClusterProbe(False, None, None,
                            f"cannot ask the Ray cluster at {address}: {why}")


def main(argv: list[str] | None = None) -> int:
    """Join the cluster at argv[0], print one JSON line (ClusterProbe's fields), leave."""
    argv = sys.argv[1:] if argv is None else argv
    from studio.evaluate.executors import RayExecutor

    try:
        with RayExecutor(argv[0]) as ex:
            out = ClusterProbe(True, ex.cpus, ex.nodes, ex.describe())
    except ExecutorError as exc:
        out = ClusterProbe(False, None, None, " ".join(str(exc).split()))
    sys.stdout.write(json.dumps(out._asdict()) + "\n")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
