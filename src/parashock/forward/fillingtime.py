"""The batch solver's filling-time iteration, per case of a chunk.

Owns :class:`FillingTimeChunk`: the continuity condition of a chunk's cases at trial
filling times (``prescribed_area``, t_f * integral S_in phi v dT = V(1) - V(0);
``continuity``, Dp(T = 1) = Dp_max), its first guesses, and the safeguarded secant
iteration that solves it case by case.
"""

from __future__ import annotations

import numpy as np

from parashock.forward.integrator import ChunkIntegrator
from parashock.physics.dynamics import (
    INFLATION,
    INITIAL,
    initial_phase_end,
    knacke_filling_time,
)

__all__ = ["FillingTimeChunk"]

_STALL = 1e3  # residual sentinel of a pass whose load stopped (t_f far too large)


class FillingTimeChunk(ChunkIntegrator):
    """A chunk of cases whose filling times are found by iteration."""

    def residual(self, tf, index):
        """Continuity condition of the cases ``index`` at filling times ``tf``."""
        cases = self.cases.take(index)
        pair = self.pair[index]
        t0 = initial_phase_end(cases, tf)
        y = np.array(
            [cases.snatch_velocity, cases.trajectory_angle, self.fill_start[index]]
        )
        stalled = np.full(cases.n, np.inf)
        for kind, lo, hi in ((INITIAL, 0.0, t0), (INFLATION, t0, 1.0)):
            if np.all(np.asarray(hi) <= np.asarray(lo)):
                continue
            nodes = self.nodes(lo, hi)
            y, s = self.integrate(kind, nodes, y, tf, cases, pair, False, index)
            stalled = np.minimum(stalled, s)
        if self.continuity:
            r = y[2] / cases.geometry.max_projected_diameter - 1.0
            full = r >= 0
        else:
            r = tf * y[2] / self.volume_gain[index] - 1.0
            full = np.ones(cases.n, dtype=bool)
        stall = np.isfinite(stalled)
        hopeless = stall & ~full  # the load stops before the canopy fills
        r = np.where(stall, _STALL, r)
        return r, hopeless, stalled

    def first_guess(self, index):
        """t_f estimates: prescribed, dV / (v_s int S_in phi dT); continuity, 8 D0/v_s."""
        cases = self.cases.take(index)
        if self.continuity:
            return knacke_filling_time(cases.nominal_diameter, cases.snatch_velocity)
        nodes = self.nodes(0.0, 1.0)
        values = self.stage_values(INFLATION, nodes, cases, self.pair[index])
        integrand = values["inlet"] * values["phi"]
        integral = np.trapezoid(integrand, nodes, axis=0)
        return self.volume_gain[index] / (cases.snatch_velocity * integral)

    def solve_filling_time(self, tol, max_iterations, guess=None):
        """t_f of every case: safeguarded secant iteration on the continuity condition.

        The iteration stops when the next secant step is below ``tol`` relative
        (superlinear convergence: the step bounds the error of the point it leads
        to) and takes that point.
        """
        n = self.cases.n
        all_idx = np.arange(n)
        x0 = self.first_guess(all_idx)
        if guess is not None:
            x0 = np.where(np.isfinite(guess) & (guess > 0), guess, x0)
        r0, hopeless, _ = self.residual(x0, all_idx)
        failures = {
            int(k): "the load stops before the canopy fills"
            for k in np.flatnonzero(hopeless)
        }
        # second point: a one-step model of the condition
        if self.continuity:
            growth = np.log(self.dp_max / self.fill_start)
            x1 = x0 / (1.0 + np.log1p(np.maximum(r0, -0.9)) / growth)
        else:
            # the fixed point t_f = dV / int S_in phi v dT, exact if v did not depend on t_f
            x1 = x0 / (1.0 + np.maximum(r0, -0.5))
        x1 = np.where(r0 >= _STALL, x0 / 2, x1)
        lo = np.where(r0 < 0, x0, 0.0)
        hi = np.where(r0 > 0, x0, np.inf)
        xa, ra, xb = x0, r0, x1
        done = np.zeros(n, dtype=bool)
        done[list(failures)] = True
        tf = np.full(n, np.nan)
        evaluations = np.ones(n, dtype=int)
        for _ in range(max_iterations):
            active = np.flatnonzero(~done)
            if active.size == 0:
                break
            r_act, hopeless, _ = self.residual(xb[active], active)
            evaluations[active] += 1
            for k in active[hopeless]:
                failures[int(k)] = "the load stops before the canopy fills"
                done[k] = True
            rb = np.zeros(n)
            rb[active] = r_act
            live = ~done
            lo = np.where(live & (rb < 0), np.maximum(lo, xb), lo)
            hi = np.where(live & (rb > 0), np.minimum(hi, xb), hi)
            # next point: secant inside the bracket, else bisection or expansion
            with np.errstate(divide="ignore", invalid="ignore"):
                secant = xb - rb * (xb - xa) / (rb - ra)
            inside = np.isfinite(secant) & (secant > lo) & (secant < hi) & (rb < _STALL)
            bracketed = np.isfinite(hi) & (lo > 0)
            fallback = np.where(
                bracketed,
                np.sqrt(np.where(lo > 0, lo, 1.0) * np.where(np.isfinite(hi), hi, 1.0)),
                np.where(rb > 0, xb / 2, xb * 2),
            )
            xn = np.where(inside, secant, fallback)
            # converged: a residual at round-off, a step below tol, or a bracket
            # narrower than tol (the secant may sit on a bracket end near the root)
            exact = live & (np.abs(rb) <= 1e-14)
            small = live & ~exact & (np.abs(xn - xb) <= tol * xb)
            narrow = live & ~exact & ~small & bracketed & (hi - lo <= tol * xb)
            tf = np.where(
                exact, xb, np.where(small, xn, np.where(narrow, 0.5 * (lo + hi), tf))
            )
            done |= exact | small | narrow
            xa, ra = np.where(done, xa, xb), np.where(done, ra, rb)
            xb = np.where(done, xb, xn)
        active = np.flatnonzero(~done)
        for k in active:
            failures[int(k)] = (
                f"no filling time found in {max_iterations} iterations (last t_f = "
                f"{xb[k]:.4g} s; a load this light for the canopy stops within one "
                "fixed step: use the reference solver)"
            )
        for k in failures:
            tf[k] = np.nan
        return tf, failures, evaluations
