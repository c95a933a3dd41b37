"""What a run is: the frozen, validated parameters (SI), units, errors, and the TOML/CSV files.

May import: nothing else of drainage_model (the bottom layer).
"""
