"""Whether a path can be written as an output file, checked before any work: the command
line's argument types (``cliargs.output_file``) and compare's box plot use it.

Pure Python, no stage: a shared utility like ``studio.errors``, so a stage can check a path
without importing command-line code.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path


def _read_only(path: Path) -> bool:
    """Not writable, judged by permission bits too (root may write anything)."""
    mode = path.stat().st_mode
    return not os.access(path, os.W_OK) or not mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH)


#: Suffixes a kind of file may also carry: an HTML file is .html or .htm.
SAME_KIND = {".html": (".html", ".htm")}


def output_problem(text: str, suffix: str | None = None) -> str | None:
    """Why ``text`` cannot be written as an output file (None when it can). ``suffix``: the
    file's kind (``.html`` also accepts ``.htm``, ``SAME_KIND``)."""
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
