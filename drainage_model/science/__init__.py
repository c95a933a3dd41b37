"""Science tools on top of the solver: the paper's figures, parameter fitting to measured
curves, and parameter sweeps (Dask).

May import: drainage_model.scenario, .physics, .solver (never .cosim).
"""
