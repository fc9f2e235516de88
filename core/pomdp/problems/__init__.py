"""Validation domains for the generic planner and filter."""
