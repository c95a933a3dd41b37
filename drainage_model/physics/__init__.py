"""The model's equations on a radial grid: Reynolds lubrication (eq. 1-2), layered elasticity
(eq. 3-5, kernel X, influence matrices and their cache), morphology, and analytic references.

May import: drainage_model.scenario.
"""
