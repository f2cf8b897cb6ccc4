"""Model derivation: the sympy-derived equations, step by step with the paper's numbers."""
import time

import streamlit as st

from flexjoint.app import derivation_cache, editors, figures, router, text
from flexjoint.app.i18n import N_, _, labelled, ltr, ngettext
from flexjoint.app.vocabulary import derivation_title
from flexjoint.files import export
from flexjoint.model.layout import layout

router.require_router()

st.title(_("Model derivation"))
editors.scenario_panel()

intro = st.container()
c0, c1, c2 = st.columns([1, 1, 1])
n = c0.radio(_("Number of joints n"), [1, 2, 3, 4], index=1, horizontal=True, key="fj.derivation.n",
             help=_("The paper derives its equations for n joints and prints them for two: n = 2 shows "
                    "the paper's equation numbers and compares the exact costate equations with the "
                    "printed eq. 33. Other n show the same steps without that comparison (derived "
                    "the first time in the background: about 20 s or more for three and four joints)."))
paper = n == 2
if paper:
    intro.markdown(_(
        "Every equation below is derived by **sympy** from the energies of the arm — none is "
        "copied from the paper. The numbers are the paper's (Salehi & Nikoobin). The numerical "
        "solver runs on code generated from exactly these expressions. Symbols: link angles "
        "$\\theta_1, \\theta_3$ ($\\theta_3$ relative to link 1), motor angles "
        "$\\theta_2, \\theta_4$; states $x_1 \\dots x_8$ (eq. 26), costates "
        "$x_9 \\dots x_{16}$. The state space and the costate equations are written, as a paper "
        "would, in a few named quantities (d11, d12, d22, Δ, …); their fully expanded forms are "
        "one click away in each step and in the .tex file."))
else:
    angles = (_("link angle {link}, motor angle {motor}").format(link=r"$\theta_1$", motor=r"$\theta_2$")
              if n == 1 else
              _("link angles {links} (each relative to the link before), motor angles {motors}").format(
                  links=rf"$\theta_1, \theta_3, \dots, \theta_{{{2 * n - 1}}}$",
                  motors=rf"$\theta_2, \theta_4, \dots, \theta_{{{2 * n}}}$"))
    intro.markdown(
        ngettext("Every equation below is derived by **sympy** from the energies of an arm of **{n} "
                 "joint**, in the steps and with the equation numbers the paper uses for two.",
                 "Every equation below is derived by **sympy** from the energies of an arm of **{n} "
                 "joints**, in the steps and with the equation numbers the paper uses for two.", n).format(n=n)
        + " " + _("The numerical solver runs on code generated from exactly these expressions. "
                  "Symbols: {angles}; states {states}, costates {costates}. The state space and the "
                  "costate equations are written with the inverse of D kept as named quantities (its "
                  "entries, Δ = det D, the link accelerations, ν)").format(
            angles=angles, states=rf"$x_1 \dots x_{{{4 * n}}}$",
            costates=rf"$x_{{{4 * n + 1}}} \dots x_{{{8 * n}}}$")
        + (_("; their fully expanded forms are one click away in each step and in the .tex file.")
           if n == 1 else _("; for more than two joints the inverse is not written out.")))

_LONG = 1200  # characters of LaTeX above which an expression is drawn only on request
_WIDTH = 300  # characters of LaTeX per displayed line (KaTeX scrolls sideways beyond)

gravity = c1.radio(_("Plane of motion"), [False, True], horizontal=True, key="fj.derivation.gravity",
                   format_func=labelled([False, True],
                                        lambda g: _("vertical (with gravity)") if g else _("horizontal (g = 0)"),
                                        key="fj.derivation.gravity"),
                   help=_("The paper's cases are all in the horizontal plane (g = 0); with "
                          "gravity the G terms and the static torques appear."))
bounds = c2.radio(_("Torque bounds"), ["speed", "constant"], horizontal=True, key="fj.derivation.bounds",
                  format_func=labelled(["speed", "constant"],
                                       lambda k: _("speed–torque line (eq. 36)") if k == "speed"
                                       else _("constant ±τs (eq. 22)"), key="fj.derivation.bounds"))

if paper:
    rows = derivation_cache.derivation_rows(gravity, bounds)
    differs = derivation_cache.costate_differences(gravity)
else:
    job, started = derivation_cache.rows_job(n, gravity, bounds)
    if not job.done():
        st.info(ngettext("**Deriving the model of {n} joint with sympy …**",
                         "**Deriving the model of {n} joints with sympy …**", n).format(n=n) + " "
                + _("The first time on this server it takes about 20 s for three joints and longer for "
                    "four (then it is kept on disk). It runs in the background: the page stays usable, "
                    "and the steps appear here when it is done."))

        @st.fragment(run_every=1.0)
        def waiting():
            if job.done():
                st.rerun(scope="app")
            st.caption(_("deriving … {seconds}").format(seconds=ltr(f"{time.time() - started:.0f} s")))

        waiting()
        st.stop()
    if job.exception() is not None:
        st.error(_("The derivation of {n} joints failed ({error}).").format(
            n=n, error=ltr(f"{text.md(type(job.exception()).__name__)}: {text.md(str(job.exception())[:300])}")))
        st.button(_("Try again"), key="fj.derivation.retry",
                  on_click=lambda: derivation_cache.retry(n, gravity, bounds))
        st.stop()
    derived = job.result()
    rows, differs = derived.rows, {}
    st.caption(ngettext("Derived for {n} joint", "Derived for {n} joints", n).format(n=n) + " "
               + (_("(read from the cache on disk).") if derived.from_disk else
                  _("in {seconds} (kept on disk for next time).").format(seconds=ltr(f"{derived.seconds:.0f} s"))))

figures.download(_("Download the whole derivation (.tex)"),
            lambda: derivation_cache.derivation_tex(rows, gravity=gravity, bounds=bounds, differs=differs, n=n),
            f"flexjoint_derivation_{'' if paper else f'n{n}_'}{'gravity' if gravity else 'horizontal'}_{bounds}.tex",
            "application/x-tex", key="derivation.tex")
st.caption(_("A complete LaTeX document (amsmath) with the compact and the expanded forms; "
             "compile it with pdflatex.") if n <= 2 else
           _("A complete LaTeX document (amsmath) in the named quantities (beyond two joints the "
             "inverse of D is not written out); compile it with pdflatex."))


def x_names(rows_):
    """The paper's names of state rows, e.g. "x5, x7"."""
    return ", ".join(f"x{r + 1}" for r in rows_)


def primed(rows_):
    """The time derivatives of state rows, e.g. "x2', x4'"."""
    return ", ".join(f"x{r + 1}'" for r in rows_)


lay = layout(n)
# (eq, heading, intro): the intros are the catalog's templates, their parameters filled in here
SECTIONS = [
    ("energies", N_("1. Energies"), N_("Kinetic energy of the links, the payload and the motor "
     "rotors; potential energy of gravity and of the joint springs.")),
    ("2", N_("2. Equations of motion (eq. 2)"), N_("Lagrange's equations for the link angles "
     "(no external torque) and the motor angles (torque U).")),
    ("26", N_("3. State variables (eq. 26)"), N_("The paper's choice: motor angles and the joint "
     "deflections (link − motor) with their rates — penalising {states} reduces vibration.")),
    ("31", N_("5. Running cost (eq. 31)"), N_("Effort {effort} plus the state weights.")),
    ("32", N_("6. Hamiltonian (eq. 32)"), N_("H = L + ψᵀ f, with ψ = {costates}.")),
]
SECTION_VALUES = {
    "states": ltr("x5 … x8" if paper else f"x{2 * n + 1} … x{4 * n}"),
    "effort": ltr("r1 u1² + r2 u2²" if paper else " + ".join(f"r{i} u{i}²" for i in range(1, n + 1))),
    "costates": ltr("(x9 … x16)" if paper else f"(x{4 * n + 1} … x{8 * n})"),
}

NOTES = {
    9: N_("complete in the horizontal plane; with gravity G depends on x1 and the printed line "
          "misses ∂G/∂x1"),
    10: N_("misses the terms from C depending on the speeds x2 + x6, x4 + x8"),
    11: N_("prints −w3 x3 only: misses that D and C depend on the elbow angle x3 + x7"),
    12: N_("misses the terms from C depending on the speeds"),
    13: N_("complete in the horizontal plane; with gravity it misses ∂G/∂x5"),
    14: N_("misses the terms from C depending on the speeds"),
    15: N_("misses that D and C depend on x3 + x7, and has J_r1 where J_r2 belongs"),
    16: N_("misses the terms from C depending on the speeds"),
}

by_eq = {}
for row in rows:
    by_eq.setdefault(row[0], []).append(row)


def lazy_expander(label: str, key: str):
    """An expander whose content is computed and sent only while it is open."""
    box = st.expander(label, key=f"fj.derivation.{key}", on_change="rerun")
    return box, box.open


def show_title(title: str) -> None:
    whole = _(title)
    if whole != title:  # a title of the catalog as a whole (e.g. "Potential energy: gravity")
        st.markdown(f"**{whole}**")
        return
    head, sep, formula = title.partition(": ")
    if sep and ("\\" in formula or "_" in formula):
        st.markdown(f"**{derivation_title(head)}:** ${formula}$")
    elif sep:
        st.markdown(f"**{derivation_title(head)}: {ltr(formula)}**")
    else:
        st.markdown(f"**{derivation_title(title)}**")


def show_row(title: str, latex: str, draw_long: bool = False) -> None:
    show_title(title)
    if len(latex) > _LONG and not draw_long:
        st.caption(_("A long expression ({n} characters of LaTeX): open "
                     "'Long expressions of this step' below, or copy it from the LaTeX source.").format(
            n=ltr(f"{len(latex):,}")))
    else:
        st.latex(export.aligned(latex, _WIDTH))


def named_block(named_rows) -> None:
    """The named quantities: what each is (one line each), then their definitions in one block."""
    if not named_rows:
        return
    heads = (derivation_title(head) for head in (title.partition(": ")[0] for _n, title, _l in named_rows))
    st.markdown(_("**Named quantities**") + "  \n" + "  \n".join(
        f"${title.partition(': ')[2]}$: {head[0].lower() + head[1:]}"
        for head, (_n, title, _l) in zip(heads, named_rows)))
    st.latex(export.aligned_lines((latex for _eq, _title, latex in named_rows), _WIDTH))


def long_block(step_rows, key: str, label: str = N_("Long expressions of this step")) -> None:
    long_rows = [r for r in step_rows if len(r[2]) > _LONG]
    if not long_rows:
        return
    box, is_open = lazy_expander(_("{label} ({n}; drawing takes the browser a few seconds)").format(
        label=_(label), n=len(long_rows)), f"long.{key}")
    with box:
        if is_open:
            for _eq, title, latex in long_rows:
                show_row(title, latex, draw_long=True)


def source_block(step_rows, key: str) -> None:
    box, is_open = lazy_expander(_("LaTeX source of this step (copy)"), f"src.{key}")
    with box:
        if is_open:
            st.code("\n\n".join(latex for _eq, _title, latex in step_rows), language=None)


def expanded_block(step_rows, key: str, what: str) -> None:
    if not step_rows:  # beyond two joints the inverse of D is not written out
        return
    box, is_open = lazy_expander(_("Fully expanded {what}: every named quantity substituted, as "
                                   "sympy derives it and the solver's code is generated from it "
                                   "(longest {n} characters of LaTeX; drawing takes the browser a few "
                                   "seconds)").format(what=_(what), n=ltr(f"{max(len(r[2]) for r in step_rows):,}")),
                                 f"expanded.{key}")
    with box:
        if is_open:
            for _eq, title, latex in step_rows:
                show_row(title, latex, draw_long=True)


def plain_step(eq: str, heading: str, intro: str) -> None:
    st.header(_(heading))
    st.markdown(_(intro).format(**SECTION_VALUES))
    step_rows = by_eq.get(eq, [])
    for _eq, title, latex in step_rows:
        show_row(title, latex)
    long_block(step_rows, eq)
    source_block(step_rows, eq)


def state_step() -> None:
    st.header(_("4. State space (eq. 29)"))
    st.markdown(_("{speeds} from the motor equations; {rates} are link minus motor accelerations, with "
                  "{accelerations}.").format(
        speeds=ltr(primed(lay.motor_speed)), rates=ltr(primed(lay.deflection_rate)),
        accelerations=ltr(f"q1'' = −D⁻¹(C + G + K[{x_names(lay.deflection)}])")))
    named, compact, expanded = (by_eq.get(k, []) for k in ("29-named", "29", "29-expanded"))
    named_block(named)
    st.markdown(_("**State equations**"))
    st.latex(export.aligned_lines((latex for _eq, _title, latex in compact), _WIDTH))
    expanded_block(expanded, "29", N_("state equations"))
    source_block(named + compact + expanded, "29")


def joint_costate_step() -> None:
    """The exact costate equations of an arm of n != 2 joints (eq. 33 is printed for two only)."""
    st.header(_("7. Costate equations: exact (ψ' = −∂H/∂x, eq. 14)"))
    st.markdown(_(
        "For each costate the exact equation, −∂H/∂x of the full Hamiltonian (the one the solver "
        "uses). With the link accelerations θ'' = −D⁻¹ h (h = C + G + K δ) kept as named "
        "quantities, each line is −∂H/∂x at fixed θ'' plus νᵀ (∂h/∂x + (∂D/∂x) θ''), with "
        "{nu} (the implicit-function theorem; D is symmetric). The paper prints these lines (eq. 33) "
        "for two joints only: choose n = 2 for the comparison with them.").format(
        nu=ltr(f"ν = D⁻¹ [{x_names(4 * n + r for r in lay.deflection_rate)}]")))
    named_block(by_eq.get("33-named", []))
    exact = by_eq.get("33-exact", [])
    for _eq, title, latex in exact:
        show_row(title, latex)
    long_block(exact, "33")
    expanded = by_eq.get("33-expanded", [])
    expanded_block(expanded, "33", N_("exact costate equations"))
    source_block(by_eq.get("33-named", []) + exact + expanded, "33")


def costate_step() -> None:
    if not paper:
        joint_costate_step()
        return
    st.header(_("7. Costate equations: exact (ψ' = −∂H/∂x, eq. 14) and as printed (eq. 33)"))
    n_diff = sum(differs.values())
    st.markdown(_(
        "For each costate: eq. 33 as printed, the exact equation (−∂H/∂x of the full "
        "Hamiltonian, the one the solver uses) and their difference, the terms the printed line "
        "leaves out. **{n} of 8 lines differ** {where} (a line differs when "
        "sympy finds exact − printed ≠ 0). Written with r = D q1'' + C + G at fixed link "
        "accelerations, each exact line is −w x − (kinematic costate) − (motor spring) "
        "+ μᵀ ∂r/∂x (+ k μ for the deflections), because ∂q1''/∂x = −D⁻¹ ∂r/∂x.").format(
        n=n_diff, where=_("with gravity") if gravity else _("in the horizontal plane")))
    named_block(by_eq.get("33-named", []))
    kinds = ("33-printed", "33-exact", "33-omitted")
    labels = tuple(r"\text{" + _(label) + "}" for label in (
        N_("eq. 33 as printed:"), N_("exact:"), N_("difference:")))  # words of the catalog: no LaTeX specials
    for i, lines in enumerate(zip(*(by_eq.get(k, []) for k in kinds))):
        index = 9 + i
        st.subheader(_("{costate} (costate of {state})").format(costate=ltr(f"x{index}'"),
                                                               state=ltr(f"x{index - 8}")))
        if differs.get(index):
            st.warning(_("**differs** — the printed line {note}.").format(note=_(NOTES[index])))
        else:
            st.success(_("**same** — the printed line agrees with the exact one."))
        st.latex(export.aligned_lines((f"{label}\\quad {latex}" for label, (_eq, _title, latex)
                                       in zip(labels, lines)), _WIDTH))
    expanded = by_eq.get("33-expanded", [])
    expanded_block(expanded, "33", N_("exact costate equations"))
    source_block(by_eq.get("33-named", []) + [r for k in kinds for r in by_eq.get(k, [])]
                 + expanded, "33")


def control_step() -> None:
    st.header(_("8. Optimal control and torque bounds (eqs. 34–36)"))
    if paper:
        st.markdown(_(
            "∂H/∂u = 0 gives the unconstrained torque (eq. 34; the printed eq. 35 has "
            "−x14/(r1 J1), a misprint). It is then clipped to the bounds. The speed–torque line of "
            "a DC motor acts on the **motor** speed x2, x4 (eq. 36 prints the deflection rates "
            "x6, x8, a misprint)."))
    else:
        st.markdown(_(
            "∂H/∂u = 0 gives the unconstrained torque (eq. 34). It is then clipped to the bounds. "
            "The speed–torque line of a DC motor acts on the **motor** speeds {speeds}.").format(
            speeds=ltr(x_names(lay.motor_speed))))
    tail = [r for eq in ("34", "36", "22", "35") for r in by_eq.get(eq, [])]
    for _eq, title, latex in tail:
        show_row(title, latex)
    source_block(tail, "tail")


STEPS = {heading: (lambda eq=eq, heading=heading, intro=intro: plain_step(eq, heading, intro))
         for eq, heading, intro in SECTIONS[:3]}
STEPS[N_("4. State space (eq. 29)")] = state_step
STEPS.update({heading: (lambda eq=eq, heading=heading, intro=intro: plain_step(eq, heading, intro))
              for eq, heading, intro in SECTIONS[3:]})
STEPS[N_("7. Costates (eq. 33)")] = costate_step
STEPS[N_("8. Control (eqs. 34–36)")] = control_step


def rigid_step() -> None:
    st.header(_("9. The rigid arm (stiffness → ∞)"))
    if paper:
        states, costates = "y1 … y4 = θ1, θ1', θ3, θ3'", "y5 … y8"
    elif n > 1:
        states = f"y1 … y{2 * n} = θ1, θ1', …, θ{2 * n - 1}, θ{2 * n - 1}'"
        costates = f"y{2 * n + 1} … y{4 * n}"
    else:
        states, costates = "y1, y2 = θ1, θ1'", "y3, y4"
    st.markdown(_("Motor and link turn together (q1 = q2) and the motor inertia adds to the links: "
                  "(D + J) q'' + C + G = U, {n} states {states} and their costates {costates}. It is the "
                  "reference of the stiffness study.").format(n=2 * n, states=ltr(states),
                                                              costates=ltr(costates)))
    rigid = by_eq.get("rigid", [])
    model, *rest = rigid  # M = D + J first, then the state equations and the control
    show_row(*model[1:])
    named_block(by_eq.get("rigid-named", []))
    states = [r for r in rest if r[1].startswith("Rigid state equation")]
    st.markdown(_("**State equations**"))
    st.latex(export.aligned_lines((latex for _eq, _title, latex in states), _WIDTH))
    for _eq, title, latex in (r for r in rest if r not in states):
        show_row(title, latex)
    expanded = by_eq.get("rigid-expanded", [])
    expanded_block(expanded, "rigid", N_("rigid arm"))
    source_block(rigid + by_eq.get("rigid-named", []) + expanded, "rigid")


STEPS[N_("9. Rigid arm")] = rigid_step
ALL = N_("All steps")

step = st.radio(_("Step"), [*STEPS, ALL], horizontal=True, key="fj.derivation.step",
                format_func=labelled([*STEPS, ALL], lambda k: _(k).split(" (")[0] if k != ALL else _(k),
                                     key="fj.derivation.step"),
                help=_("One step of the derivation at a time, in the paper's order; 'All steps' "
                       "shows the whole derivation on one page."))
for name, draw in STEPS.items():
    if step in (name, ALL):
        draw()
names = list(STEPS)
if step != ALL and names.index(step) + 1 < len(names):
    following = names[names.index(step) + 1]

    def go_next(following=following):
        st.session_state["fj.derivation.step"] = following

    st.button(_("Next step: {step}").format(step=_(following).split(" (")[0]), on_click=go_next,
              key="fj.derivation.next")
