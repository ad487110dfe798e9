"""Closed-loop simulation of a CDPR: plant, scenarios and the simulation loop."""
