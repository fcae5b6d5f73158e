"""The audit log: who changed what and why, filtered, exported, its chain checked."""
