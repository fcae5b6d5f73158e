"""Researchers' controls of a participant's session: its clock, submitting it now, reopening it."""
