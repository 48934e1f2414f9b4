"""Exploratory landscape analysis (ELA) of the UAV suite versus BBOB and CEC (SPEC §5)."""
