"""Reproduction of the paper: printed numbers, verdicts, figures (``pendhil paper``)."""

from .report import Report, Row, build_report, write_report

__all__ = ["Report", "Row", "build_report", "write_report"]
