"""ISO 2631-1 frequency weightings and whole-body vibration ride metrics."""
