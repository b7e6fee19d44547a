"""SIGTERM to ``python -m studio serve`` at random moments of its start, many times over:
how often the studio fails to stop cleanly (a hang, a traceback, an exit status other than 0).

    python scripts/stop_stress.py [--runs 300] [--within 0.1] [--busy 2]

Each run starts ``serve --no-browser`` on a free loopback port with an empty store, waits
until it handles SIGTERM (its SigCgt mask in /proc), sleeps a random 0-``within`` seconds
and sends SIGTERM; a studio not gone within ``--timeout`` seconds is a hang (its threads
are printed with ``py-spy dump`` where py-spy is installed, then it is killed). ``--busy``
CPU-bound processes run beside it the whole time, as on a loaded CI machine. This found
the stop dropped inside importlib's module-lock callback (``studio.lifetime``): 3 hangs in
300 runs before the fix.
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from apphelpers import catches, free_port  # noqa: E402  (the tests' own probes)


def one_run(within: float, timeout: float) -> str:
    """'ok', or what went wrong."""
    import time

    with tempfile.TemporaryDirectory() as store:
        p = subprocess.Popen([sys.executable, "-m", "studio", "serve", "--no-browser",
                              "--port", str(free_port()), "--sessions", store], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
        while not catches(p.pid, signal.SIGTERM) and p.poll() is None:
            time.sleep(0.0005)
        time.sleep(random.uniform(0, within))
        os.kill(p.pid, signal.SIGTERM)
        try:
            _, err = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            if shutil.which("py-spy"):
                print(subprocess.run(["py-spy", "dump", "--pid", str(p.pid)],
                                     capture_output=True, text=True).stdout, flush=True)
            os.killpg(p.pid, signal.SIGKILL)
            _, err = p.communicate()
            return "hang: " + " | ".join(err.strip().splitlines()[:6])
        if p.returncode != 0 or "Traceback" in err:
            return f"exit {p.returncode}: " + " | ".join(err.strip().splitlines()[-6:])
        return "ok"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=300)
    ap.add_argument("--within", type=float, default=0.1, help="seconds after the handler")
    ap.add_argument("--busy", type=int, default=2, help="CPU-bound processes beside it")
    ap.add_argument("--timeout", type=float, default=40.0, help="seconds until a hang")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    random.seed(a.seed)
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(a.busy)]
    bad = 0
    try:
        for i in range(a.runs):
            outcome = one_run(a.within, a.timeout)
            if outcome != "ok":
                bad += 1
                print(f"run {i}: {outcome}", flush=True)
    finally:
        for b in busy:
            b.kill()
    print(f"{bad} of {a.runs} runs did not stop cleanly (SIGTERM 0-{a.within:g} s after the "
          f"handler, {a.busy} busy processes beside it)")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
