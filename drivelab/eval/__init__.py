"""Evaluation: metrics, suites, reports, plots and videos."""
