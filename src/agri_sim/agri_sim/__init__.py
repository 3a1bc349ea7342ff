"""Fleet quadrotor dynamics simulator and a MAVLink vehicle endpoint.

The paper model, wind, payload depletion and a lockstep clock.
"""
