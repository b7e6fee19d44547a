"""A check's budgets as JUnit XML: one testsuite, one testcase per budget, for CI systems.

A failed budget is a ``<failure message="...">`` naming the budget and by how much it
missed; the suite's ``<properties>`` record the layout, baseline, user, trials, seeds,
design, people (name and share) and versions, and ``<system-out>`` carries the text the command printed.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from datetime import datetime, timezone

from studio.evaluate.budget import CheckResult
from studio.provenance import git_commit, machine, versions


def junit_xml(result: CheckResult, text: str = "") -> str:
    """The XML document for a check result; ``text``: what the command printed."""
    failures = len(result.failed)
    wall = f"{result.wall_s:.3f}"
    lay = ",".join(map(str, result.layout.layout))
    root = ET.Element("testsuites", name="fatigue budgets", tests=str(len(result.results)),
                      failures=str(failures), errors="0", time=wall)
    suite = ET.SubElement(root, "testsuite", name=f"fatigue check {lay}",
                          tests=str(len(result.results)), failures=str(failures), errors="0",
                          skipped="0", time=wall,
                          timestamp=datetime.now(timezone.utc).isoformat(timespec="seconds"),
                          hostname=machine()["host"])
    props = ET.SubElement(suite, "properties")
    first, last = result.seeds
    values = {"layout": lay,
              "baseline": (",".join(map(str, result.baseline.layout))
                           if result.baseline is not None else ""),
              "design": result.design.name, "design_hash": result.design.hash,
              "user": result.user, "task": result.task, "trials": str(result.trials),
              "seeds": f"{first}-{last}", "alpha": f"{result.budgets.alpha:g}",
              "people": ", ".join(f"{q.person.name} ({q.share:.2f})" for q in result.layout.people),
              "git_commit": git_commit() or ""}
    values.update({f"version.{k}": v or "" for k, v in versions().items()})
    for k, v in values.items():
        ET.SubElement(props, "property", name=k, value=v)
    for r in result.results:
        case = ET.SubElement(suite, "testcase", classname=f"studio.check.{lay}", name=r.name,
                             time="0")
        if not r.passed:
            f = ET.SubElement(case, "failure", message=f"{r.name}: {r.message}",
                              type="FatigueBudgetExceeded")
            f.text = (f"{r.name}: value {r.value:.6g}, limit {r.limit:.6g}, "
                      f"value - limit {r.margin:+.6g}\n{r.message}")
    out = ET.SubElement(suite, "system-out")
    out.text = text
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
