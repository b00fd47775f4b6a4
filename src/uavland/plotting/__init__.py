"""Figures, animation and HTML report of a run; they consume a Result only, never re-simulate.

- :class:`ResultPlotter` (``result.plot``): the paper's Figures 1 and 2 and diagnostics, as
  matplotlib Figures drawn on the Agg canvas (no display needed).
- :func:`write_figures`: all of them as PNG/SVG files into a folder.
- :func:`write_report`: ``report.html`` of a run folder, one self-contained file.
- :func:`animate_run`: ``animation.mp4`` / ``.gif`` of a run folder.
"""

from uavland.plotting.animation import animate_run
from uavland.plotting.figures import FIGURE_NAMES, ResultPlotter, write_figures
from uavland.plotting.report import write_report

__all__ = ["FIGURE_NAMES", "ResultPlotter", "animate_run", "write_figures", "write_report"]
