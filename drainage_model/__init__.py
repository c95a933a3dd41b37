"""drainage-model: stratified elastohydrodynamic drainage past a soft, slippery coating.

Physics: Y. Wang and J. Frechette, "Morphology of soft and slippery contact via fluid
drainage" (2018), eq. 1-7.
"""
