"""Time integration: the adaptive NDF/BDF stepping solver (``advance_to`` contract), the
protocol run and its Result, the paper's Picard scheme and the exact rigid shortcut.

May import: drainage_model.scenario, drainage_model.physics.
"""
