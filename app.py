"""Flexjoint: the classroom app (entry point and router).

    streamlit run app.py

Pages (``app_pages/``; not ``pages/``, see :mod:`flexjoint.app.router`): Home, Model derivation, Single solve, Maximum payload, Stiffness study.
The sidebar holds the preset picker and the current scenario's key values; the scenario is
kept in the session and shared by every page (see :func:`flexjoint.app.router.run_router`).
"""
from flexjoint.app import router

router.run_router()
