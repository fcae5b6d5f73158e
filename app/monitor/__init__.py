"""What researchers watch and steer: a participant's sessions, their clocks and their runs."""
