"""Model derivation: the sympy-derived equations, step by step with the paper's numbers."""
import streamlit as st

from flexjoint import export, ui

ui.require_router()

st.title("Model derivation")
ui.scenario_panel()
st.markdown(
    "Every equation below is derived by **sympy** from the energies of the arm — none is "
    "copied from the paper. The numbers are the paper's (Salehi & Nikoobin). The numerical "
    "solver runs on code generated from exactly these expressions. Symbols: link angles "
    "θ1, θ3 (θ3 relative to link 1), motor angles θ2, θ4; states x1 … x8 (eq. 26), "
    "costates x9 … x16.")

_LONG = 1200  # characters of LaTeX above which an expression is drawn only on request
_WIDTH = 300  # characters of LaTeX per displayed line (KaTeX scrolls sideways beyond)

c1, c2, c3 = st.columns(3)
gravity = c1.toggle("Include gravity (vertical plane)", value=False,
                    key="fj.derivation.gravity",
                    help="The paper's cases are all in the horizontal plane (g = 0); with "
                         "gravity the G terms and the static torques appear.")
bounds = c2.radio("Torque bounds", ["speed", "constant"], horizontal=True,
                  format_func=lambda k: "speed–torque line (eq. 36)" if k == "speed"
                  else "constant ±τs (eq. 22)")

rows = ui.derivation_rows(gravity, bounds)
n_long = sum(len(latex) > _LONG for _, _, latex in rows)
show_long = c3.toggle(f"Show the {n_long} long expressions", value=False,
                      key="fj.derivation.long",
                      help="Some exact expressions run to thousands of symbols; drawing them "
                           "takes the browser several seconds, so they are shown on request. "
                           "Their LaTeX is always in the 'LaTeX source' blocks and the .tex file.")
differs = ui.costate_differences(gravity)

ui.download("Download the whole derivation (.tex)",
            lambda: export.derivation_tex(rows, gravity=gravity, bounds=bounds,
                                          differs=differs).encode("utf-8"),
            f"flexjoint_derivation_{'gravity' if gravity else 'horizontal'}_{bounds}.tex",
            "application/x-tex", key="derivation.tex")
st.caption("A complete LaTeX document (amsmath); compile it with pdflatex.")

SECTIONS = [
    ("energies", "1. Energies", "Kinetic energy of the links, the payload and the motor "
     "rotors; potential energy of gravity and of the joint springs."),
    ("2", "2. Equations of motion (eq. 2)", "Lagrange's equations for the link angles "
     "(no external torque) and the motor angles (torque U)."),
    ("26", "3. State variables (eq. 26)", "The paper's choice: motor angles and the joint "
     "deflections (link − motor) with their rates — penalising x5 … x8 reduces vibration."),
    ("29", "4. State space (eq. 29)", "x2', x4' from the motor equations; x6', x8' are link "
     "minus motor accelerations, with q1'' = −D⁻¹(C + G + K[x5, x7])."),
    ("31", "5. Running cost (eq. 31)", "Effort r1 u1² + r2 u2² plus the state weights."),
    ("32", "6. Hamiltonian (eq. 32)", "H = L + ψᵀ f, with ψ = (x9 … x16)."),
]

NOTES = {
    9: "complete in the horizontal plane; with gravity G depends on x1 and the printed line "
       "misses ∂G/∂x1",
    10: "misses the terms from C depending on the speeds x2 + x6, x4 + x8",
    11: "prints −w3 x3 only: misses that D and C depend on the elbow angle x3 + x7",
    12: "misses the terms from C depending on the speeds",
    13: "complete in the horizontal plane; with gravity it misses ∂G/∂x5",
    14: "misses the terms from C depending on the speeds",
    15: "misses that D and C depend on x3 + x7, and has J_r1 where J_r2 belongs",
    16: "misses the terms from C depending on the speeds",
}


def show_row(title: str, latex: str, key: str) -> None:
    head, sep, formula = title.partition(": ")
    if sep and ("\\" in formula or "_" in formula):
        st.markdown(f"**{head}:** ${formula}$")
    else:
        st.markdown(f"**{title}**")
    if len(latex) > _LONG and not show_long:
        st.caption(f"A long expression ({len(latex):,} characters of LaTeX): turn on "
                   f"'Show the {n_long} long expressions' above, or copy it from the LaTeX "
                   f"source below.")
    else:
        st.latex(export.aligned(latex, _WIDTH))


def latex_block(latex_rows, key: str) -> None:
    with st.expander("LaTeX source of this step (copy)"):
        st.code("\n\n".join(latex for _, _, latex in latex_rows), language=None)


by_eq = {}
for row in rows:
    by_eq.setdefault(row[0], []).append(row)


def plain_step(eq: str, heading: str, intro: str) -> None:
    st.header(heading)
    st.markdown(intro)
    for i, (_, title, latex) in enumerate(by_eq.get(eq, [])):
        show_row(title, latex, f"{eq}.{i}")
    latex_block(by_eq.get(eq, []), eq)


def costate_step() -> None:
    st.header("7. Costate equations: exact (ψ' = −∂H/∂x, eq. 14) and as printed (eq. 33)")
    n_diff = sum(differs.values())
    st.markdown(
        "For each costate: eq. 33 as printed, then the exact equation, −∂H/∂x of the full "
        f"Hamiltonian. **{n_diff} of 8 lines differ** "
        f"{'with gravity' if gravity else 'in the horizontal plane'} (a line differs when "
        "sympy finds exact − printed ≠ 0). The solver uses the exact ones.")
    exact = by_eq.get("33-exact", [])
    printed = by_eq.get("33-printed", [])
    for (_, t_exact, l_exact), (_, t_printed, l_printed) in zip(exact, printed):
        index = int(t_exact.split()[1][1:])
        st.subheader(f"x{index}' (costate of x{index - 8})")
        if differs.get(index):
            st.warning(f"**differs** — the printed line {NOTES[index]}.")
        else:
            st.success("**same** — the printed line agrees with the exact one.")
        show_row("Printed (eq. 33)", l_printed, f"33p.{index}")
        show_row("Exact", l_exact, f"33e.{index}")
    latex_block(exact + printed, "33")


def control_step() -> None:
    st.header("8. Optimal control and torque bounds (eqs. 34–36)")
    st.markdown(
        "∂H/∂u = 0 gives the unconstrained torque (eq. 34; the printed eq. 35 has "
        "−x14/(r1 J1), a misprint). It is then clipped to the bounds. The speed–torque line of "
        "a DC motor acts on the **motor** speed x2, x4 (eq. 36 prints the deflection rates "
        "x6, x8, a misprint).")
    tail = [r for eq in ("34", "36", "22", "35") for r in by_eq.get(eq, [])]
    for i, (_, title, latex) in enumerate(tail):
        show_row(title, latex, f"tail.{i}")
    latex_block(tail, "tail")


STEPS = {heading: (lambda eq=eq, heading=heading, intro=intro: plain_step(eq, heading, intro))
         for eq, heading, intro in SECTIONS}
STEPS["7. Costates (eq. 33)"] = costate_step
STEPS["8. Control (eqs. 34–36)"] = control_step
STEPS["9. Rigid arm"] = lambda: plain_step(
    "rigid", "9. The rigid arm (stiffness → ∞)",
    "Motor and link turn together (q1 = q2) and the motor inertia adds to the links: "
    "(D + J) q'' + C + G = U, 4 states y1 … y4 = θ1, θ1', θ3, θ3'. It is the reference of the "
    "stiffness study.")
ALL = "All steps"

step = st.radio("Step", [*STEPS, ALL], horizontal=True, key="fj.derivation.step",
                format_func=lambda k: k.split(" (")[0] if k != ALL else k,
                help="One step of the derivation at a time, in the paper's order; 'All steps' "
                     "shows the whole derivation on one page.")
for name, draw in STEPS.items():
    if step in (name, ALL):
        draw()
names = list(STEPS)
if step != ALL and names.index(step) + 1 < len(names):
    following = names[names.index(step) + 1]

    def go_next(following=following):
        st.session_state["fj.derivation.step"] = following

    st.button(f"Next step: {following.split(' (')[0]}", on_click=go_next,
              key="fj.derivation.next")
