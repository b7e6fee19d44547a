"""The documents' figures come from saved runs (scripts/figures.py), none typed by hand."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Sections measured on simulation code other than HEAD's when ``figures.py check`` first
#: compared it (issue 20 item 8), not rerun since: ``figures.py check`` fails on each of
#: them until ``figures.py run SECTION`` measures it again; the suite fails on any other
#: section that goes stale, and on one of these that is fresh again (strike it here).
KNOWN_STALE: set[str] = set()


def test_every_figure_in_the_documents_is_rendered_from_a_saved_run():
    r = subprocess.run([sys.executable, "scripts/figures.py", "check"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    lines = r.stderr.splitlines()
    documents = [x for x in lines if x.split(":", 1)[0].endswith(".md")]
    stale = {x.split(":", 1)[0] for x in lines if x not in documents}
    assert not documents, r.stderr
    assert stale <= KNOWN_STALE, "newly stale:\n" + "\n".join(
        x for x in lines if x.split(":", 1)[0] in stale - KNOWN_STALE)
    assert KNOWN_STALE <= stale, f"fresh again, strike from KNOWN_STALE: {KNOWN_STALE - stale}"
    assert r.returncode == (1 if lines else 0), r.stderr


def test_a_hand_edited_number_is_caught(tmp_path, monkeypatch):
    sys.path.insert(0, str(ROOT / "scripts"))
    import figures

    doc = tmp_path / "doc.md"
    doc.write_text("F is <!-- fig:demo.value -->1.23<!-- /fig:demo.value --> here; EXH3_WALL\n")
    missing: list[str] = []
    text = figures.render_text(doc.read_text(), {"demo.value": "1.25"}, missing)
    assert "1.25" in text and not missing
    assert figures.placeholders(text) == ["EXH3_WALL"]
    figures.render_text(doc.read_text(), {}, missing)
    assert missing == ["demo.value"]
