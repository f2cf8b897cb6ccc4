"""Flexjoint: the classroom app (entry point and router).

    streamlit run app.py

Pages (``pages/``): Home, Model derivation, Single solve, Maximum payload, Stiffness study.
The sidebar holds the preset picker and the current scenario's key values; the scenario is
kept in the session and shared by every page (see :mod:`flexjoint.ui`).
"""
import streamlit as st

from flexjoint import ui

st.set_page_config(page_title="Flexjoint — flexible-joint arm", page_icon="🦾", layout="wide",
                   initial_sidebar_state="expanded")

PAGES = [
    st.Page("pages/home.py", title="Home", default=True),
    st.Page("pages/derivation.py", title="Model derivation", url_path="derivation"),
    st.Page("pages/single_solve.py", title="Single solve", url_path="single_solve"),
    st.Page("pages/max_payload.py", title="Maximum payload", url_path="max_payload"),
    st.Page("pages/stiffness.py", title="Stiffness study", url_path="stiffness"),
]

page = st.navigation(PAGES, position="sidebar")
ui.init()
ui.warm_up()
ui.sidebar()
ui.show_flash()
page.run()
