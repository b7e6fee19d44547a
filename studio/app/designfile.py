"""Design files written by the studio: TOML (a small writer for a design's keys) or JSON.

``tomllib`` reads TOML but the standard library has no writer, so ``to_toml`` writes the
keys of a design file (``studio.design.design``) itself: strings as TOML basic strings
(JSON's escapes are TOML's), floats as Python's shortest round-trip text, button names as
quoted keys. Reading a written file gives the same design, hash and all
(``tests/test_app_design.py`` checks it). ``read_design`` opens an uploaded file, TOML or
JSON, with the one-line ``DesignError`` of ``parse_design`` for anything malformed.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

from studio.design.design import (
    DEFAULT_PERSON,
    Design,
    DesignError,
    parse_design,
)

FORMATS = ("toml", "json")
MAX_FILE_BYTES = 256 * 1024
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"{v!r} cannot be written to a design file")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise ValueError(f"{v!r} cannot be written to a design file")


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else json.dumps(k)


def to_toml(design: Design) -> str:
    """The design as a TOML design file (the keys of ``Design.to_dict``)."""
    d = design.to_dict()
    out = [f"# {design.name}: a Fatigue Studio design (python -m studio design check FILE)",
           f"name = {_value(d['name'])}", "", "[canvas]"]
    out += [f"{k} = {_value(v)}" for k, v in d["canvas"].items()]
    for b in d["buttons"]:
        out += ["", "[[buttons]]"] + [f"{k} = {_value(v)}" for k, v in b.items()]
    out += ["", "[task]", "sequences = ["]
    out += [f"  {_value(s)}," for s in d["task"]["sequences"]]
    out += ["]", f"rest_s = {_value(d['task']['rest_s'])}"]
    cons = {k: v for k, v in d["constraints"].items() if v}
    if cons:
        out += ["", "[constraints]"] + [f"{k} = {_value(v)}" for k, v in cons.items()]
    for p in d["people"] if design.people != (DEFAULT_PERSON,) else ():
        out += ["", "[[people]]"] + [f"{k} = {_value(v)}" for k, v in p.items()]
    return "\n".join(out) + "\n"


def design_text(design: Design, fmt: str = "toml") -> str:
    """The design file's text, 'toml' or 'json'."""
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}; expected one of {', '.join(FORMATS)}")
    return to_toml(design) if fmt == "toml" else design.to_json_text()


def file_name(design: Design, fmt: str = "toml") -> str:
    """A file name for the design: its name with anything but letters, digits, '-', '_'
    and '.' replaced by '_' (never empty, never hidden)."""
    stem = re.sub(r"[^\w.-]+", "_", design.name, flags=re.UNICODE).strip("._") or "design"
    return f"{stem}.{fmt}"


def read_design(content: bytes | str, source: str) -> Design:
    """A design from an uploaded file's content; ``source`` (the file's name) names it in
    messages and picks the format by its suffix (else: JSON if it starts with '{').
    DesignError (one line) for anything that cannot be used."""
    if isinstance(content, bytes):
        if len(content) > MAX_FILE_BYTES:
            raise DesignError(f"design file {source!r} is {len(content)} bytes; expected at most "
                              f"{MAX_FILE_BYTES} bytes")
        try:
            content = content.decode("utf-8")
        except UnicodeDecodeError:
            raise DesignError(f"design file {source!r} is not UTF-8 text; expected a .toml or "
                              ".json design file") from None
    suffix = Path(source).suffix.lower()
    fmt = "json" if suffix == ".json" else "toml" if suffix == ".toml" else None
    design = parse_design(content, source=source, fmt=fmt, default_name=Path(source).stem
                          or "design")
    return design
