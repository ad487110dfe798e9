"""Controllers of the closed loop: the robust neuro-adaptive controller (RNAC, paper eqs 44-59)
and the baselines PD, computed torque (CTC) and RNAC with frozen learning, as casadi.Functions."""

from cdpr_sym.control.laws import CONTROLLERS, ControlLaw, build_law, linear_gains
from cdpr_sym.control.rnac import RNAC, RNACGains

__all__ = ["RNAC", "RNACGains", "CONTROLLERS", "ControlLaw", "build_law", "linear_gains"]
