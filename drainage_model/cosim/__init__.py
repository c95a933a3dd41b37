"""Co-simulation adapters: FMI 2.0 slave support (pythonfmu), the fmpy master, FMU building,
SSP archives and engine runs. Thin layers over the solver; nothing below imports them.

May import: drainage_model.scenario, .physics, .solver (never .science).
"""
