"""Translational and attitude sliding-mode control per drone, with a cascaded PID baseline."""
