"""Participant code in a jail: JSON in, JSON lines out, named limits (see ``jail``)."""
