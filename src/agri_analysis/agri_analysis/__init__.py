"""Bag replay, metrics and the mission report (Table 2 reproduction)."""
