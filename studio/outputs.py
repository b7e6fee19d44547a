"""Whether a path can be written as an output file, checked before any work: the one check
of every output path (the command line's argument types in ``studio.cli.args``, check's
--junit, the report's --out, compare's --png box plot, export's --out).

Pure Python, no stage: a shared utility like ``studio.errors``, so a stage can check a path
without importing command-line code.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from studio.errors import StudioError


class OutputError(StudioError):
    """An output path that cannot be written (one line naming the path and what was expected)."""


def _read_only(path: Path) -> bool:
    """Not writable, judged by permission bits too (root may write anything)."""
    mode = path.stat().st_mode
    return not os.access(path, os.W_OK) or not mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH)


#: Suffixes a kind of file may also carry: an HTML file is .html or .htm.
SAME_KIND = {".html": (".html", ".htm")}


def _problem(text: str, suffix: str | None) -> str | None:
    if not text:
        return "an empty path; expected a file name"
    p = Path(text)
    if suffix is not None and p.suffix.lower() not in SAME_KIND.get(suffix, (suffix,)):
        kind = suffix[1:].upper()
        article = "an" if kind[0] in "AEFHILMNORSX" else "a"
        also = " or ".join(SAME_KIND.get(suffix, (suffix,)))
        return f"{text!r} does not end in {also}; expected {article} {kind} file name"
    parent = p.parent
    if p.is_dir():
        return f"{text!r} is a directory; expected a file name"
    if not parent.is_dir():
        return f"{text!r}: folder {str(parent)!r} does not exist; expected an existing folder"
    if p.exists() and _read_only(p):
        return f"{text!r} is read-only; expected a file that can be written"
    if not p.exists() and not os.access(parent, os.W_OK):
        return f"{text!r}: folder {str(parent)!r} is not writable"
    return None


def check_output(text: str, suffix: str | None = None, option: str | None = None,
                 error: type[StudioError] = OutputError) -> Path:
    """``text`` as a Path when it can be written as an output file, else ``error`` (an
    OutputError by default) saying why in one line. ``suffix``: the file's kind (``.html``
    also accepts ``.htm``, ``SAME_KIND``); ``option``: the flag that named it (``--png``),
    which leads the message."""
    problem = _problem(str(text), suffix)
    if problem is not None:
        raise error(f"{option} {problem}" if option else problem)
    return Path(text)
