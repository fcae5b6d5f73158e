"""A study's final evaluations: every participant's agents and the shared baselines, their
progress, and the verdicts."""
