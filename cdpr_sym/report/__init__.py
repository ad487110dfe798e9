"""``cdpr-sym report``: one command from a robot file to a verified report with figures.

The report assembles what the other modules compute, one stage each (see
:data:`cdpr_sym.report.stages.STAGES`): the robot and a 3D figure at home, the model's
verification, the generated C code and its timings, the workspace, the tensions along the
track-xy path, the H-infinity check of the controller design and the audit of the paper's, the
closed-loop comparison of RNAC, PD, CTC and RNAC-frozen, and the versions used.

Output: ``index.md`` with PNG figures beside it, ``index.html`` (one file, figures embedded)
and ``report.json`` (the numbers). A stage that fails is shown as failed with its error; the
others still run.

Example
-------
>>> from cdpr_sym.robot import load_robot
>>> from cdpr_sym.report import ReportSettings, build_report
>>> result = build_report(load_robot("ipanema1"), "reports/ipanema1",
...                       settings=ReportSettings.quick_preset())   # doctest: +SKIP
>>> [s.key for s in result.failed]                                   # doctest: +SKIP
[]
"""

from __future__ import annotations

from cdpr_sym.report.runner import ReportResult, StageProgress, build_report, check_out
from cdpr_sym.report.settings import ReportSettings
from cdpr_sym.report.stages import STAGES, Stage, StageContext, StageFailure

__all__ = [
    "STAGES",
    "ReportResult",
    "ReportSettings",
    "Stage",
    "StageContext",
    "StageFailure",
    "StageProgress",
    "build_report",
    "check_out",
]
