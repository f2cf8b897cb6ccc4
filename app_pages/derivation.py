"""Model derivation: the sympy-derived equations, step by step with the paper's numbers."""
import time

import streamlit as st

from flexjoint.app import derivation_cache, editors, figures, router, text
from flexjoint.files import export
from flexjoint.model.layout import layout

router.require_router()

st.title("Model derivation")
editors.scenario_panel()

intro = st.container()
c0, c1, c2 = st.columns([1, 1, 1])
n = c0.radio("Number of joints n", [1, 2, 3, 4], index=1, horizontal=True, key="fj.derivation.n",
             help="The paper derives its equations for n joints and prints them for two: n = 2 shows "
                  "the paper's equation numbers and compares the exact costate equations with the "
                  "printed eq. 33. Other n show the same steps without that comparison (derived "
                  "the first time in the background: about 20 s or more for three and four joints).")
paper = n == 2
if paper:
    intro.markdown(
        "Every equation below is derived by **sympy** from the energies of the arm — none is "
        "copied from the paper. The numbers are the paper's (Salehi & Nikoobin). The numerical "
        "solver runs on code generated from exactly these expressions. Symbols: link angles "
        "$\\theta_1, \\theta_3$ ($\\theta_3$ relative to link 1), motor angles "
        "$\\theta_2, \\theta_4$; states $x_1 \\dots x_8$ (eq. 26), costates "
        "$x_9 \\dots x_{16}$. The state space and the costate equations are written, as a paper "
        "would, in a few named quantities (d11, d12, d22, Δ, …); their fully expanded forms are "
        "one click away in each step and in the .tex file.")
else:
    angles = (r"link angle $\theta_1$, motor angle $\theta_2$" if n == 1 else
              rf"link angles $\theta_1, \theta_3, \dots, \theta_{{{2 * n - 1}}}$ (each relative to the link "
              rf"before), motor angles $\theta_2, \theta_4, \dots, \theta_{{{2 * n}}}$")
    intro.markdown(
        f"Every equation below is derived by **sympy** from the energies of an arm of **{n} "
        f"joint{'s' if n > 1 else ''}**, in the steps and with the equation numbers the paper uses "
        "for two. The numerical solver runs on code generated from exactly these expressions. "
        rf"Symbols: {angles}; states $x_1 \dots x_{{{4 * n}}}$, costates "
        rf"$x_{{{4 * n + 1}}} \dots x_{{{8 * n}}}$. The state space and the costate equations are "
        "written with the inverse of D kept as named quantities (its entries, Δ = det D, the link "
        "accelerations, ν)"
        + ("; their fully expanded forms are one click away in each step and in the .tex file."
           if n == 1 else "; for more than two joints the inverse is not written out."))

_LONG = 1200  # characters of LaTeX above which an expression is drawn only on request
_WIDTH = 300  # characters of LaTeX per displayed line (KaTeX scrolls sideways beyond)

gravity = c1.radio("Plane of motion", [False, True], horizontal=True, key="fj.derivation.gravity",
                   format_func=lambda g: "vertical (with gravity)" if g else "horizontal (g = 0)",
                   help="The paper's cases are all in the horizontal plane (g = 0); with "
                        "gravity the G terms and the static torques appear.")
bounds = c2.radio("Torque bounds", ["speed", "constant"], horizontal=True,
                  format_func=lambda k: "speed–torque line (eq. 36)" if k == "speed"
                  else "constant ±τs (eq. 22)")

if paper:
    rows = derivation_cache.derivation_rows(gravity, bounds)
    differs = derivation_cache.costate_differences(gravity)
else:
    job, started = derivation_cache.rows_job(n, gravity, bounds)
    if not job.done():
        st.info(f"**Deriving the model of {n} joint{'s' if n > 1 else ''} with sympy …** The first time on this server it "
                "takes about 20 s for three joints and longer for four (then it is kept on disk). It "
                "runs in the background: the page stays usable, and the steps appear here when it is "
                "done.")

        @st.fragment(run_every=1.0)
        def waiting():
            if job.done():
                st.rerun(scope="app")
            st.caption(f"deriving … {time.time() - started:.0f} s")

        waiting()
        st.stop()
    if job.exception() is not None:
        st.error(f"The derivation of {n} joints failed ({text.md(type(job.exception()).__name__)}: "
                 f"{text.md(str(job.exception())[:300])}).")
        st.button("Try again", key="fj.derivation.retry",
                  on_click=lambda: derivation_cache.retry(n, gravity, bounds))
        st.stop()
    derived = job.result()
    rows, differs = derived.rows, {}
    st.caption(f"Derived for {n} joint{'s' if n > 1 else ''} "
               + ("(read from the cache on disk)." if derived.from_disk else
                  f"in {derived.seconds:.0f} s (kept on disk for next time)."))

figures.download("Download the whole derivation (.tex)",
            lambda: derivation_cache.derivation_tex(rows, gravity=gravity, bounds=bounds, differs=differs, n=n),
            f"flexjoint_derivation_{'' if paper else f'n{n}_'}{'gravity' if gravity else 'horizontal'}_{bounds}.tex",
            "application/x-tex", key="derivation.tex")
st.caption("A complete LaTeX document (amsmath) with the compact and the expanded forms; "
           "compile it with pdflatex." if n <= 2 else
           "A complete LaTeX document (amsmath) in the named quantities (beyond two joints the "
           "inverse of D is not written out); compile it with pdflatex.")


def x_names(rows_):
    """The paper's names of state rows, e.g. "x5, x7"."""
    return ", ".join(f"x{r + 1}" for r in rows_)


def primed(rows_):
    """The time derivatives of state rows, e.g. "x2', x4'"."""
    return ", ".join(f"x{r + 1}'" for r in rows_)


lay = layout(n)
SECTIONS = [
    ("energies", "1. Energies", "Kinetic energy of the links, the payload and the motor "
     "rotors; potential energy of gravity and of the joint springs."),
    ("2", "2. Equations of motion (eq. 2)", "Lagrange's equations for the link angles "
     "(no external torque) and the motor angles (torque U)."),
    ("26", "3. State variables (eq. 26)", "The paper's choice: motor angles and the joint "
     "deflections (link − motor) with their rates — penalising "
     + ("x5 … x8" if paper else f"x{2 * n + 1} … x{4 * n}") + " reduces vibration."),
    ("31", "5. Running cost (eq. 31)", "Effort "
     + ("r1 u1² + r2 u2²" if paper else " + ".join(f"r{i} u{i}²" for i in range(1, n + 1)))
     + " plus the state weights."),
    ("32", "6. Hamiltonian (eq. 32)", "H = L + ψᵀ f, with ψ = "
     + ("(x9 … x16)." if paper else f"(x{4 * n + 1} … x{8 * n}).")),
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

by_eq = {}
for row in rows:
    by_eq.setdefault(row[0], []).append(row)


def lazy_expander(label: str, key: str):
    """An expander whose content is computed and sent only while it is open."""
    box = st.expander(label, key=f"fj.derivation.{key}", on_change="rerun")
    return box, box.open


def show_title(title: str) -> None:
    head, sep, formula = title.partition(": ")
    if sep and ("\\" in formula or "_" in formula):
        st.markdown(f"**{head}:** ${formula}$")
    else:
        st.markdown(f"**{title}**")


def show_row(title: str, latex: str, draw_long: bool = False) -> None:
    show_title(title)
    if len(latex) > _LONG and not draw_long:
        st.caption(f"A long expression ({len(latex):,} characters of LaTeX): open "
                   f"'Long expressions of this step' below, or copy it from the LaTeX source.")
    else:
        st.latex(export.aligned(latex, _WIDTH))


def named_block(named_rows) -> None:
    """The named quantities: what each is (one line each), then their definitions in one block."""
    if not named_rows:
        return
    st.markdown("**Named quantities**  \n" + "  \n".join(
        f"${formula}$: {head[0].lower() + head[1:]}" for head, _, formula in
        (title.partition(": ") for _, title, _ in named_rows)))
    st.latex(export.aligned_lines((latex for _, _, latex in named_rows), _WIDTH))


def long_block(step_rows, key: str, label: str = "Long expressions of this step") -> None:
    long_rows = [r for r in step_rows if len(r[2]) > _LONG]
    if not long_rows:
        return
    box, is_open = lazy_expander(f"{label} ({len(long_rows)}; drawing takes the browser a few "
                                 "seconds)", f"long.{key}")
    with box:
        if is_open:
            for _, title, latex in long_rows:
                show_row(title, latex, draw_long=True)


def source_block(step_rows, key: str) -> None:
    box, is_open = lazy_expander("LaTeX source of this step (copy)", f"src.{key}")
    with box:
        if is_open:
            st.code("\n\n".join(latex for _, _, latex in step_rows), language=None)


def expanded_block(step_rows, key: str, what: str) -> None:
    if not step_rows:  # beyond two joints the inverse of D is not written out
        return
    box, is_open = lazy_expander(f"Fully expanded {what}: every named quantity substituted, as "
                                 "sympy derives it and the solver's code is generated from it "
                                 f"(longest {max(len(r[2]) for r in step_rows):,} characters of "
                                 "LaTeX; drawing takes the browser a few seconds)",
                                 f"expanded.{key}")
    with box:
        if is_open:
            for _, title, latex in step_rows:
                show_row(title, latex, draw_long=True)


def plain_step(eq: str, heading: str, intro: str) -> None:
    st.header(heading)
    st.markdown(intro)
    step_rows = by_eq.get(eq, [])
    for _, title, latex in step_rows:
        show_row(title, latex)
    long_block(step_rows, eq)
    source_block(step_rows, eq)


def state_step() -> None:
    st.header("4. State space (eq. 29)")
    st.markdown(f"{primed(lay.motor_speed)} from the motor equations; {primed(lay.deflection_rate)} "
                "are link minus motor accelerations, with q1'' = −D⁻¹(C + G + "
                f"K[{x_names(lay.deflection)}]).")
    named, compact, expanded = (by_eq.get(k, []) for k in ("29-named", "29", "29-expanded"))
    named_block(named)
    st.markdown("**State equations**")
    st.latex(export.aligned_lines((latex for _, _, latex in compact), _WIDTH))
    expanded_block(expanded, "29", "state equations")
    source_block(named + compact + expanded, "29")


def joint_costate_step() -> None:
    """The exact costate equations of an arm of n != 2 joints (eq. 33 is printed for two only)."""
    st.header("7. Costate equations: exact (ψ' = −∂H/∂x, eq. 14)")
    st.markdown(
        "For each costate the exact equation, −∂H/∂x of the full Hamiltonian (the one the solver "
        "uses). With the link accelerations θ'' = −D⁻¹ h (h = C + G + K δ) kept as named "
        "quantities, each line is −∂H/∂x at fixed θ'' plus νᵀ (∂h/∂x + (∂D/∂x) θ''), with "
        f"ν = D⁻¹ [{x_names(4 * n + r for r in lay.deflection_rate)}] (the implicit-function theorem; "
        "D is symmetric). The paper prints these lines (eq. 33) for two joints only: choose n = 2 "
        "for the comparison with them.")
    named_block(by_eq.get("33-named", []))
    exact = by_eq.get("33-exact", [])
    for _, title, latex in exact:
        show_row(title, latex)
    long_block(exact, "33")
    expanded = by_eq.get("33-expanded", [])
    expanded_block(expanded, "33", "exact costate equations")
    source_block(by_eq.get("33-named", []) + exact + expanded, "33")


def costate_step() -> None:
    if not paper:
        joint_costate_step()
        return
    st.header("7. Costate equations: exact (ψ' = −∂H/∂x, eq. 14) and as printed (eq. 33)")
    n_diff = sum(differs.values())
    st.markdown(
        "For each costate: eq. 33 as printed, the exact equation (−∂H/∂x of the full "
        "Hamiltonian, the one the solver uses) and their difference, the terms the printed line "
        f"leaves out. **{n_diff} of 8 lines differ** "
        f"{'with gravity' if gravity else 'in the horizontal plane'} (a line differs when "
        "sympy finds exact − printed ≠ 0). Written with r = D q1'' + C + G at fixed link "
        "accelerations, each exact line is −w x − (kinematic costate) − (motor spring) "
        "+ μᵀ ∂r/∂x (+ k μ for the deflections), because ∂q1''/∂x = −D⁻¹ ∂r/∂x.")
    named_block(by_eq.get("33-named", []))
    kinds = ("33-printed", "33-exact", "33-omitted")
    labels = (r"\text{eq. 33 as printed:}", r"\text{exact:}", r"\text{difference:}")
    for i, lines in enumerate(zip(*(by_eq.get(k, []) for k in kinds))):
        index = 9 + i
        st.subheader(f"x{index}' (costate of x{index - 8})")
        if differs.get(index):
            st.warning(f"**differs** — the printed line {NOTES[index]}.")
        else:
            st.success("**same** — the printed line agrees with the exact one.")
        st.latex(export.aligned_lines((f"{label}\\quad {latex}" for label, (_, _, latex)
                                       in zip(labels, lines)), _WIDTH))
    expanded = by_eq.get("33-expanded", [])
    expanded_block(expanded, "33", "exact costate equations")
    source_block(by_eq.get("33-named", []) + [r for k in kinds for r in by_eq.get(k, [])]
                 + expanded, "33")


def control_step() -> None:
    st.header("8. Optimal control and torque bounds (eqs. 34–36)")
    if paper:
        st.markdown(
            "∂H/∂u = 0 gives the unconstrained torque (eq. 34; the printed eq. 35 has "
            "−x14/(r1 J1), a misprint). It is then clipped to the bounds. The speed–torque line of "
            "a DC motor acts on the **motor** speed x2, x4 (eq. 36 prints the deflection rates "
            "x6, x8, a misprint).")
    else:
        st.markdown(
            "∂H/∂u = 0 gives the unconstrained torque (eq. 34). It is then clipped to the bounds. "
            "The speed–torque line of a DC motor acts on the **motor** speeds "
            f"{x_names(lay.motor_speed)}.")
    tail = [r for eq in ("34", "36", "22", "35") for r in by_eq.get(eq, [])]
    for _, title, latex in tail:
        show_row(title, latex)
    source_block(tail, "tail")


STEPS = {heading: (lambda eq=eq, heading=heading, intro=intro: plain_step(eq, heading, intro))
         for eq, heading, intro in SECTIONS[:3]}
STEPS["4. State space (eq. 29)"] = state_step
STEPS.update({heading: (lambda eq=eq, heading=heading, intro=intro: plain_step(eq, heading, intro))
              for eq, heading, intro in SECTIONS[3:]})
STEPS["7. Costates (eq. 33)"] = costate_step
STEPS["8. Control (eqs. 34–36)"] = control_step


def rigid_step() -> None:
    st.header("9. The rigid arm (stiffness → ∞)")
    if paper:
        states_text = "4 states y1 … y4 = θ1, θ1', θ3, θ3' and their costates y5 … y8"
    else:
        states_text = (f"{2 * n} states y1 … y{2 * n} = θ1, θ1', …, θ{2 * n - 1}, θ{2 * n - 1}' "
                       f"and their costates y{2 * n + 1} … y{4 * n}" if n > 1 else
                       "2 states y1, y2 = θ1, θ1' and their costates y3, y4")
    st.markdown("Motor and link turn together (q1 = q2) and the motor inertia adds to the links: "
                f"(D + J) q'' + C + G = U, {states_text}. It is the reference of the stiffness study.")
    rigid = by_eq.get("rigid", [])
    model, *rest = rigid  # M = D + J first, then the state equations and the control
    show_row(*model[1:])
    named_block(by_eq.get("rigid-named", []))
    states = [r for r in rest if r[1].startswith("Rigid state equation")]
    st.markdown("**State equations**")
    st.latex(export.aligned_lines((latex for _, _, latex in states), _WIDTH))
    for _, title, latex in (r for r in rest if r not in states):
        show_row(title, latex)
    expanded = by_eq.get("rigid-expanded", [])
    expanded_block(expanded, "rigid", "rigid arm")
    source_block(rigid + by_eq.get("rigid-named", []) + expanded, "rigid")


STEPS["9. Rigid arm"] = rigid_step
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
