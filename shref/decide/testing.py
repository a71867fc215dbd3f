"""Gates inside a user's own pytest suite.

Example (``test_lighting.py`` in the user's project)::

    import pytest
    from shref.decide.testing import gate_checks, assert_check

    @pytest.mark.parametrize("check", gate_checks("gates.toml"), ids=lambda c: c.name)
    def test_sh_bake(check):
        assert_check(check)

Each check becomes one test; a failure's message carries the measured value, the
threshold and the margin. ``assert_gate`` runs a whole file in one test.
"""

from __future__ import annotations

from os import PathLike

from .gate import CheckResult, judge_library, measure_check, run
from .gate_file import GateCheck, read_gate_file

__all__ = ["gate_checks", "assert_check", "assert_gate"]


def gate_checks(path: str | PathLike) -> list[GateCheck]:
    """The checks of a gate file, for ``pytest.mark.parametrize``."""
    return read_gate_file(path)


def assert_check(check: GateCheck, *, measure=measure_check) -> CheckResult:
    """Measure one check; ``AssertionError`` with the measured value when it fails.

    A library check (a sweep database or a folder of maps) is judged map by map, and the
    message names the offending maps."""
    if check.is_library:
        result = judge_library(check)
        if not result.passed:
            raise AssertionError(f"{check.name}: {result.message}")
        return result
    value, metrics = measure(check)
    margin = check.threshold - value
    message = (f"{check.name}: {check.metric} = {value:.4g}, threshold {check.threshold:.4g} "
               f"(margin {margin:+.3g})")
    if value > check.threshold:
        raise AssertionError(message)
    return CheckResult(check, value, True, message, details={"metrics": metrics})


def assert_gate(path: str | PathLike, *, baseline=None, measure=measure_check) -> None:
    """Run a whole gate file; ``AssertionError`` listing every failed check."""
    outcome = run(path, baseline=baseline, progress=False, measure=measure)
    failed = [r.message for r in outcome.results if not r.passed]
    if failed:
        raise AssertionError("gate failed:\n" + "\n".join(failed))
