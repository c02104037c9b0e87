"""numba kernels of the simulator: kicks, flights, collisions, cells, random numbers, sampling.

Private. They import NumPy, numba and each other only (tests/test_import_boundaries.py).
"""
