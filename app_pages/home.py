"""Home: what the paper does, what each page shows, how to cite, the printed equations' defects."""
import streamlit as st

from flexjoint.app import editors, job_widgets, router, text
from flexjoint.app.i18n import _

router.require_router()

st.title(_("Flexjoint: optimal motion of robot arms with flexible joints"))
editors.scenario_panel()

st.subheader(_("Start here"))
if st.button(_("Solve the paper's arm: open the single-solve page"), key="fj.home.start", type="primary",
             icon=":material/play_arrow:"):
    st.switch_page("app_pages/single_solve.py")
left, right = st.columns([1, 2])
with right:
    st.markdown(_(
        """
1. **Model derivation** — how the equations come out of the energies, and where the printed
   eq. 33 differs.
2. **Single solve** — press *Solve* on the default preset; watch *The arm, moving* and the
   deflections (Fig. 5); switch to least-vibration weights and compare; turn on *Live mode* and
   drag the payload.
3. **Maximum payload** — the heaviest payload for this motion, by the paper's search, the robust
   search and the direct method side by side.
4. **Stiffness study** — what joint stiffness does against the rigid arm, and why the curve is not
   monotone.
5. **Sweeps and maps** — any parameter over a grid, and the load capacity over the workspace.
"""
    ))
    st.caption(_("Anywhere on the single-solve page: *Pin* a result, change a value, solve again — "
                 "the pin stays on the charts for comparison."))

st.markdown(_(
    """
This app reproduces **M. Salehi, A. Nikoobin, "Optimal trajectory planning of flexible joint
manipulator: maximum load carrying capacity – minimum vibration"**.

**What the paper does.** Each joint of a two-link arm is a torsional spring between the motor
and the link (Spong's model, eqs. 1–2), so the links lag behind the motors and vibrate. The
paper moves the tip from (1, 0) m to (0, 1.73) m in 1 s and asks for the best torque history:

- *least effort* — the smallest torques (`W1 = W2 = 0`), or
- *least vibration* — also penalise the spring deflections and their rates
  (`W1 = diag(1)`, `W2 = diag(1, 1, 100, 100)`, eq. 9 / 31),

within the motors' torque limits (a speed–torque line, eq. 36). It uses the *indirect*
method: Pontryagin's conditions turn the problem into 8 state and 8 costate equations with
conditions at both ends (a two-point boundary value problem), solved by collocation (MATLAB's
`bvp4c`; here `scipy`'s `solve_bvp`, the same algorithm). A modified control law ramps the
torques at the start and the end (eq. 24) so that they do not jump. Finally it searches for the
**maximum payload** the arm can carry in that time (Fig. 3): 11.3 kg with least-effort weights
and 11.1 kg with least-vibration weights.
"""
))

st.markdown(_(
    "**Beyond the paper.** The same method for arms of 1 to 4 flexible joints (the presets "
    "*one_link_flexible*, *three_link_flexible* and *four_link_flexible* beside the paper's cases), "
    "checked against a second method everywhere; a live mode for lectures; pins that keep a result "
    "to compare with later ones; sweeps and workspace maps, on a Dask cluster if you have one; and "
    "the whole app in Persian."))


st.subheader(_("The pages"))
st.markdown(_(
    """
| page | what you see |
|---|---|
| **Model derivation** | The equations derived by sympy from the energies, step by step with the paper's numbers: eq. 2 → state variables (eq. 26) → state space (eq. 29) → Hamiltonian (eq. 32) → exact costate equations beside the printed eq. 33 → control law and bounds (eqs. 34–36) → the rigid arm. Download as a LaTeX file. |
| **Single solve** | Edit payload, stiffness, weights, bounds, time and end points, press *Solve*, and get the paper's figures: deflections (Fig. 5), deflection rates (Fig. 6), motor speeds (Fig. 7), torques with their bounds (Fig. 8), link angles, the tip path, the costates and the arm itself with a time slider. Overlay least effort and least vibration, and check the result with a second method (direct transcription solved by IPOPT). |
| **Maximum payload** | The paper's search (Fig. 3), a robust search of the true feasibility limit, and a check by a second method (direct transcription); live progress; the result beside the paper's 11.3 / 11.1 kg; the trajectories at the maximum (Figs. 9–11). |
| **Stiffness study** | Maximum payload and vibration against joint stiffness, with the rigid arm as the reference. |

The **sidebar** picks a preset (the paper's cases are shipped; your own are saved in your
presets folder) and shows its key values. Every page has a *Scenario and presets* panel to edit
any field, save it as a new preset, reset it, download it as TOML or upload a TOML file. Every
chart downloads as PNG and SVG, every table as CSV.
"""
))

st.subheader(_("What the printed equations get wrong"))
st.markdown(_(
    """
The app derives every equation itself instead of copying the paper, because some printed ones
are incomplete. In plain words:

- **The costate equations (eq. 33) leave out terms.** The inertia `D` and the velocity terms
  `C` depend on the elbow angle `x3 + x7`, and `C` also depends on the speeds `x2 + x6`,
  `x4 + x8`; the printed lines for `x10, x11, x12, x14, x15, x16` treat them as constants. Only
  the `x9` line and (in the horizontal plane) the `x13` line are complete. The `x15` line also
  has the first motor's inertia `J_r1` where the second's `J_r2` belongs. The *Model derivation*
  page shows the exact lines beside the printed ones and marks which differ.
- **The control law (eq. 35)** prints the unclipped torque as `−x14/(r1 J1)`; setting
  `∂H/∂u = 0` (eq. 34) gives `(x14 − x10)/(r1 J1)`, which is what the app uses.
- **The torque bounds (eq. 36)** use the deflection rates `x6, x8` in the speed–torque line; a
  DC motor's torque limit depends on the *motor* speed, `x2, x4`.
- **Table 1** gives the spring constant in N/m; a torsional spring is in N·m/rad.
- The paper does not print the centre-of-mass distances; the inertia `m L²/12` of Table 1 is a
  uniform rod, so `Lc = L/2`.

And one point about the result: whether the arm *can* carry a payload does not depend on the
weights of the cost, so the true maximum payload is one number for both weightings. The paper's
two figures (11.3 and 11.1 kg) come from where its search stopped converging.
"""
))

st.subheader(_("How to cite"))
st.markdown(_("The method and the cases:"))
CITATION = (
    'M. Salehi, A. Nikoobin, "Optimal trajectory planning of flexible joint manipulator:\n'
    'maximum load carrying capacity – minimum vibration".\n'
    "Predecessor: M. H. Korayem, A. Nikoobin, Int. J. Adv. Manuf. Technol. 37 (2008) 1045–1060.\n"
    "Joint model: M. W. Spong, \"Modeling and control of elastic joint robots\", J. Dyn. Syst. Meas. Control 109 (1987)."
)
st.markdown("> " + "  \n> ".join(text.md(line) for line in CITATION.splitlines()))
# the copyable block is drawn only when opened: a code block costs a first paint ~0.3 s
citation = st.expander(_("Citation as plain text (copy)"), key="fj.home.citation", on_change="rerun")
with citation:
    if citation.open:
        st.code(CITATION, language=None)
st.markdown(_("This software: *Flexjoint — optimal trajectories of flexible-joint arms (a "
              "reproduction of Salehi & Nikoobin)*, with the version you used and the "
              "scenario file (download it from the *Scenario and presets* panel)."))

with left:     # last: its solve (the first time on a server) holds up none of the text above
    job_widgets.show_home_picture(_("The paper's arm moving its tip from (1, 0) m to (0, 1.73) m in "
                                    "1 s: five instants of the least-effort motion, faint to solid."))
