"""The timed session editor: its page, the clock, autosave, static check, starting test runs, submit."""
