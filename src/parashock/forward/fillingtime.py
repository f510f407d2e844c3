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

__all__ = ["FillingTimeChunk", "SEARCH_TOLERANCE", "ROOT_RESIDUAL"]

ROOT_RESIDUAL = 1e-6
"""Largest residual at which a small step or a narrow bracket ends the iteration.

At a root the residual (relative, of slope ~1 to 10 per relative t_f) is ~1e-9 when
the step or the bracket is below 1e-10; a bracket closing on the jump between a
pass that fills and one whose load stops (a load the fixed steps cannot follow)
has residuals of order one at its ends, and is no root. [-]"""

SEARCH_TOLERANCE = 1e-8
"""Relative tolerance of the filling-time search at coarse steps (below the coarse
steps' own error, so that the fine iteration starts within it of its root). [-]"""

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
        (superlinear convergence: the step bounds the error of the point it starts
        from) and the residual below :data:`ROOT_RESIDUAL`, and takes the point just
        evaluated, so that the run at t_f is a pass already made (the compiled kernel
        keeps its node states and does not integrate it again). With
        ``search_steps`` below ``steps`` it runs in two phases: a search at
        ``search_steps`` RK4 steps per table interval, to :data:`SEARCH_TOLERANCE`,
        whose root lies within the coarse steps' discretisation error of the fine one
        (2e-7 relative in ``prescribed_area``, 5e-6 in ``continuity`` over the paper's
        range at one step an interval), then the fine iteration from the search's root,
        its first step the search's last secant slope (a Newton step that leaves an
        error near the product of the two): two fine passes instead of six to eight. A
        case whose search fails starts the fine iteration afresh, as the one-phase
        iteration does.

        Returns ``(t_f, failures, evaluations, search evaluations)``.
        """
        n = self.cases.n
        searching = 0 < self.search_steps < self.steps
        searched = np.full(n, np.nan)
        slope = np.full(n, np.nan)
        search_evaluations = np.zeros(n, dtype=int)
        if searching:
            fine = self.steps
            self.steps = self.search_steps
            try:
                x0 = self._start_points(guess)
                r0, hopeless, _ = self.residual(x0, np.arange(n))
                found, failed, search_evaluations, slope = self._secant(
                    x0, r0, hopeless, max(tol, SEARCH_TOLERANCE), max_iterations
                )
            finally:
                self.steps = fine
            searched = np.where(np.isfinite(found), found, np.nan)
            searched[list(failed)] = np.nan
        ok = np.isfinite(searched) & np.isfinite(slope) & (slope != 0)
        x0 = np.where(ok, searched, self._start_points(guess) if not ok.all() else 1.0)
        r0, hopeless, _ = self.residual(x0, np.arange(n))
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x0 - r0 / slope
        newton_ok = ok & np.isfinite(newton) & (newton > 0.5 * x0) & (newton < 2 * x0)
        newton_ok &= r0 < _STALL
        tf, failures, evaluations, _ = self._secant(
            x0, r0, hopeless, tol, max_iterations, np.where(newton_ok, newton, np.nan)
        )
        return tf, failures, evaluations, search_evaluations

    def _start_points(self, guess):
        """Each case's first t_f: its guess where it has one, else the first guess."""
        x0 = self.first_guess(np.arange(self.cases.n))
        if guess is not None:
            x0 = np.where(np.isfinite(guess) & (guess > 0), guess, x0)
        return x0

    def _secant(self, x0, r0, hopeless, tol, max_iterations, x1=None):
        """The safeguarded secant iteration from (x0, r0) at every case.

        ``x1`` gives the second points (NaN: the one-step model of the condition).
        Returns ``(t_f, failures, evaluations, slope)``, ``slope`` the secant
        slope of each converged case's last two points.
        """
        n = self.cases.n
        failures = {
            int(k): "the load stops before the canopy fills"
            for k in np.flatnonzero(hopeless)
        }
        # second point: a one-step model of the condition
        if self.continuity:
            growth = np.log(self.dp_max / self.fill_start)
            model = x0 / (1.0 + np.log1p(np.maximum(r0, -0.9)) / growth)
        else:
            # the fixed point t_f = dV / int S_in phi v dT, exact if v did not depend on t_f
            model = x0 / (1.0 + np.maximum(r0, -0.5))
        model = np.where(r0 >= _STALL, x0 / 2, model)
        x1 = model if x1 is None else np.where(np.isfinite(x1), x1, model)
        lo = np.where(r0 < 0, x0, 0.0)
        hi = np.where(r0 > 0, x0, np.inf)
        xa, ra, xb = x0, r0, x1
        done = np.zeros(n, dtype=bool)
        done[list(failures)] = True
        tf = np.full(n, np.nan)
        slope = np.full(n, np.nan)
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
                pair_slope = (rb - ra) / (xb - xa)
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
            # (the last two only at a residual near zero: a bracket closing on the
            # jump to a stalled pass is no root)
            exact = live & (np.abs(rb) <= 1e-14)
            near = live & ~exact & (np.abs(rb) <= ROOT_RESIDUAL)
            small = near & (np.abs(xn - xb) <= tol * xb)
            narrow = near & ~small & bracketed & (hi - lo <= tol * xb)
            # t_f is then xb, the point just evaluated (within tol of the root)
            converged = exact | small | narrow
            tf = np.where(converged, xb, tf)
            slope = np.where(converged, pair_slope, slope)
            done |= converged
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
        return tf, failures, evaluations, slope
