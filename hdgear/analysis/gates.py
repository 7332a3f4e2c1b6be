"""CI gates on a check: interference, and the limits a drive must meet beyond it.

``hdgear check`` always gates on interference (2D and, when run, 3D). A design
free of interference can still be unfit: too few teeth in mesh to carry the
load, too much lost motion at the output, too little flank clearance for the
shop's tolerances. :func:`evaluate` turns the limits a user sets into one
:class:`Gate` each, measured on the check's own numbers:

* ``min_teeth_in_mesh``: the fewest teeth in mesh at any checked angle (the
  count varies over the mesh period) must be at least N;
* ``max_lost_motion_arcmin``: the largest lost motion at the output over the
  period (:func:`hdgear.analysis.check.lost_motion`) must be at most X arcmin;
* ``min_clearance_um``: the smallest signed clearance of any tooth at any angle
  (flanks, tip and root land; negative is penetration) must be at least Y µm.

:func:`junit_xml` writes the gates as a JUnit report, one test case per gate,
for CI systems that show test results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import escape, quoteattr

__all__ = ["Gate", "evaluate", "junit_xml"]


@dataclass(frozen=True)
class Gate:
    """One pass/fail rule: its name, the option that set it, the limit, what was measured, the verdict."""

    name: str
    option: str | None
    limit: str
    measured: str
    passed: bool

    @property
    def message(self) -> str:
        state = "passed" if self.passed else "FAILED"
        via = f" ({self.option})" if self.option else ""
        return f"{self.name}: {self.measured}, limit {self.limit}{via}: {state}"

    def to_json(self) -> dict:
        return {"name": self.name, "option": self.option, "limit": self.limit, "measured": self.measured,
                "passed": self.passed}


def _num(x: float, digits: int = 3) -> str:
    """``x`` to ``digits`` decimals, with no "-0.000" for a round-off negative."""
    text = f"{x:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def evaluate(check: dict, min_teeth_in_mesh: int | None = None, max_lost_motion_arcmin: float | None = None,
             min_clearance_um: float | None = None) -> list[Gate]:
    """The gates for a check's JSON object (:meth:`CheckResult.to_json`), interference first."""
    gates = [Gate("no interference in 2D", None, f"depth ≤ {check['tolerance_mm'] * 1e3:g} µm",
                  f"deepest {_num(check['max_penetration_2d_mm'] * 1e3)} µm", not check["interference_2d"])]
    if check.get("interference_3d") is not None:
        gates.append(Gate("no interference in 3D", None, f"depth ≤ {check['tolerance_mm'] * 1e3:g} µm",
                          f"deepest {_num(check['max_penetration_3d_mm'] * 1e3)} µm", not check["interference_3d"]))
    secs = check.get("sections") or []
    if secs:
        worst = max(secs, key=lambda s: s["max_penetration_mm"])
        gates.append(Gate("no interference across the face (2D, every section)", None,
                          f"depth ≤ {check['tolerance_mm'] * 1e3:g} µm",
                          f"deepest {_num(worst['max_penetration_mm'] * 1e3)} µm at z = {worst['z_mm']:g} mm",
                          not check["interference_sections"]))
    if min_teeth_in_mesh is not None:
        fewest = int(check["engaged_over_period"]["min"])
        gates.append(Gate("teeth in mesh", "--min-teeth-in-mesh", f"at least {min_teeth_in_mesh}",
                          f"{fewest} at the worst angle", fewest >= min_teeth_in_mesh))
    if max_lost_motion_arcmin is not None:
        worst = check["lost_motion_arcmin"]["max"]
        ok = worst is not None and worst <= max_lost_motion_arcmin
        shown = "not defined (no tooth in the toothed ring)" if worst is None else f"{_num(worst)} arcmin"
        gates.append(Gate("lost motion at the output", "--max-backlash-arcmin",
                          f"at most {max_lost_motion_arcmin:g} arcmin", shown, ok))
    if min_clearance_um is not None:
        least = min([check["min_clearance_mm"]] + [s["min_clearance_mm"] for s in secs]) * 1e3
        gates.append(Gate("least clearance", "--min-clearance-um", f"at least {min_clearance_um:g} µm",
                          f"{_num(least)} µm", math.isfinite(least) and least >= min_clearance_um))
    return gates


def junit_xml(gates: list[Gate], suite: str, seconds: float) -> str:
    """A JUnit XML report: one ``testsuite`` named ``suite`` with one ``testcase`` per gate."""
    failures = sum(not g.passed for g in gates)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<testsuites tests="{len(gates)}" failures="{failures}" errors="0" time="{seconds:.3f}">',
             f'  <testsuite name={quoteattr(suite)} tests="{len(gates)}" failures="{failures}" errors="0" '
             f'skipped="0" time="{seconds:.3f}">']
    for g in gates:
        head = f'    <testcase classname={quoteattr("hdgear.check." + suite)} name={quoteattr(g.name)} time="0"'
        if g.passed:
            lines.append(head + f'>\n      <system-out>{escape(g.message)}</system-out>\n    </testcase>')
        else:
            lines.append(head + f'>\n      <failure message={quoteattr(g.message)} type="GateFailed">'
                                f'{escape(g.message)}</failure>\n    </testcase>')
    lines += ["  </testsuite>", "</testsuites>", ""]
    return "\n".join(lines)
