"""The forward model, one case at a time, with a plain-float right-hand side.

The fair baseline of ``benchmarks/forward.py``: what a careful user writes without
the batch solver. Each case is integrated by ``scipy.integrate.solve_ivp`` over the
segments [0, T_0], [T_0, 1] and [1, T_end], its right-hand side in Python floats
(``math``, a bisection and Horner's rule for the piecewise cubics: no numpy call
per evaluation), and its filling time is the root of the continuity condition
found by Brent's method to the integration's own tolerance. The equations are
those of ``parashock.physics`` (Eqs. 2-6, 13-19, the paper's ellipsoidal or
hemispherical cap); the default model options only (instantaneous apparent mass,
included mass, gravity, no initial drag area), which is what the benchmark runs.

Not part of the package: ``benchmarks/forward.py`` checks it against the
reference solver (``parashock.forward.reference.solve``) at tight tolerance before
timing it.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from parashock.functions import area_interpolant, inflow_interpolant
from parashock.physics.geometry import get_cap
from parashock.units import STANDARD_GRAVITY

__all__ = ["PlainCase"]


class _Cubic:
    """A piecewise cubic (scipy PPoly) evaluated in floats: value and slope."""

    def __init__(self, spline):
        self.x = [float(t) for t in spline.x]
        c = np.asarray(spline.c, dtype=float).reshape(4, -1)
        self.c = [tuple(float(v) for v in c[:, i]) for i in range(c.shape[1])]
        self.last = len(self.c) - 1

    def index(self, t):
        return min(max(bisect.bisect_right(self.x, t) - 1, 0), self.last)

    def value(self, t):
        i = self.index(t)
        c0, c1, c2, c3 = self.c[i]
        dx = t - self.x[i]
        return ((c0 * dx + c1) * dx + c2) * dx + c3

    def value_and_slope(self, t):
        i = self.index(t)
        c0, c1, c2, c3 = self.c[i]
        dx = t - self.x[i]
        return ((c0 * dx + c1) * dx + c2) * dx + c3, (3 * c0 * dx + 2 * c1) * dx + c2


class PlainCase:
    """One case of the single-body model with a plain-float right-hand side.

    Parameters
    ----------
    functions : InputFunctions
        a(T) and phi(T) (the same interpolants as the package's solvers).
    conditions : Conditions
        The case.
    options : ModelOptions
        Default options apart from ``mode``, ``cap``, ``initial_phase``,
        ``initial_phase_end`` and ``end_time``.
    rtol : float
        Relative tolerance of the integration and of the filling-time root.
    method : str
        ``solve_ivp`` method.
    """

    def __init__(self, functions, conditions, options, rtol, method="DOP853"):
        if (
            options.apparent_mass != "instantaneous"
            or not options.included_mass
            or options.initial_drag_area is not None
            or not options.gravity
            or options.initial_diameter is not None
        ):
            raise ValueError("the plain-float baseline supports the default options only")
        c = conditions
        cap = get_cap(options.cap)
        self.options, self.rtol, self.method = options, rtol, method
        self.continuity = options.mode == "continuity"
        self.area = _Cubic(area_interpolant(functions.T, functions.area_ratio))
        self.inflow = _Cubic(inflow_interpolant(functions.T, functions.inflow_ratio))
        self.k_a, self.k_v = cap.arc_coefficient, cap.volume_coefficient
        ratio = c.full_open_area_ratio
        ratio = cap.full_area_ratio if ratio is None else ratio
        self.d0 = c.nominal_diameter
        self.ls = c.nominal_diameter if c.line_length is None else c.line_length
        self.sp_max = ratio * math.pi * self.d0**2 / 4
        self.dp_max = math.sqrt(4 * self.sp_max / math.pi)
        self.v_max = math.pi * self.dp_max**3 / 12
        self.rho, self.m_l = c.air_density, c.suspended_mass
        self.m_sys = c.suspended_mass + c.parachute_mass
        self.cds_load, self.cd = c.load_drag_area, c.drag_coefficient
        self.v_s, self.theta0, self.free = (
            c.snatch_velocity,
            c.trajectory_angle,
            (c.trajectory == "free"),
        )
        self.g = STANDARD_GRAVITY
        a0 = self.area.value(0.0)
        if self.continuity:
            self.fill0, self.fill_scale = self.dp_max * math.sqrt(a0), self.dp_max
        else:
            self.fill0, self.fill_scale = 0.0, self.sp_max * self.v_s
            dp0 = self.dp_max * math.sqrt(a0)
            self.gain = self.volume(self.dp_max) - self.volume(dp0)

    # ---------------------------------------------------------------- geometry

    def _shape(self, dp):
        s = self.ls + self.d0 / 2 - self.k_a * dp
        d = self.ls * dp / s
        h_o = math.sqrt(max(s * s - dp * dp / 4, 0.0))
        h_i = math.sqrt(max(self.ls * self.ls - d * d / 4, 0.0))
        return s, d, h_o, h_i

    def volume(self, dp):
        """V, Eqs. 8 and 20. [m^3]"""
        _, d, h_o, h_i = self._shape(dp)
        return math.pi / 12 * (self.k_v * dp**3 + dp * dp * h_o - d * d * h_i)

    def inlet_and_volume_rate(self, dp):
        """(S_in [m^2], dV/dDp [m^2]), Eqs. 10, 20, 21."""
        s, d, h_o, h_i = self._shape(dp)
        dd = self.ls * (self.ls + self.d0 / 2) / (s * s)
        dh_o = (-self.k_a * s - dp / 4) / h_o
        dh_i = (-d / 4) * dd / h_i
        dv = (
            math.pi
            / 12
            * (
                3 * self.k_v * dp * dp
                + 2 * dp * h_o
                + dp * dp * dh_o
                - 2 * d * dd * h_i
                - d * d * dh_i
            )
        )
        return math.pi * d * d / 4, dv

    # ----------------------------------------------------------------- physics

    def terms(self, kind, T, y, tf):
        """(dv/dT, dtheta/dT, dfill/dT, F [N]) at T in segment ``kind``."""
        v, theta, fill = y
        if kind == "open":
            a, rate, dfill, inflating = 1.0, 0.0, 0.0, True
        elif self.continuity:
            dp = min(fill, self.dp_max)
            inlet, dvol = self.inlet_and_volume_rate(dp)
            ddp = inlet * self.inflow.value(T) * v / dvol * tf  # held beyond Dp_max
            a = (dp / self.dp_max) ** 2
            rate = 2 * dp / self.dp_max**2 * ddp
            dfill, inflating = ddp, kind == "inflation"
        else:
            a, rate = self.area.value_and_slope(T)
            dp = self.dp_max * math.sqrt(a)
            s = self.ls + self.d0 / 2 - self.k_a * dp
            d = self.ls * dp / s
            dfill = math.pi * d * d / 4 * self.inflow.value(T) * v
            inflating = kind == "inflation"
        q = 0.5 * self.rho * v * v
        drag = q * (self.cds_load + self.cd * a * self.sp_max)
        cos_t = math.cos(theta)
        if inflating:
            scale = self.rho * self.v_max
            root = math.sqrt(a)
            m_i, m_a = scale * a * root, 0.375 * scale * a * a * root
            dm = 0.0 if kind == "open" else (1.5 + 0.9375 * a) * scale * root * rate
        else:
            m_i = m_a = dm = 0.0
        m_total = self.m_sys + m_i + m_a
        dv_dt = (self.m_sys * self.g * cos_t - drag - v * dm / tf) / m_total
        dtheta_dt = 0.0
        if self.free:
            dtheta_dt = -self.m_sys * self.g * math.sin(theta) / (m_total * v)
        force = self.m_l * (self.g * cos_t - dv_dt) - q * self.cds_load
        return tf * dv_dt, tf * dtheta_dt, dfill, force

    def _integrate(self, kind, span, y0, tf, dense=False, events=None):
        """Integrate a segment, piece by piece between the area table's knots.

        a(T) is a C1 piecewise cubic: its rate has kinks at the knots, across which
        an adaptive high-order step loses its order (to ~1e-8 on t_f at rtol
        1e-10). The pieces keep the right-hand side smooth, as in the reference
        solver. Returns ``(end state, pieces, events)``, pieces ``(lo, solution)``.
        """

        def fun(T, y):
            return self.terms(kind, T, y, tf)[:3]

        def stalled(T, y):
            return y[0] - 1e-6 * self.v_s

        stalled.terminal = True
        all_events = [stalled] if events is None else [stalled, events]
        scale = self.rtol * 1e-2
        atol = [scale * self.v_s, scale, scale * self.fill_scale]
        lo, hi = span
        bounds = [lo, hi]
        if kind != "open" and not self.continuity:
            bounds = [lo, *(x for x in self.area.x if lo + 1e-12 < x < hi - 1e-12), hi]
        y, pieces = y0, []
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            sol = solve_ivp(
                fun,
                (a, b),
                y,
                method=self.method,
                rtol=self.rtol,
                atol=atol,
                dense_output=dense,
                events=all_events,
            )
            if sol.status == -1 or sol.t_events[0].size:
                raise RuntimeError("the load stopped or the integration failed")
            pieces.append((a, sol))
            if events is not None and sol.t_events[1].size:
                return sol.y[:, -1], pieces, float(sol.t_events[1][0])
            y = sol.y[:, -1]
        return y, pieces, None

    def initial_phase_end(self, tf):
        o = self.options
        if o.initial_phase == "fixed":
            return o.initial_phase_end
        return min(self.d0 / (2 * self.v_s * tf), 0.95)

    def residual(self, tf):
        """The continuity condition at t_f (zero at the filling time)."""
        t0 = self.initial_phase_end(tf)
        y = [self.v_s, self.theta0, self.fill0]
        if not self.continuity:
            for kind, span in (("initial", (0.0, t0)), ("inflation", (t0, 1.0))):
                y = self._integrate(kind, span, y, tf)[0]
            return tf * y[2] / self.gain - 1.0

        def full(T, y):
            return y[2] - self.dp_max

        full.terminal = True
        for kind, span in (("initial", (0.0, t0)), ("inflation", (t0, 6.0))):
            y, _, at = self._integrate(kind, span, y, tf, events=full)
            if at is not None:
                return at - 1.0
        return 5.0

    def filling_time(self):
        """t_f by Brent's method on a bracket grown from Knacke's 8 D0 / v_s. [s]"""
        sign = -1.0 if self.continuity else 1.0
        guess = 8 * self.d0 / self.v_s
        lo = hi = guess
        shrink = sign * self.residual(lo) > 0
        for _ in range(60):
            if shrink:
                hi, lo = lo, lo / 1.5
                if sign * self.residual(lo) <= 0:
                    break
            else:
                lo, hi = hi, hi * 1.5
                if sign * self.residual(hi) >= 0:
                    break
        return brentq(self.residual, lo, hi, xtol=self.rtol * 1e-2 * guess, rtol=self.rtol)

    def solve(self):
        """(F_max [N], peak time [s], t_f [s]) of the case."""
        tf = self.filling_time()
        t0 = self.initial_phase_end(tf)
        y = [self.v_s, self.theta0, self.fill0]
        best = (-math.inf, 0.0, None, None)
        for kind, lo, hi in (
            ("initial", 0.0, t0),
            ("inflation", t0, 1.0),
            ("open", 1.0, self.options.end_time),
        ):
            if kind == "open" and self.continuity:
                y = [y[0], y[1], self.dp_max]
            y, pieces, _ = self._integrate(kind, (lo, hi), y, tf, dense=True)
            starts = [p[0] for p in pieces]

            def force(T, pieces=pieces, starts=starts, kind=kind):
                sol = pieces[max(bisect.bisect_right(starts, T) - 1, 0)][1]
                return self.terms(kind, T, sol.sol(T), tf)[3]

            grid = np.linspace(lo, hi, 401)
            values = [force(T) for T in grid]
            k = int(np.argmax(values))
            if values[k] > best[0]:
                around = (grid[max(k - 1, 0)], grid[min(k + 1, 400)])
                best = (values[k], grid[k], around, force)
        f_max, t_peak, bounds, force = best
        if bounds[1] > bounds[0]:
            opt = minimize_scalar(
                lambda T: -force(T),
                bounds=bounds,
                method="bounded",
                options={"xatol": 1e-12},
            )
            if -opt.fun > f_max:
                f_max, t_peak = -opt.fun, float(opt.x)
        return f_max, t_peak * tf, tf
