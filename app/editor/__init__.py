"""The timed session editor: autosave, static check, test runs, the live curve, submit."""
