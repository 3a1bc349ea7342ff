"""Formation fan-out.

per-drone offset trajectories clear of obstacles and of each other, section control.
"""
