"""JUnit XML for gate results, so CI systems show each check as a test case."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from os import PathLike
from pathlib import Path

from .._atomic import atomic_write_bytes

__all__ = ["write_junit"]


def write_junit(path: str | PathLike, results, *, suite: str = "shref gate",
                seconds: float = 0.0) -> Path:
    """Write one ``<testcase>`` per :class:`~shref.decide.gate.CheckResult`, atomically."""
    failures = sum(not r.passed for r in results)
    root = ET.Element("testsuites")
    ts = ET.SubElement(root, "testsuite", name=suite, tests=str(len(results)),
                       failures=str(failures), errors="0", time=f"{seconds:.3f}")
    for r in results:
        case = ET.SubElement(ts, "testcase", classname=suite, name=r.check.name,
                             time=f"{r.seconds:.3f}")
        props = ET.SubElement(case, "properties")
        for key, value in (("metric", r.check.metric), ("value", f"{r.value:.6g}"),
                           ("threshold", f"{r.check.threshold:.6g}"),
                           ("order", str(r.check.order)), ("envmap", r.check.envmap),
                           ("scene", r.check.scene)):
            ET.SubElement(props, "property", name=key, value=value)
        if not r.passed:
            ET.SubElement(case, "failure", message=r.message, type="GateFailure").text = r.message
        ET.SubElement(case, "system-out").text = r.message
    data = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    return atomic_write_bytes(path, data)
