"""Files and figures: preset files (TOML in and out), exports (CSV, LaTeX, PNG/SVG) and the
Altair charts of the results.

``charts`` and the PNG/SVG export need the ``app`` extra (altair, pandas, vl-convert); presets
and CSV need only the core.  Imports the model, solvers and studies, never the app.
"""
