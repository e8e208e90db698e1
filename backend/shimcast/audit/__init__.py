"""The audit log: every write, with the key that made it."""
