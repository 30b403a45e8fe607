"""report: one self-contained HTML page of a comparison or a run.

May import: `export`, `study` and every layer below them.
"""

from mjxcpg.report.page import Made, make_report

__all__ = ["Made", "make_report"]
