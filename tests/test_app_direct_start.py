"""AppTest: the single-solve page says when a solution came from the direct method's answer
(flexjoint.solvers.direct.solve_with_direct_start, issue 27, part 3)."""
from __future__ import annotations

import dataclasses

from streamlit.testing.v1 import AppTest

from flexjoint.solvers import solve as solve_module


def test_the_page_says_when_a_solution_came_from_the_direct_start(preset):
    def page(solution):
        from flexjoint.app import job_widgets
        from flexjoint.status import Status

        job_widgets.show_status("least effort", job_widgets.Solved(solution, Status.CONVERGED, ""))

    sol = solve_module.solve(preset("one_link_flexible"))
    for started, said in (("direct", True), ("cold", False)):
        at = AppTest.from_function(page, args=(dataclasses.replace(sol, started_from=started),))
        at.run()
        assert not at.exception, [e.value for e in at.exception]
        text = " ".join(s.value for s in at.success)
        assert ("from the direct solution" in text) is said
