"""The Streamlit app: router and page list, session state, sidebar, editors, widgets and the
job plumbing the pages use.  The only part of the package that imports streamlit.
"""
