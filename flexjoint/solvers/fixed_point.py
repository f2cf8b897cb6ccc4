"""Anderson acceleration of a fixed-point iteration ``u = F(u)`` (the re-solves of eq. 24).

The modified law of eq. 24 ramps the torque to the values ``U(t1)``, ``U(t2)`` of the optimal law;
re-solving with those ramps moves ``U(t1)``, ``U(t2)``, so the ramp end values are a fixed point
``u = F(u)`` of "re-solve and read the torque at t1, t2".  Plain iteration (``u ← F(u)``) contracts
by about 0.45 a pass on case 4-1 (b), 9 re-solves to a 0.1 N·m jump.  Anderson's mixing (type II,
the last ``memory`` differences; Walker & Ni, SIAM J. Numer. Anal. 49, 2011) extrapolates from
the passes made so far and needs fewer.  A proposal that moves more than ``max_growth`` times the
plain step is replaced by the plain step, so a poorly conditioned history can never throw the
ramps far from where the re-solves have been.
"""
from __future__ import annotations

import numpy as np

__all__ = ["Anderson"]


class Anderson:
    """``nxt = acc.step(u, g)``: the next input of the iteration, from input ``u`` and output ``g = F(u)``."""

    def __init__(self, memory: int = 3, max_growth: float = 10.0):
        self.memory = int(memory)
        self.max_growth = float(max_growth)
        self._g: list[np.ndarray] = []
        self._f: list[np.ndarray] = []

    def step(self, u, g) -> np.ndarray:
        u = np.asarray(u, float).ravel()
        g = np.asarray(g, float).ravel()
        f = g - u
        self._g.append(g)
        self._f.append(f)
        if len(self._f) > self.memory + 1:
            self._g.pop(0)
            self._f.pop(0)
        if len(self._f) < 2 or self.memory < 1:
            return g
        dF = np.stack([b - a for a, b in zip(self._f[:-1], self._f[1:])], axis=1)
        dG = np.stack([b - a for a, b in zip(self._g[:-1], self._g[1:])], axis=1)
        gamma, *_ = np.linalg.lstsq(dF, f, rcond=1e-10)
        nxt = g - dG @ gamma
        plain = np.linalg.norm(f)
        if not np.all(np.isfinite(nxt)) or np.linalg.norm(nxt - u) > self.max_growth * max(plain, 1e-300):
            return g
        return nxt
