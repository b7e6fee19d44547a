"""Worker processes end with the process that started them; signals stop a command cleanly.

Workers: a worker calls ``worker_init(parent_pid)`` first thing (a pool's initializer,
or the first line of a ``multiprocessing.Process`` target): a daemon thread then ends
the worker within ``POLL_S`` seconds of its parent's death, even a ``kill -9`` that
gives the parent no chance to clean up, and Ctrl+C in the terminal (SIGINT to the
whole process group) is left to the parent, which stops its workers itself instead
of each printing a traceback. ``spawn_pool(n)`` is a 'spawn' pool set up that way, and
``starting_workers()`` wraps the start of any other worker process: SIGINT is blocked
while the child starts, and the child inherits the block, so a Ctrl+C that lands while
the worker is still importing cannot interrupt it either (``worker_init`` then ignores
SIGINT and unblocks it).

Signals: ``stop_on_signals()`` turns SIGTERM into ``Terminated`` (a KeyboardInterrupt,
so code that cleans up on Ctrl+C cleans up on SIGTERM as well). Python raises a signal's
exception in whatever code the main thread runs, and where that is a weakref callback or
a ``__del__`` (importlib's module locks have one) the exception is printed as "Exception
ignored" and dropped, so the stop would be lost; ``stop_on_signals()`` therefore also
installs an unraisable hook that delivers such a stop again, to the code that runs next
(see ``_deliver_again``). ``exit_status(exc)``
is the documented exit status of a command stopped that way: 128 + the signal number,
as shells report it (130 for SIGINT, 143 for SIGTERM).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from contextlib import contextmanager

POLL_S = 0.5
#: How long after a dropped stop it is signalled again (seconds).
REDELIVER_S = 0.02
#: Signals a worker leaves to its parent while it starts and while it runs.
_PARENT_SIGNALS = {signal.SIGINT}


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by SIGTERM once ``stop_on_signals()`` is installed."""

    signum = signal.SIGTERM


def exit_status(exc: BaseException) -> int:
    """128 + the signal number for an interruption: 130 for Ctrl+C, 143 for SIGTERM."""
    return 128 + int(getattr(exc, "signum", signal.SIGINT))


def signal_name(exc: BaseException) -> str:
    return signal.Signals(getattr(exc, "signum", signal.SIGINT)).name


def _raise_terminated(signum, frame):
    raise Terminated()


def _signal_main_thread(signum: int) -> None:
    """Send ``signum`` to the main thread again, if Python still handles it (a sleep or a
    wait there is woken as by the first one); ignored by then (a command already
    stopping), it is not sent."""
    if callable(signal.getsignal(signum)):
        signal.pthread_kill(threading.main_thread().ident, signum)


def _deliver_again(unraisable) -> None:
    """``sys.unraisablehook``: a stop dropped by a callback is signalled again, shortly.

    Not at once: the handler would run inside this hook and be dropped as well. A timer
    thread sends the signal again ``REDELIVER_S`` later, the callback long returned (a
    stop dropped again comes back here). Anything else goes to the hook that was there
    before (Python's own, unless someone installed another).
    """
    exc = unraisable.exc_value
    if isinstance(exc, KeyboardInterrupt):
        timer = threading.Timer(REDELIVER_S, _signal_main_thread,
                                (int(getattr(exc, "signum", signal.SIGINT)),))
        timer.daemon = True
        try:
            timer.start()
        except RuntimeError:           # the interpreter is shutting down: it stops anyway
            pass
    else:
        _earlier_hook(unraisable)


_earlier_hook = sys.__unraisablehook__


def stop_on_signals() -> None:
    """SIGTERM raises ``Terminated`` in the main thread (SIGINT raises KeyboardInterrupt);
    a stop raised where Python would drop it is raised again in the code that runs next."""
    global _earlier_hook
    if threading.current_thread() is threading.main_thread():
        if sys.unraisablehook is not _deliver_again:
            _earlier_hook, sys.unraisablehook = sys.unraisablehook, _deliver_again
        signal.signal(signal.SIGTERM, _raise_terminated)
        signal.signal(signal.SIGINT, signal.default_int_handler)


def ignore_signals() -> None:
    """Ignore SIGINT and SIGTERM from now on (a process that is already stopping)."""
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_IGN)


def exit_with_parent(parent_pid: int, poll_s: float = POLL_S) -> threading.Thread:
    """Start a watchdog that ends this process when ``parent_pid`` is no longer its parent.

    The parent's pid is passed in (not read here) so that a parent that died before the
    worker got this far is still noticed.
    """

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(poll_s)
        os._exit(1)

    thread = threading.Thread(target=watch, name="exit-with-parent", daemon=True)
    thread.start()
    return thread


def worker_init(parent_pid: int, torch_threads: int | None = 1) -> None:
    """Set up a worker process: die with the parent, leave SIGINT to it, one torch thread."""
    for s in _PARENT_SIGNALS:
        signal.signal(s, signal.SIG_IGN)          # discards a SIGINT that arrived while blocked
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _PARENT_SIGNALS)
    exit_with_parent(parent_pid)
    if torch_threads is not None:
        set_torch_threads(torch_threads)


def set_torch_threads(n: int) -> None:
    """Use ``n`` torch (OpenMP) threads in this process, whether torch is imported yet or not."""
    # torch reads OMP_NUM_THREADS when it is first imported; set it now if it already was.
    os.environ["OMP_NUM_THREADS"] = str(n)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(n)


@contextmanager
def starting_workers():
    """Block SIGINT in this thread while child processes start (they inherit the block).

    A Ctrl+C during the start reaches this process when the block ends; the children
    never see it (``worker_init`` ignores SIGINT before it unblocks it).
    """
    # multiprocessing starts its resource tracker with SIGINT blocked and then *unblocks*
    # SIGINT, whatever the mask was: start it first, so it cannot undo the block below.
    from multiprocessing import resource_tracker
    resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _PARENT_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)   # a pending Ctrl+C is raised here


def spawn_pool(processes: int, torch_threads: int | None = 1):
    """A 'spawn' ``multiprocessing.Pool`` whose workers die with this process (see above).

    A Ctrl+C during the start terminates the new workers before it propagates.
    """
    import multiprocessing as mp

    pool = None
    try:
        with starting_workers():
            pool = mp.get_context("spawn").Pool(processes, initializer=worker_init,
                                                initargs=(os.getpid(), torch_threads))
    except BaseException:
        if pool is not None:
            pool.terminate()
        raise
    return pool
