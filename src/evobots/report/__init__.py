"""Outputs for people: plots, diagrams, videos, reports and controller code export."""
