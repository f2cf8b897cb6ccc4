"""The README's figures of case 4-1, recomputed: peak deflections, peak deflection rates and the
RMS change from least effort (a) to least vibration (b), for the three control laws.

    python benchmarks/readme_figures.py

Prints one row per law in the README's table format (the README gives peaks to 3 significant
figures and the RMS change in whole per cent), so the table can be checked digit by digit.
"""
from __future__ import annotations

try:  # the package's layout since the house was reshaped
    from flexjoint.files.presets import load_preset
    from flexjoint.solvers.solve import solve
except ImportError:  # an older checkout, for before/after comparisons
    from flexjoint.presets import load_preset
    from flexjoint.solve import solve

LAWS = (
    ("optimal law, no ramps", dict(modified_law=False)),
    ("eq. 24, one re-solve (the paper)", dict(modified_law=True, ramp_passes=1)),
    ("eq. 24, re-solved until the torque is continuous (ramp_passes=8)", dict(modified_law=True, ramp_passes=8)),
)


def main():
    a = load_preset("case41a_least_effort")
    b = load_preset("case41b_least_vibration")
    print("| law | peak |x5| (rad) | peak |x7| | peak |x6| (rad/s) | peak |x8| | RMS of x5..x8 | jumps a / b (N·m) |")
    for label, kw in LAWS:
        sa, sb = solve(a, **kw), solve(b, **kw)
        assert sa.success and sb.success, (sa.message, sb.message)
        cells = []
        for (pa, pb) in zip((*sa.peak_deflection, *sa.peak_deflection_rate),
                            (*sb.peak_deflection, *sb.peak_deflection_rate)):
            cells.append(f"{pa:.3g} → {pb:.3g}")
        rms = sb.vibration_rms / sa.vibration_rms - 1
        jumps = f"{sa.ramp_jump:.1f} / {sb.ramp_jump:.1f}"
        print(f"| {label} | " + " | ".join(cells) + f" | {rms:+.0%} | {jumps} |")


if __name__ == "__main__":
    main()
