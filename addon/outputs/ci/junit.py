"""JUnit XML, as the test reporters of GitLab, Jenkins and GitHub read it.

<testsuites> holds one <testsuite>, with a <testcase> per .blend file: its folder the
classname, its file name the name. A file that disagrees with Blender's ray_cast is a
<failure> (its message gives the counts and the worst ray), an unreadable file an
<error>, a file with nothing to check <skipped>. Nothing here imports bpy.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET

from ..atomic import write_bytes
from .cases import (
    case_order,
    coverage_line,
    describe,
    failure_message,
    folder_and_name,
    skipped_message,
)

SUITE = "analytic-raycast"
RAYS_LISTED = 20  # disagreeing rays in a failure's text, worst first
# Characters XML 1.0 cannot hold, even escaped (controls but tab, newline, return).
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff\ud800-\udfff]")


def _text(value: object) -> str:
    return _NOT_XML.sub("\ufffd", str(value))


def _seconds(value: float | None) -> str:
    return f"{value or 0.0:.3f}"


def testcase(case: dict) -> ET.Element:
    """One file's <testcase>."""
    folder, name = folder_and_name(case.get("file"))
    if case.get("frame_asked"):  # a test case per file and frame
        name = f"{name} [frame {case['frame']}]"
    attrs = {"classname": _text(folder), "name": _text(name), "time": _seconds(case.get("seconds"))}
    el = ET.Element("testcase", attrs)
    status = case["status"]
    if status == "failed":
        shown = case.get("rays_shown", [])[:RAYS_LISTED]
        body = [describe(r) for r in shown]
        more = (case.get("disagreements") or 0) - len(shown)
        if more > 0:
            body.append(f"... and {more:,} more: see the report")
        fail = ET.SubElement(
            el, "failure", message=_text(failure_message(case)), type="disagreement"
        )
        fail.text = _text("\n".join(body))
    elif status == "error":
        ET.SubElement(el, "error", message=_text(case.get("reason")), type="unreadable")
    elif status == "skipped":
        ET.SubElement(el, "skipped", message=_text(skipped_message(case)))
    if status != "error":
        out = ET.SubElement(el, "system-out")
        line = f"{case.get('rays') or 0:,} rays, {case.get('hits') or 0:,} hit"
        if case.get("disagreements") is not None:
            line += f", {case['disagreements']:,} disagree; {coverage_line(case)}"
        out.text = _text(f"{line}; report: {case.get('report')}")
    return el


def junit_xml(cases: list[dict]) -> bytes:
    """The JUnit document of the files' cases (findings.file_case), in summary order."""
    cases = case_order(cases)
    count = {s: sum(c["status"] == s for c in cases) for s in ("failed", "error", "skipped")}
    total = _seconds(sum(c.get("seconds") or 0.0 for c in cases))
    attrs = {
        "name": SUITE,
        "tests": str(len(cases)),
        "failures": str(count["failed"]),
        "errors": str(count["error"]),
        "skipped": str(count["skipped"]),
        "time": total,
    }
    root = ET.Element("testsuites", {k: v for k, v in attrs.items() if k != "skipped"})
    suite = ET.SubElement(root, "testsuite", attrs)
    suite.extend([testcase(c) for c in cases])
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def write_junit(path: str | os.PathLike, cases: list[dict]) -> None:
    write_bytes(path, junit_xml(cases), "JUnit file")
