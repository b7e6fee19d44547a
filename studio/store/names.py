"""What a design may be called: Unicode letters and digits, spaces, '-', '_' and '.'.

A name is also a file name (``sessions/exports/<name>.layout.json``), so it has no path
separators, no leading dot and no control characters; it is at most ``MAX_NAME_CHARS``
characters after surrounding spaces are stripped, in Unicode NFC form (so "Büro" typed
with a combining diaeresis is the same name as "Büro" typed with one key).

The store's own ``sanitize_name`` (``studio.store``) still admits ASCII only;
``design_name`` is the rule it should adopt (then the studio can save "Büro").
"""

from __future__ import annotations

import unicodedata

from studio.errors import StudioError

MAX_NAME_CHARS = 64
PUNCTUATION = " -_."
EXPECTED = (f"expected 1-{MAX_NAME_CHARS} letters, digits, spaces, '-', '_' or '.', "
            "not starting with '.'")


class NameRefused(StudioError):
    """A design name that is not allowed; the message says why."""


def _shown(text: str) -> str:
    return repr(text if len(text) <= 80 else text[:77] + "...")


def design_name(text: object) -> str:
    """``text`` as a design name (stripped, NFC); NameRefused naming what is wrong."""
    if not isinstance(text, str):
        raise NameRefused(f"design name {text!r} is not text; {EXPECTED}")
    name = unicodedata.normalize("NFC", text.strip())
    if not name:
        raise NameRefused(f"design name {_shown(text)} is empty; {EXPECTED}")
    if len(name) > MAX_NAME_CHARS:
        raise NameRefused(f"design name {_shown(name)} is too long: {len(name)} characters; "
                          f"at most {MAX_NAME_CHARS}")
    bad = next((ch for ch in name if not (ch.isalpha() or ch.isdigit() or ch in PUNCTUATION)),
               None)
    if bad is not None:
        raise NameRefused(f"design name {_shown(name)} contains {bad!r}, which is not allowed; "
                          f"{EXPECTED}")
    if name.startswith("."):
        raise NameRefused(f"design name {_shown(name)} starts with '.', which is not allowed; "
                          f"{EXPECTED}")
    return name


def second_name(name: str, taken) -> str:
    """``name 2``, ``name 3``, ...: the first that is not in ``taken`` (and fits)."""
    k = 2
    while True:
        tail = f" {k}"
        candidate = name[:MAX_NAME_CHARS - len(tail)].rstrip() + tail
        if candidate not in taken:
            return candidate
        k += 1
