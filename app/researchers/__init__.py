"""Researchers: accounts, sign-in and the study overview."""
