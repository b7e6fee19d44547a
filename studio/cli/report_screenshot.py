"""`python -m studio.cli.report_screenshot`: the README's picture of a report.

Writes a report of three layouts of the method's three-button design (the static
baseline 8,9,10, saved there as "baseline", the method's BO layout 3,9,17 and 15,16,17)
on a throw-away store,
opens it in Debian's chromium through Playwright (never a downloaded browser) and saves
``static/screenshots/report.png`` (the top of the page) and ``report_full.png`` (the whole
page). ``--html FILE`` screenshots an existing report instead.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from studio.app.screenshots import CHROMIUM, CHROMIUM_ARGS, VIEWPORT, _shrink

OUT = Path(__file__).resolve().parents[2] / "static" / "screenshots"
LAYOUTS = ("8,9,10", "3,9,17", "15,16,17")


def make_report(path: Path, trials: int, costmap_trials: int) -> None:
    """A report of LAYOUTS on an empty store in a temporary folder."""
    from studio.design.design import builtin_design
    from studio.design.geometry import Layout
    from studio.evaluate.report import write_report
    from studio.store import Store
    from studio.store.saved import layout_names

    with tempfile.TemporaryDirectory(prefix="report-shot-") as tmp:
        store = Store(Path(tmp) / "studio.sqlite")
        try:
            store.save_layout("baseline", LAYOUTS[0])     # named as a designer saved it
            layouts = [Layout.parse(x, 3) for x in LAYOUTS]
            write_report(path, layouts, names=layout_names(layouts, builtin_design(
                             "method-three"), store), trials=trials,
                         costmap_trials=costmap_trials, store=store,
                         command="python -m studio report " + " ".join(
                             f"--layout {x}" for x in LAYOUTS) + f" --trials {trials} "
                         f"--costmap-trials {costmap_trials} --out report.html")
        finally:
            store.close()


def shoot(html: Path, out: Path) -> list[Path]:
    """report.png (the first screen) and report_full.png (the whole page) of ``html``."""
    from playwright.sync_api import sync_playwright

    out.mkdir(parents=True, exist_ok=True)
    top, full = out / "report.png", out / "report_full.png"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport=VIEWPORT)
            page.goto(html.resolve().as_uri())
            page.wait_for_selector("#boxplot-figure .main-svg", timeout=60_000)
            page.wait_for_selector("#costmap-figure .main-svg", timeout=60_000)
            page.screenshot(path=str(top))
            page.screenshot(path=str(full), full_page=True)
        finally:
            browser.close()
    for path in (top, full):
        _shrink(path)
    return [top, full]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m studio.cli.report_screenshot",
                                description="write the README's screenshots of a report")
    p.add_argument("--html", default=None, help="an existing report (default: make one)")
    p.add_argument("--trials", type=int, default=30)
    p.add_argument("--costmap-trials", type=int, default=3)
    p.add_argument("--out", default=str(OUT), help="folder for report.png and report_full.png")
    args = p.parse_args(argv)
    if args.html:
        paths = shoot(Path(args.html), Path(args.out))
    else:
        fd, name = tempfile.mkstemp(suffix=".html", prefix="report-")
        os.close(fd)
        try:
            make_report(Path(name), args.trials, args.costmap_trials)
            paths = shoot(Path(name), Path(args.out))
        finally:
            os.unlink(name)
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
