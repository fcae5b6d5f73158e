"""The tutorial pages' pictures and their prose (the web side: not part of the engine)."""
