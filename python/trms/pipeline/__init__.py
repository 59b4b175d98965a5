"""The diagnose pipeline: stages, report, plots, and the demo."""
