"""A participant as researchers see them: their sessions, history, runs, record, and deletion on request."""
