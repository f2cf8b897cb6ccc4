"""The model: the state layout, the scenario (validated inputs), kinematics, the sympy
derivation and the kernels generated from it.

Imports only the standard library, numpy, scipy, sympy and :mod:`flexjoint.status`.
"""
