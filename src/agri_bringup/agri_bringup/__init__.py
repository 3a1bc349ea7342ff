"""Fleet bring-up.

shell scripts, parameter files, the MCAP recorder, the demo and mission lifecycle.
"""
