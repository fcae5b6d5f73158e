"""Runs of agents: participant test runs and evaluations, from request to stored curve."""
