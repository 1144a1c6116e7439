"""Analyses of the arm and its controller beyond the time-domain run (frequency responses)."""
