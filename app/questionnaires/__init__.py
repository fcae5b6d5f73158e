"""Questionnaires after a session: the NASA-TLX and the study's Likert items."""
