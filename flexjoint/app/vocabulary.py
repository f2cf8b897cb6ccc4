"""Texts of the core that the app shows, marked for the catalogs.

The core (model, solvers, studies) writes English for the command line; these are the words of
it that reach the screen as data rather than as a literal of the app: field names
(:data:`~flexjoint.model.scenario.FIELD_SPECS` ``what``), weighting names, the element labels of
per-joint fields, the statuses' leads (:class:`~flexjoint.status.Status`) and the collocation
solver's details (:data:`~flexjoint.solvers.solve.CODE_MESSAGES`).  They are translated where they
are shown (``_(spec.what)``, :func:`flexjoint.app.text.message_text`);
``tests/test_i18n.py`` checks that every one of them is listed here, so that a new field or
message of the core cannot reach a Persian page in English unnoticed.
"""
from __future__ import annotations

import re
from typing import Any

from flexjoint.app.i18n import N_, _, ltr

__all__ = ["CORE_TEXTS", "PRESET_TITLES", "CHART_TEXTS", "DERIVATION_TITLES", "derivation_title",
           "MESSAGE_PATTERNS", "message_detail"]

CORE_TEXTS = (
    # the message of a refused value (flexjoint/model/errors.py ScenarioError.TEMPLATE)
    N_("{field} = {value} is not allowed: {allowed}"),
    # FIELD_SPECS "what" (flexjoint/model/scenario.py)
    N_("number of joints"), N_("link length"), N_("link mass"),
    N_("link inertia about the centre of mass"), N_("centre-of-mass distance from the joint"),
    N_("motor inertia"), N_("stiffness"), N_("payload"), N_("gravity"), N_("stall torque"),
    N_("no-load motor speed"),
    N_("state weights W1 on the odd states (x1, x3, x5, x7 for two joints)"),
    N_("state weights W2 on the even states (x2, x4, x6, x8 for two joints)"),
    N_("control weights R"), N_("end-position error weight Wp"), N_("end-velocity error weight Wv"),
    N_("final time"), N_("ramp length"), N_("most re-solves of eq. 24 (1 = as printed)"), N_("collocation tolerance"),
    N_("boundary-condition tolerance"), N_("maximum number of mesh nodes"),
    N_("initial number of mesh nodes"), N_("search start payload"), N_("search initial step"),
    N_("search accuracy e"), N_("smallest stiffness of the study"),
    N_("largest stiffness of the study"), N_("number of stiffness values"),
    N_("payload of the stiffness study"), N_("joint angle"), N_("tip point"),
    # element labels of per-joint fields
    N_("joint 1"), N_("joint 2"), N_("joint 3"), N_("joint 4"),
    # weightings (flexjoint/model/scenario.py WEIGHTINGS, weighting_of) and endpoint words
    N_("least effort"), N_("least vibration"), N_("custom"), N_("custom weights"),
    N_("down"), N_("up"),
    # the payload searches' methods (flexjoint/studies/payload.py PayloadResult.method)
    N_("paper"), N_("robust"), N_("direct"),
    # the statuses' leads (flexjoint/status.py)
    N_("converged"), N_("infeasible"), N_("stopped: the time budget ran out"),
    N_("stopped by the user"), N_("did not converge"), N_("failed"),
    # the statuses' values (shown alone in progress bars and tables)
    N_("budget"), N_("cancelled"), N_("stalled"),
    # a job's states (flexjoint/app/jobs.py) and a sweep point's extra states
    N_("queued"), N_("running"), N_("done"), N_("finished"), N_("unreachable"),
    # the collocation solver's details (flexjoint/solvers/solve.py CODE_MESSAGES)
    N_("the collocation residual and all boundary conditions meet the requested tolerances"),
    N_("the mesh cap was reached before the residual met the tolerance. Near the maximum payload "
       "this means the torque bounds barely allow the motion; otherwise raise solver.max_nodes or "
       "loosen solver.tol"),
    N_("the Newton iteration met a singular Jacobian — typically the torques sit on their bounds "
       "so long that the costates no longer steer the motion (payload too large for the bounds, or "
       "a poor initial guess)"),
    N_("the requested tolerance is below what double precision can resolve on this mesh"),
    N_("the integration produced NaN or infinite values (the iteration diverged)"),
    N_("the solve had not converged yet"),
    N_("the boundary conditions are not met to solver.bc_tol"),
    N_("the solve was stopped before it converged"),
    # a sweep's metrics (flexjoint/studies/sweep.py METRIC_LABELS)
    N_("maximum payload (kg)"), N_("maximum payload, direct method (kg)"), N_("total cost J"),
    N_("peak deflection max(|x5|, |x7|) (rad)"), N_("RMS vibration of x5..x8"),
    N_("peak motor torque max |u| (N·m)"),
    # a compared case's label (flexjoint/studies/compare.py LABEL_RULE, TAKEN_RULE; app/pins.py)
    N_("1 to 40 printable characters"), N_("a label not used by another case or pin"),
    N_("at most 4 pins: remove one first"), N_("label"),
    # why a file of the presets folder is ignored (flexjoint/files/presets.py IGNORED_REASONS)
    N_("the suffix must be .toml, in lowercase"), N_("the name is longer than 64 characters"),
    N_("a name holds only a-z, 0-9, _ and - (no capitals, spaces, accents or lookalike letters) "
       "and starts with a letter or digit"),
    N_("a symbolic link to nothing"), N_("a symbolic link that loops"), N_("a folder, not a file"),
    N_("a FIFO, not a file"), N_("a device, not a file"), N_("a socket or other special file, not a file"),
    N_("a shipped preset has this name (the shipped one is used): rename the file"),
    N_("its kind cannot be read"),
)

#: The titles of the shipped presets (``presets/*.toml`` ``[meta] title``), shown in the sidebar's
#: picker; a user's own preset keeps its title as written.
PRESET_TITLES = (
    N_("Case 4-1 (a): least effort, 2 kg"), N_("Case 4-1 (b): least vibration, 2 kg"),
    N_("Case 4-2 (a): maximum payload, least effort"),
    N_("Case 4-2 (b): maximum payload, least vibration"),
    N_("One flexible joint (Table 1 link and motor, k = 5000)"),
    N_("Stiffness study: flexible against rigid arm"), N_("Table 1 base case (least effort)"),
    N_("Three flexible joints (Table 1 links and motors, k = 5000)"),
    N_("Demo: vertical plane with gravity"),
    N_("Four flexible joints (Table 1 links and motors, k = 5000)"),
)

#: Words of the charts (:mod:`flexjoint.files.charts`) that come from tables of the core: the
#: quantities (``QUANTITIES`` what / symbols / figure), the state labels of
#: :mod:`flexjoint.model.layout` and the sweep metrics' axis titles (``_SWEEP_LABELS``).
CHART_TEXTS = (
    N_("deflection"), N_("deflection rate"), N_("motor speed"), N_("motor angle"), N_("link angle"),
    # (the symbols of the other quantities, x5 = θ1 − θ2 …, are formulas and stay as they are)
    N_("θ1 = x1 + x5 (link 1)"), N_("θ3 = x3 + x7 (link 2 relative to link 1)"),
    N_("Fig. 5"), N_("Fig. 6"), N_("Fig. 7"), N_("Fig. 8"),
    N_("motor 1 angle"), N_("motor 1 speed"), N_("motor 2 angle"), N_("motor 2 speed"),
    N_("joint 1 deflection"), N_("joint 1 deflection rate"), N_("joint 2 deflection"),
    N_("joint 2 deflection rate"), N_("link 1 angle"), N_("link 1 speed"), N_("link 2 angle"),
    N_("link 2 speed"),
    N_("maximum payload mp (kg)"), N_("time t (s)"), N_("joint stiffness k (N·m/rad, log scale)"),
    N_("start (t = 0)"), N_("end (t = tf)"), N_("base joint"), N_("joint"),
    # the workspace map's markers (flexjoint.files.charts._MAP_KINDS)
    N_("start pose: the arm and its tip"), N_("no converged answer"), N_("unreachable (outside the reach)"),
)

#: The titles of the derivation's rows (:meth:`flexjoint.model.derivation.Derivation.equations`,
#: the part before ``": "``) that are not numbered (those are :data:`_NUMBERED`).
DERIVATION_TITLES = (
    N_("Kinetic energy of the links and payload"), N_("Kinetic energy of the motor rotors"),
    N_("Potential energy"), N_("Link equations (Lagrange)"), N_("Velocity terms"),
    N_("Gravity terms"), N_("Motor equations"), N_("State variables"),
    N_("Inertia constants of the links and the payload (eqs. 27–28)"),
    N_("Link angles, motor angle + deflection (θ3 relative to link 1)"), N_("Link speeds"),
    N_("Entries of the inertia matrix D (eq. 27)"), N_("Determinant of D and the paper's P"),
    N_("Link torques other than inertia, h = C + G + K (q1 − q2)"),
    N_("Link accelerations, from D q1'' + h = 0 (eq. 2)"), N_("Running cost"), N_("Hamiltonian"),
    N_("The link-row costates x14, x16 through the inverse of D"),
    N_("Optimal control, ∂H/∂u = 0"), N_("Torque bounds (motor speeds x2, x4)"),
    N_("Saturated control law"), N_("Rigid arm (k → ∞)"),
    N_("Entries of M = D + J (the motor inertias add to the links)"), N_("Determinant of M"),
    N_("Velocity and gravity torques, h = C + G"),
    N_("The speed costates y6, y8 through the inverse of M"),
    N_("Rigid optimal control, ∂H/∂u = 0"), N_("Rigid arm"), N_("Rigid optimal control"),
    # the rows of an arm of n != 2 joints (flexjoint/app/derivation_cache.py joint_rows)
    N_("Potential energy: gravity"), N_("Potential energy: joint springs"),
    N_("Entries of the link inertia matrix D (eq. 2)"), N_("Determinant Δ = det D"),
    N_("Entries of D⁻¹ = adj D / Δ"), N_("ν = D⁻¹ (costates of the deflection rates)"),
    N_("Link accelerations −D⁻¹ (C + G + K δ)"),
    N_("Entries of M = D + J (motor inertias added to the links)"), N_("Determinant Δ_M = det M"),
    N_("Entries of M⁻¹ = adj M / Δ_M"), N_("ν = M⁻¹ (costates of the link speeds)"),
    N_("Link accelerations M⁻¹ (U − C − G)"), N_("Link torques h = C + G + K δ"),
    N_("Velocity and gravity torques h = C + G (no deflection)"),
)

#: Numbered titles: pattern, and the catalog's template with the pattern's groups as parameters.
_NUMBERED = (
    (re.compile(r"^State equation for (x\d+)$"), N_("State equation for {a}")),
    (re.compile(r"^Costate (x\d+) = (−∂H/∂x\d+) \(exact\)$"), N_("Costate {a} = {b} (exact)")),
    (re.compile(r"^Costate (x\d+) as printed in eq\. 33$"), N_("Costate {a} as printed in eq. 33")),
    (re.compile(r"^Costate (x\d+)$"), N_("Costate {a}")),
    (re.compile(r"^Rigid state equation (y\d+)$"), N_("Rigid state equation {a}")),
    (re.compile(r"^Torque bounds \(motor speeds (.+)\)$"), N_("Torque bounds (motor speeds {a})")),
)


#: The details of the studies' messages that carry numbers (flexjoint/studies/payload.py,
#: stiffness.py): pattern, the catalog's template, and which groups are messages themselves
#: (translated in turn).  The numbers and units stay as they are, as left-to-right islands.
MESSAGE_PATTERNS = (
    (re.compile(r"^the step fell below e = (\S+ kg): the solver converges at (\S+ kg); the last failure "
                r"was at (\S+ kg) \((.*)\)$"),
     N_("the step fell below e = {a}: the solver converges at {b}; the last failure was at {c} ({d})"), "d"),
    (re.compile(r"^the maximum lies in (\[\S+, \S+\] kg) \(certified gap (\S+ ≤ \S+)\)$"),
     N_("the maximum lies in {a} (certified gap {b})"), ""),
    (re.compile(r"^the solver did not converge even at the start payload (\S+ kg) \((.*)\)$"),
     N_("the solver did not converge even at the start payload {a} ({b})"), "b"),
    (re.compile(r"^the search stopped after (\d+) trials at (\S+ kg)$"),
     N_("the search stopped after {a} trials at {b}"), ""),
    (re.compile(r"^the continuation stopped after (\d+) steps$"), N_("the continuation stopped after {a} steps"), ""),
    (re.compile(r"^at (\S+ kg) \(step (\S+ kg)\)$"), N_("at {a} (step {b})"), ""),
    (re.compile(r"^(\d+) stiffness values finished$"), N_("{a} stiffness values finished"), ""),
    (re.compile(r"^(\d+) stiffness values, (\d+) with a converged maximum payload; rigid arm: (.*)$"),
     N_("{a} stiffness values, {b} with a converged maximum payload; rigid arm: {c}"), "c"),
)


def message_detail(detail: str, translate_message: Any) -> str | None:
    """``detail`` in the session's language by :data:`MESSAGE_PATTERNS` (plain text), or None;
    ``translate_message`` translates a nested message."""
    for pattern, template, nested in MESSAGE_PATTERNS:
        m = pattern.match(detail)
        if m:
            names = dict(zip("abcd", m.groups()))
            values = {k: (translate_message(v) if k in nested else ltr(v)) for k, v in names.items()}
            return _(template).format(**values)
    return None


def derivation_title(title: str) -> str:
    """A derivation row's title in the session's language (the part before its formula)."""
    if title.endswith(", expanded"):
        return _("{title}, expanded").format(title=derivation_title(title[:-len(", expanded")]))
    for pattern, template in _NUMBERED:
        m = pattern.match(title)
        if m:
            names = dict(zip("ab", (ltr(g) for g in m.groups())))
            return _(template).format(**names)
    return _(title)
