"""Identification: output-error fitting, replay, residual diagnostics and effect discovery."""
