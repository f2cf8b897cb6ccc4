"""The studies built on the solvers: the maximum-payload search (paper Fig. 3, robust mode, the
direct method) and the stiffness study against the rigid arm.

Imports the solvers, the model and :mod:`flexjoint.status`, never the files or the app.
"""
