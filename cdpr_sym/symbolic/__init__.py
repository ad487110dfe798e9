"""CasADi SX derivations of the CDPR model: rotation, kinematics, dynamics and the RBF network.

Each function takes and returns ``casadi.SX`` expressions; :class:`cdpr_sym.model.CdprModel`
wraps them into ``casadi.Function`` objects for one robot.
"""
