"""The solvers: the banded collocation of ``solve_bvp``'s algorithm, the single solve of the
paper's boundary value problem (indirect method), and the direct transcription (CasADi/IPOPT).

Imports :mod:`flexjoint.model` and :mod:`flexjoint.status`, never the studies, files or app.
"""
