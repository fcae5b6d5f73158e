"""Study files: their schema, the built-in studies and the tutorials."""
