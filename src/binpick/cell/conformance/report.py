"""The results of a conformance run: one :class:`CheckResult` per check, gathered in a :class:`ConformanceReport`."""

from __future__ import annotations

from dataclasses import dataclass

from binpick.errors import UnknownNameError

__all__ = ["CheckResult", "ConformanceReport"]


@dataclass(frozen=True)
class CheckResult:
    """One check: its ``name`` (e.g. ``capture[overhead]``), whether it ``passed``, and a one-line
    ``detail`` (what was measured, or why it failed). A ``skipped`` check counts as passed."""

    name: str
    passed: bool
    detail: str
    skipped: bool = False


@dataclass(frozen=True)
class ConformanceReport:
    """All checks of one ``check_cell`` run, in the order they ran."""

    cell: str
    results: tuple[CheckResult, ...]

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.results)

    @property
    def failures(self) -> tuple[CheckResult, ...]:
        return tuple(r for r in self.results if not r.passed)

    def result(self, name: str) -> CheckResult:
        """The result of check ``name``; UnknownNameError lists the checks that ran."""
        for r in self.results:
            if r.name == name:
                return r
        raise UnknownNameError("conformance check", name, [r.name for r in self.results])

    def summary(self) -> str:
        """One line per check: ``PASS|FAIL|SKIP name: detail``."""
        def tag(r: CheckResult) -> str:
            return "SKIP" if r.skipped else "PASS" if r.passed else "FAIL"
        return "\n".join(f"{tag(r)} {r.name}: {r.detail}" for r in self.results)
