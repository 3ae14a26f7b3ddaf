"""Time marching of the adhesive viscoelastic contact (section 4) -> one run as a Dataset.

Per step the problem is elastic (viscoelastic.py): with the gap H = h/h0 at the nodes
x >= 0 (x -> -x symmetry), eq. (h) and eq. (vt) read

    H = H_f - S c_eff D sigma(H),   H_f = 1 - delta - S D history,   S = Sigma0 a/h0,

with D the layer compliance (greens.py).  Because W D = K is symmetric positive
definite, these are the stationarity conditions of the step energy

    Pi(H) = (H - H_f).(W K^-1 W)(H - H_f) / (2 S c_eff) + E_int(H),

with the interaction energy E_int a blend of the nodal rule sum_i w_i phi(H_i) and of
the Gauss quadrature of phi of the interpolated gap (StepProblem; the blend cancels the
leading mesh error, docs/convergence.md), and a stable equilibrium is a local minimum of
Pi.  Each step is solved by Newton on Pi (Cholesky of the Hessian, reused while it
contracts well: a chord iteration, whose block of the nodes at the crack tip is
refactored at every step; energy line search, no step that more than halves a gap)
from a quadratic extrapolation of the last states; an indefinite Hessian or a jump
larger than the step control allows rejects the step and shortens it.  At the shortest
step (delta moves by less than ``SNAP_DDELTA`` h0) the jump is a genuine snap: it is
followed by a line search along the path direction and a damped (Levenberg-Marquardt)
descent of Pi to the next local minimum at frozen time, i.e. with the instantaneous
compliance, which is what the material does in a snap.  A state with H <= 0 has
Pi = +inf and is never accepted.  A smooth maximum of sigma_mean is refined (the run
steps back and lands on the vertex of the parabola through the samples around it), so
that the largest sample, sigma_po, is the peak; ``error_estimate`` is the calibrated
error bar of sigma_po stored with the run.
"""
from __future__ import annotations

import math
import time as _time

import numpy as np
import scipy.linalg as sla

from .groups import stiffness_group
from .protocol import DWELL, INSTANT, LOADING, RELAXED, UNLOADING, get_protocol
from .runspec import RunSpec
from .validation import check_real

#: shortest step, as a change of delta (in h0): below it a jump is a snap.  Up to the
#: peak of sigma_mean the folds are located this finely (the peak of a fold is a square
#: root in delta); once sigma_mean has fallen below POST_PEAK of its maximum they only
#: shape the tail of the curve (w_sep) and SNAP_DDELTA_POST suffices (SNAP_DDELTA_ELASTIC
#: for an elastic layer, whose tail is a staircase of snaps from node to node).
SNAP_DDELTA = 1e-7
SNAP_DDELTA_POST = 1e-3
SNAP_DDELTA_ELASTIC = 5e-2
POST_PEAK = 0.99
#: factor on max_dac_a0 once past the peak
POST_PEAK_DAC = 4.0
#: factor on max_dH once past the peak (the tail only enters w_sep)
POST_PEAK_DH = 2.0
#: the cap max_ddelta on a step may grow up to CAP_RELAX times where the predictor is
#: accurate (step_tol, see Run.march)
CAP_RELAX = 10.0
_MAX_NEWTON = 15
#: peak refinement: a smooth maximum of sigma_mean is sampled to this relative accuracy
PEAK_RTOL = 1e-5
MAX_PEAK_REFINE = 12
#: the cost levers of solver version 4, switchable for benchmarks/levers.py (all on by
#: default): chord = Newton with a reused Cholesky factor, quad_predictor = quadratic
#: extrapolation of the last three states as the start of a step (the step_tol control
#: measures this predictor's error, so switching it changes the steps: sigma_po moves by
#: the time-step error), snap_kick = a line search along the path direction before the
#: damped descent of a snap, window = the chord factor's window at the crack tip
#: (refactored alone at the start of each solve, see _Factor).  chord, window and
#: snap_kick change sigma_po by the solver tolerance only.
LEVERS = {"chord": True, "quad_predictor": True, "snap_kick": True, "window": True}
_potrf_raw = sla.get_lapack_funcs("potrf", dtype=np.float64)
_trsv = sla.get_blas_funcs("trsv", dtype=np.float64)


def _potrf(hess):
    """Cholesky factor (upper, LAPACK potrf) of the symmetric ``hess``, which it overwrites:
    (cf, info).  The factor is computed in the storage of hess.T (Fortran order, no copy);
    its lower triangle is left as it was (only the upper one is read by :func:`_potrs`)."""
    return _potrf_raw(hess.T, overwrite_a=1, clean=0)


def _potrs(cf, b):
    """Solve with the Cholesky factor ``cf`` of :func:`_potrf`: two triangular solves (BLAS
    trsv; 4-5x faster than LAPACK potrs with one right-hand side through scipy)."""
    return _trsv(cf, _trsv(cf, b, trans=1), trans=0, overwrite_x=1)


_MAX_DAMPED = 5000
#: the damping of the descent of a snap drops to zero (Newton) below DAMP_ZERO; a step
#: below tol ends the descent at a damping up to DAMP_CONVERGED
DAMP_ZERO = 1e-6
DAMP_CONVERGED = 1e-3
#: chord iteration: reuse the factor while successive steps shrink by at least CHORD_RHO
CHORD_RHO = 0.3
#: ... and while the compliance of the step is within CHORD_G of the factor's
CHORD_G = 0.3
#: a chord step below CHORD_FULL_STEP (the first of a solve, or one contracting by
#: CHORD_RHO) is taken in full, without the energy line search
CHORD_FULL_STEP = 1e-2
_MAX_CHORD = 30
#: the window of the chord factor (LEVERS["window"]): the nodes from WINDOW_AHEAD before
#: the crack tip (into the contact zone) to WINDOW_BEHIND after it are ordered last in the
#: factor, so that their block (the Schur complement) can be refactored alone with the
#: adhesive Hessian of the current state; the factor is rebuilt in full once the tip comes
#: within WINDOW_MARGIN nodes of the window's ends
WINDOW_AHEAD = 12
WINDOW_BEHIND = 10
WINDOW_MARGIN = 3


class _Factor:
    """A Cholesky factor ``cf`` of the Hessian J0 = inv Kst + T0 at some state (inv =
    1/(S c)), with the tridiagonal adhesive part T0 (diagonal ``dg``, off-diagonal ``od``).

    :meth:`step` is the chord step -J0^-1 (inv' Kst x + f) / g of a compliance with inv' =
    g inv, without the product with the dense Kst: since inv Kst = J0 - T0,
    J0^-1 (inv' Kst x + f) / g = x + J0^-1 (f / g - T0 x).

    With a window (nodes lo..hi-1, ``perm`` orders them last): cf is the factor of the
    permuted J0, whose trailing block is the factor of the window's Schur complement
    ``S``; :meth:`refresh` replaces T0 on the window (its diagonal and inner off-diagonal)
    by the adhesive Hessian of another state and refactors that block alone."""

    def __init__(self, cf, inv, dg, od, window=None):
        self.cf, self.inv, self.dg, self.od = cf, inv, dg, od
        self.perm = None
        if window is not None:
            lo, hi, perm = window
            m = hi - lo
            self.lo, self.hi, self.m, self.perm = lo, hi, m, perm
            self.iperm = np.argsort(perm)
            U = np.triu(cf[-m:, -m:])
            self.S = U.T @ U                      # the Schur complement of the window
            self.dgW = dg[lo:hi].copy()
            self.odW = od[lo:hi - 1].copy() if od is not None else None

    def refresh(self, dg, od):
        """T0 on the window <- (dg, od); False (factor unchanged) if that is indefinite."""
        lo, hi, m = self.lo, self.hi, self.m
        S = self.S.copy()
        flat = S.reshape(-1)
        flat[::m + 1] += dg[lo:hi] - self.dgW
        if self.od is not None:
            d = od[lo:hi - 1] - self.odW
            flat[1::m + 1] += d
            flat[m::m + 1] += d
        c, info = _potrf(S)
        if info != 0:
            return False
        self.cf[-m:, -m:] = c
        self.dg[lo:hi] = dg[lo:hi]
        if self.od is not None:
            self.od[lo:hi - 1] = od[lo:hi - 1]
        return True

    def step(self, x, f, g):
        r = self.dg * x                          # T0 x - f / g
        r -= f if g == 1.0 else f * (1.0 / g)
        od = self.od
        if od is not None:
            r[:-1] += od * x[1:]
            r[1:] += od * x[:-1]
        if self.perm is None:
            y = _potrs(self.cf, r)
        else:
            y = _potrs(self.cf, r[self.perm])[self.iperm]
        return np.subtract(y, x, out=y)


#: Gauss points per element of the Gauss part of the interaction quadrature
GAUSS_POINTS = 3


class StepProblem:
    """Energy, gradient and Newton solve of one step (see the module docstring).

    The interaction energy is  nw sum_i w_i phi(H_i) + (1 - nw) int phi(H_h(x)) dx  with
    H_h the piecewise-linear interpolant of the nodal gaps and the integral by Gauss
    quadrature (GAUSS_POINTS per element): nw = ``nodal_weight`` (Numerics).  Its gradient
    are the nodal forces f_i (the traction coefficients of the hats are f_i / w_i, so that
    sigma_mean = sum f_i / 2), its Hessian is tridiagonal.
    """

    def __init__(self, comp, S, law, tol, nodal_weight=1.0):
        self.Kst, self.D, self.w = comp.stiffness, comp.D, comp.w
        self.S, self.law, self.tol = S, law, tol
        self.n = comp.n
        self._diag = np.diag_indices(self.n)
        self._dflat = slice(None, None, self.n + 1)     # the diagonal of an n x n array, flat
        self.nw = float(nodal_weight)
        self._zero_off = np.zeros(max(self.n - 1, 0))
        self._fac = None                          # reused Cholesky factor (chord iteration)
        self.n_refresh = 0                        # window refactorisations (see _Factor)
        self.n_fact = 0
        self.gauss = self.nw != 1.0
        self._ts = getattr(law, "traction_and_slope", None)
        if self.gauss:
            g, wg = np.polynomial.legendre.leggauss(GAUSS_POINTS)
            xi = 0.5 * (g + 1.0)
            wq = 0.5 * wg * (1.0 - self.nw)          # the Gauss part's share
            h = np.diff(comp.x)
            self._L = h                              # lengths of the elements
            # the weight of each Gauss point: its share times the density of the mean
            # traction there (2 for the folded strip, 4 r for the circular punch)
            xq = comp.x[:-1, None] + h[:, None] * xi[None, :]
            W = wq[None, :] * comp.density(xq)
            self._xi = xi
            self._c = W
            self._c0, self._c1 = W * (1.0 - xi), W * xi
            self._c00, self._c01, self._c11 = W * (1 - xi) ** 2, W * xi * (1 - xi), W * xi ** 2
            # the same with the element lengths folded in (what force() uses)
            Lh = h[:, None]
            self._Lc0, self._Lc1 = Lh * self._c0, Lh * self._c1
            self._Lc00, self._Lc01, self._Lc11 = Lh * self._c00, Lh * self._c01, Lh * self._c11
            self._wn = self.nw * self.w
            # the first super- and sub-diagonal of an n x n array, flat
            self._off = slice(1, None, self.n + 1)
            self._offT = slice(self.n, None, self.n + 1)

    def _points(self, H):
        """The gaps at the nodes, then at the Gauss points of each element (row by row)."""
        n = self.n
        out = np.empty(n + (n - 1) * self._xi.size)
        out[:n] = H
        g = out[n:].reshape(n - 1, -1)
        np.multiply(np.subtract(H[1:], H[:-1])[:, None], self._xi, out=g)
        np.add(g, H[:-1, None], out=g)
        return out

    def _law(self, X, slope):
        if not slope:
            return self.law.traction(X), None
        if self._ts is not None:
            return self._ts(X)
        return self.law.traction(X), self.law.slope(X)

    def force(self, H, hessian=False):
        """Nodal forces f_i = d(interaction energy)/dH_i (x >= 0 folded); with hessian=True
        also the Hessian (diagonal, off-diagonal)."""
        if not self.gauss:
            s, d = self._law(H, hessian)
            f = self.w * s
            return (f, self.w * d, self._zero_off) if hessian else f
        n = self.n
        s, d = self._law(self._points(H), hessian)
        sg = s[n:].reshape(n - 1, -1)
        f = self._wn * s[:n]
        f[:-1] += np.einsum('ij,ij->i', sg, self._Lc0)
        f[1:] += np.einsum('ij,ij->i', sg, self._Lc1)
        if not hessian:
            return f
        dgp = d[n:].reshape(n - 1, -1)
        dg = self._wn * d[:n]
        dg[:-1] += np.einsum('ij,ij->i', dgp, self._Lc00)
        dg[1:] += np.einsum('ij,ij->i', dgp, self._Lc11)
        return f, dg, np.einsum('ij,ij->i', dgp, self._Lc01)

    def traction(self, H):
        """Traction coefficients of the hats, f / w (sigma_mean = w . sigma / 2)."""
        if not self.gauss:
            return self.law.traction(H)
        return self.force(H) / self.w

    def adhesive_hessian(self, H):
        """The Hessian of the interaction energy: diagonal and first off-diagonal."""
        _, dg, od = self.force(H, hessian=True)
        return dg, od

    def hessian(self, inv, dg, od):
        hess = np.multiply(self.Kst, inv)
        hess.reshape(-1)[self._dflat] += dg
        if self.gauss:
            flat = hess.reshape(-1)
            flat[self._off] += od
            flat[self._offT] += od
        return hess

    def add_hessian(self, hess, H):
        """Add the Hessian of the interaction energy to ``hess``."""
        dg, od = self.adhesive_hessian(H)
        hess.reshape(-1)[self._dflat] += dg
        if self.gauss:
            flat = hess.reshape(-1)
            flat[self._off] += od
            flat[self._offT] += od

    def _tip(self, H):
        """The index of the crack tip (the last node with H <= H_peak), or None."""
        closed = np.flatnonzero(H <= self.law.H_peak)
        return int(closed[-1]) if closed.size else None

    def _window(self, H):
        """(lo, hi, perm) of the window around the crack tip, or None (LEVERS["window"]
        off, no closed node, or a window of more than half the nodes)."""
        if not LEVERS["window"]:
            return None
        tip = self._tip(H)
        if tip is None:
            return None
        n = self.n
        lo, hi = max(0, tip - WINDOW_AHEAD), min(n, tip + WINDOW_BEHIND + 1)
        if 2 * (hi - lo) > n:
            return None
        perm = np.concatenate((np.arange(lo), np.arange(hi, n), np.arange(lo, hi)))
        return lo, hi, perm

    def _factorise(self, inv, H):
        """(Cholesky factor of the Hessian at H (a _Factor), or None if it is indefinite;
        the nodal forces at H)."""
        f, dg, od = self.force(H, hessian=True)
        hess = self.hessian(inv, dg, od)
        window = self._window(H)
        if window is not None:
            hess = hess[np.ix_(window[2], window[2])]
        cf, info = _potrf(hess)
        if info != 0:
            return None, f
        self.n_fact += 1
        return _Factor(cf, inv, dg, od if self.gauss else None, window), f

    def _refresh(self, fac, H, g):
        """Refactor the window of ``fac`` at H for the step scale g (the chord step solves
        with g J0: the window gets T / g, so that g J0 is the Hessian there): (ok, forces
        at H); not ok if the tip has left the window or the window's block is indefinite
        (then refactor in full)."""
        f, dg, od = self.force(H, hessian=True)
        tip = self._tip(H)
        if tip is None or not (fac.lo + WINDOW_MARGIN <= tip < fac.hi - WINDOW_MARGIN):
            return False, f
        self.n_refresh += 1
        if g != 1.0:
            dg, od = dg / g, od / g
        return fac.refresh(dg, od), f

    def energy_change(self, H, dH, Ke, inv):
        """Pi(H + dH) - Pi(H), accurate to the size of the change itself (so that descent
        can be tested where Pi is flat, e.g. in the ghost of a fold)."""
        Hn = H + dH
        if np.any(Hn <= 0):
            return math.inf
        quad = inv * (dH @ Ke + 0.5 * (dH @ (self.Kst @ dH)))
        if not self.gauss:
            return quad + self.w @ self.law.potential_change(H, dH)
        n = self.n
        pc = self.law.potential_change(self._points(H), self._points(dH))
        return (quad + self._wn @ pc[:n]
                + float(self._L @ np.einsum('ij,ij->i', pc[n:].reshape(n - 1, -1), self._c)))

    def solve(self, H, Hf, c, damped=False, direction=None):
        """Newton (damped=False) or Levenberg-Marquardt descent (damped=True) from H.

        Returns (H, ok, iterations); ok means converged to a local minimum (positive
        definite Hessian).  Undamped Newton gives up at the first indefinite Hessian.
        The damping lam W is a pseudo-time step 1/lam of the gradient flow of Pi: it
        shrinks geometrically after each accepted descent step.
        """
        if damped:
            return self._descend(H, Hf, c, direction)
        if LEVERS["chord"]:
            return self._chord(H, Hf, c)
        return self._newton(H, Hf, c)

    def _newton(self, H, Hf, c):
        Kst = self.Kst
        inv = 1.0 / (self.S * c)
        H = H.copy()
        if np.any(H <= 0):
            return H, False, 0
        for it in range(1, _MAX_NEWTON + 1):
            Ke = Kst @ (H - Hf)
            grad = inv * Ke + self.force(H)
            hess = inv * Kst
            self.add_hessian(hess, H)
            cf, info = _potrf(hess)
            if info != 0:
                return H, False, it
            self.n_fact += 1
            dH = -_potrs(cf, grad)
            big = float(np.max(np.abs(dH)))
            if not np.isfinite(big):
                return H, False, it
            # converged: this step is below tol, or small enough that the error left after
            # it (quadratic convergence, ~ big^2 with an O(10-100) constant) is
            if big < self.tol or (big < 1e-6 and big < 1e3 * self.tol ** 0.5
                                  and not np.any(dH < -0.5 * H)):
                return H + dH, True, it
            s = self._line_search(H, dH, grad, Ke, inv, big)
            if s is None:
                return H, False, it
            H = H + s * dH
        return H, False, _MAX_NEWTON

    def _line_search(self, H, dH, grad, Ke, inv, big):
        """Step length along dH: at most halving a gap, energy descent (Armijo) unless the
        step is tiny (quadratic regime); None if no descent is found."""
        s = 1.0
        shrink = dH < -0.5 * H
        if shrink.any():
            s = float(np.min(-0.5 * H[shrink] / dH[shrink]))
        if big * s < 1e-6:
            return s
        slope = float(grad @ dH)
        while s > 1e-12:
            if self.energy_change(H, s * dH, Ke, inv) <= 1e-4 * s * slope:
                return s
            s *= 0.5
        return None

    def _chord(self, H, Hf, c):
        """Newton with the Cholesky factor of an earlier Hessian J0 reused while it contracts
        well (a chord iteration; refactored when the step ratio exceeds CHORD_RHO, or when
        the compliance c of the step differs by 30 % from the factor's: a change of c alone
        is the scale factor g of the step).  The factor is of a positive definite Hessian,
        so every step is a descent direction of Pi and the iteration can converge only to
        a local minimum; a fresh factorisation that fails (indefinite Hessian) rejects the
        step as in Newton's method.  With a window (LEVERS["window"], see _Factor) the
        window's block is refactored with the current state at the start of the solve and
        before a full refactorisation (a refreshed factor is not a fresh one: its
        convergence is tested as the chord's)."""
        Kst = self.Kst
        inv = 1.0 / (self.S * c)
        H = H.copy()
        if np.any(H <= 0):
            return H, False, 0
        fresh = False
        fac = self._fac
        if fac is not None and abs(fac.inv / inv - 1) >= CHORD_G:
            fac = None
        last, rho = None, 0.0
        f = None                                 # the forces at H (None: not yet computed)
        refreshes = 0
        h_lo = float(H.min())
        if fac is not None and fac.perm is not None:
            ok, f = self._refresh(fac, H, inv / fac.inv)
            refreshes = 1
            if not ok:
                fac = None
        for it in range(1, _MAX_CHORD + 1):
            x = H - Hf
            if fac is None:
                fac, f = self._factorise(inv, H)
                self._fac = fac
                if fac is None:
                    return H, False, it
                fresh, last = True, None
            elif f is None:
                f = self.force(H)
            dH = fac.step(x, f, inv / fac.inv)
            big = float(np.max(np.abs(dH)))
            if not np.isfinite(big):
                return H, False, it
            if last is not None:
                rho = big / last
                if rho > CHORD_RHO and not fresh:
                    # contracting too slowly: refactor the window, else in full, here
                    if fac.perm is not None and refreshes < 3:
                        ok, f = self._refresh(fac, H, inv / fac.inv)
                        refreshes += 1
                        last = None
                        if ok:
                            continue
                    fac = None
                    continue
            # whether the step more than halves a gap (only possible if big >= min(H) / 2)
            halves = big >= 0.5 * h_lo and bool(np.any(dH < -0.5 * H))
            if fresh:
                if big < self.tol or (big < 1e-6 and big < 1e3 * self.tol ** 0.5
                                      and not halves):
                    return H + dH, True, it
            elif last is not None and big * rho / (1.0 - rho) < self.tol:
                return H + dH, True, it
            if ((last is None or rho < CHORD_RHO) and big < CHORD_FULL_STEP
                    and not halves):
                s = 1.0                          # small step, contracting: no line search
            else:
                Ke = Kst @ x
                s = self._line_search(H, dH, inv * Ke + f, Ke, inv, big)
                if s is None:
                    if fresh:
                        return H, False, it
                    fac = None
                    continue
            H = H + s * dH
            h_lo -= big * s                      # a lower bound of min(H)
            f = None
            last = big * s
            fresh = False
        return H, False, _MAX_CHORD

    def _descend(self, H, Hf, c, direction=None):
        w, Kst = self.w, self.Kst
        inv = 1.0 / (self.S * c)
        H = H.copy()
        if np.any(H <= 0):
            return H, False, 0
        lam = 0.0
        if direction is not None and LEVERS["snap_kick"]:
            # out of the ghost of the fold along the direction the path was moving in
            Ke = Kst @ (H - Hf)
            d = direction / max(float(np.max(np.abs(direction))), 1e-300)
            best, sbest, sc = 0.0, 0.0, 1e-3
            while sc < 1e3:
                if np.any(H + sc * d <= 0):
                    break
                e = self.energy_change(H, sc * d, Ke, inv)
                if e >= best:
                    break
                best, sbest = e, sc
                sc *= 2.0
            if sbest > 0:
                H = H + sbest * d
        base = None                # (Ke, grad, Hessian) at H, kept while H does not move
        for it in range(1, _MAX_DAMPED + 1):
            if base is None:
                Ke = Kst @ (H - Hf)
                f, dg, od = self.force(H, hessian=True)
                grad = inv * Ke + f
                base = self.hessian(inv, dg, od)
            hess = base.copy()
            if lam:
                hess.reshape(-1)[self._dflat] += w * lam
            cf, info = _potrf(hess)
            if info != 0:
                lam = max(4.0 * lam, 1.0)
                continue
            self.n_fact += 1
            dH = -_potrs(cf, grad)
            big = float(np.max(np.abs(dH)))
            if not np.isfinite(big):
                return H, False, it
            # converged: Newton (lam = 0) as in _newton, or a step below tol at a damping
            # too small to matter (the Hessian + lam W, lam <= DAMP_CONVERGED, is positive
            # definite and the gradient is ~ tol)
            if (big < self.tol and lam <= DAMP_CONVERGED) or (
                    lam == 0.0 and big < 1e-6 and big < 1e3 * self.tol ** 0.5
                    and not np.any(dH < -0.5 * H)):
                self._fac = None
                return H + dH, True, it
            s = 1.0
            shrink = dH < -0.5 * H
            if shrink.any():
                s = float(np.min(-0.5 * H[shrink] / dH[shrink]))
            if big * s < 1e-6 and lam == 0.0:          # quadratic regime: no line search
                H = H + s * dH
                base = None
                continue
            slope = float(grad @ dH)
            while s > 1e-12:
                if self.energy_change(H, s * dH, Ke, inv) <= 1e-4 * s * slope:
                    break
                s *= 0.5
            if s <= 1e-12:
                lam = max(4.0 * lam, 1.0)
                continue
            H = H + s * dH
            base = None
            lam = lam / (4.0 if s == 1.0 else 2.0) if lam > DAMP_ZERO else 0.0
        return H, False, _MAX_DAMPED


def crack_ligament(x, H, H_peak):
    """a_c/a: the outermost x/a (x >= 0 nodes, ascending) where H <= 3^(1/6), linearly
    interpolated; 1 when the edge is still closed, 0 when no node is."""
    closed = np.nonzero(H <= H_peak)[0]
    if closed.size == 0:
        return 0.0
    i = closed[-1]
    if i == H.size - 1:
        return 1.0
    f = (H_peak - H[i]) / (H[i + 1] - H[i])
    return float(x[i] + f * (x[i + 1] - x[i]))


class Run:
    """One simulation: mesh, compliance, material, protocol; :meth:`march` records it."""

    def __init__(self, a_a0, b_a0, rate, protocol, spec):
        self.a_a0, self.b_a0, self.rate, self.protocol = a_a0, b_a0, rate, protocol
        self.spec = spec
        self.material, self.numerics = spec.material, spec.numerics
        self.foundation, self.law = spec.foundation, spec.law
        # the geometry gives the mesh and the compliance (same interface for both)
        self.mesh = spec.geometry.mesh(a_a0, spec.numerics)
        self.comp = spec.geometry.compliance(self.mesh, b_a0 / a_a0, spec.foundation)
        self.S = float(stiffness_group(a_a0))
        self.problem = StepProblem(self.comp, self.S, self.law, spec.numerics.tol,
                                   spec.numerics.interaction_weight)
        self.x = self.comp.x
        self.fields = list(spec.fields)
        self.n_newton = 0
        self.n_rejected = 0
        self.n_snaps = 0
        self.n_peak_refine = 0
        self.pred_errors = []     # (t, predictor error) of the recorded steps
        elastic = float(np.sum(self.material.g)) == 0.0
        self._snap_post = SNAP_DDELTA_ELASTIC if elastic else SNAP_DDELTA_POST
        self._hpp = None
        self._jump_of = None      # (H, H_new, jump) of the last accepted _step (cached)
        self._lig_memo = []       # [(H, crack_ligament)] of the last states
        # the time series; "snap": whether the step into the sample was a snap
        self.records = {k: [] for k in ("t", "delta", "sigma_mean", "a_c", "stage", "snap")}
        self.snapshots = {}
        self.best = (-math.inf, None)
        self.status = "running"

    # -- state -----------------------------------------------------------------------
    def _history(self, u, sig, e, b):
        """sum_i g_i (e_i u_i + b_i sigma_n)."""
        return (self.material.g * e) @ u + float(np.sum(self.material.g * b)) * sig

    def _free_gap(self, delta, hist):
        return 1.0 - delta - self.S * (self.comp.D @ hist)

    def _record(self, t, delta, H, sig, stage, label=None, snap=False):
        r = self.records
        sm = 0.5 * float(self.comp.w @ sig)
        r["t"].append(t)
        r["delta"].append(delta)
        r["sigma_mean"].append(sm)
        r["a_c"].append(self._ligament(H))
        r["stage"].append(stage)
        r["snap"].append(bool(snap))
        if sm > self.best[0]:
            self.best = (sm, (t, H.copy()))
        if label is not None and label in self.fields:
            self.snapshots[label] = (t, H.copy())
        for f in self.fields:
            if isinstance(f, float) and f not in self.snapshots and t >= f:
                self.snapshots[f] = (t, H.copy())

    # -- marching ----------------------------------------------------------------------
    def _step(self, H, Hprev, ratio, delta_new, hist, c, allow_snap):
        """Solve one step; returns (H_new, ok, snapped)."""
        pred = H + (H - Hprev) * ratio if Hprev is not None else H.copy()
        if LEVERS["quad_predictor"] and Hprev is not None and self._hpp is not None:
            Hpp, rpp = self._hpp           # state before Hprev, (its step) / (Hprev's step)
            # Lagrange through s = -1 - rpp, -1, 0 (units of the last step), at s = ratio
            x0, x1, x = -1.0 - rpp, -1.0, ratio
            l0 = (x - x1) * x / ((x0 - x1) * x0)
            l1 = (x - x0) * x / ((x1 - x0) * x1)
            l2 = (x - x0) * (x - x1) / (x0 * x1)
            pred = l0 * Hpp + l1 * Hprev + l2 * H
        pred = np.maximum(pred, 0.5 * H)
        self._pred = pred if Hprev is not None else None
        Hf = self._free_gap(delta_new, hist)
        Hn, ok, it = self.problem.solve(pred, Hf, c)
        self.n_newton += it
        if ok and self._jump(H, Hn) <= 1.0:
            self._jump_of = (H, Hn, self._jump_val)
            return Hn, True, False
        if not allow_snap:
            return Hn, False, False
        if not ok:
            Hn, ok, it = self.problem.solve(H, Hf, c, damped=True,
                                            direction=None if Hprev is None else H - Hprev)
            self.n_newton += it
        return Hn, ok, ok

    def _jump(self, H, Hn):
        """The change over a step relative to what the step control allows: the largest
        gap change against max_dH (absolute near contact, relative beyond H = 1), and the
        crack advance against max_dac_a0 (in units of a0, so that the crack growth and
        its speed at pull-off are sampled finely)."""
        num = self.numerics
        post = self._past_peak()
        dH = float(np.max(np.abs(Hn - H) / np.maximum(1.0, H))) / (
            num.max_dH * (POST_PEAK_DH if post else 1.0))
        hp = self.law.H_peak
        dac = abs(self._ligament(Hn) - self._ligament(H))
        # past the peak the crack speed is no longer an output: a looser control
        allowed = num.max_dac_a0 * (POST_PEAK_DAC if post else 1.0)
        self._jump_val = max(dH, dac * self.a_a0 / allowed)
        return self._jump_val

    def _peak_refinement(self, saved):
        """A smooth maximum of sigma_mean at the last sample but one: None, or (j, t_v), the
        state (index into ``saved``) to go back to and the time to land on next.

        Samples i-1, i, i+1 (the last three) with s_i the largest so far, s_i > s_i+1, no
        snap into i or i+1: the vertex (t_v, s_v) of the parabola through them predicts the
        maximum between t_i-1 and t_i+1.  If it is more than PEAK_RTOL above s_i, the run
        goes back to the sample before t_v and takes a step landing on t_v (successive
        parabolic interpolation; at most MAX_PEAK_REFINE times per run).  So the sampled
        maximum is the peak to within ~PEAK_RTOL, at the cost of a few steps."""
        if saved[-1][9] or self.n_peak_refine >= MAX_PEAK_REFINE:
            return None
        r = self.records
        s, tt = r["sigma_mean"], r["t"]
        if len(s) < 3 or r["stage"][-3] != UNLOADING:
            return None
        y0, y1, y2 = s[-3], s[-2], s[-1]
        if not (y1 >= self.best[0] and y1 > y2 and y1 > y0 and y1 > 0):
            return None
        x0, x1, x2 = tt[-3], tt[-2], tt[-1]
        tv, sv = parabola_vertex(x0, x1, x2, y0, y1, y2)
        if not (x0 < tv < x2) or sv - y1 <= PEAK_RTOL * y1:
            return None
        if min(abs(tv - x1), abs(tv - x0), abs(x2 - tv)) < 1e-9 * (x2 - x0):
            return None
        self.n_peak_refine += 1
        return (0 if tv < x1 else 1), tv

    def _ligament(self, H):
        """crack_ligament of the state H, remembered for the last few states (by identity:
        the states are not modified in place)."""
        memo = self._lig_memo
        for Hm, v in memo:
            if Hm is H:
                return v
        v = crack_ligament(self.x, H, self.law.H_peak)
        memo.append((H, v))
        if len(memo) > 4:
            del memo[0]
        return v

    def _past_peak(self):
        sm = self.records["sigma_mean"]
        return bool(sm) and self.best[0] > 0 and sm[-1] < POST_PEAK * self.best[0]

    def march(self, H, sig, u, t0, t1, delta_of_t, rate_of_stage, stage, dt_mode=None,
              record=True, stop=None):
        """March from t0 to t1 (may be inf with a ``stop`` test).  ``dt_mode`` None: real
        time; 0.0 or inf: a quasi-static path at frozen (instant) or relaxed history."""
        num = self.numerics
        t = t0
        dmax0 = num.max_ddelta / max(rate_of_stage, 1e-300) if rate_of_stage > 0 else math.inf
        dt = min(dmax0 * 0.25, t1 - t0) if math.isfinite(dmax0) else min(1e-3, t1 - t0)
        dt_min = SNAP_DDELTA / rate_of_stage if rate_of_stage > 0 else 1e-9
        Hprev, dtprev = None, None
        self._hpp = None
        cap_mult = 1.0
        dt_good = dt          # the last step size before a run of rejections
        delta = delta_of_t(t)
        steps = 0
        refine = record and stage == UNLOADING
        saved = []            # the states before the last two accepted steps (peak refinement)
        snap_in = False       # whether the step into the current state was a snap
        t_land, dt_resume = None, None
        while t < t1:
            if steps >= num.max_steps:
                self.status = f"not detached: step limit ({num.max_steps}) at delta = {delta:.6g}"
                return H, sig, u, t, False
            dt = min(dt, t1 - t)
            if t_land is not None:
                dt = min(dt, t_land - t)
            # cap the change of delta; relax it once the punch has left (min H > 3)
            hmin = float(H.min())
            cap = dmax0 * (1.0 if hmin < 3.0 else hmin) * cap_mult
            dt = min(dt, cap)
            tn = t + dt if (math.isinf(t1) or t1 - t - dt > 1e-12 * max(1.0, abs(t1))) else t1
            dnew = delta_of_t(tn)
            mat_dt = tn - t if dt_mode is None else dt_mode
            c, e, b, f_new = self.material.step(mat_dt)
            hist = self._history(u, sig, e, b)
            ratio = (tn - t) / dtprev if Hprev is not None else 0.0
            if record and rate_of_stage > 0 and self._past_peak():
                dt_min = self._snap_post / rate_of_stage
            at_min = dt <= dt_min * 1.0000001
            Hn, ok, snapped = self._step(H, Hprev, ratio, dnew, hist, c, at_min)
            if not ok:
                if at_min:
                    self.status = f"failed: no equilibrium found at delta = {dnew:.6g}, t = {tn:.6g}"
                    return H, sig, u, t, False
                self.n_rejected += 1
                if dt > dt_good:
                    dt_good = dt
                dt = max(dt * 0.25, dt_min)
                continue
            self.n_snaps += bool(snapped)
            if refine:
                saved = saved[-1:] + [(t, delta, H, sig, u, Hprev, dtprev, len(self.records["t"]),
                                       self.best, snap_in, dt_good)]
            snap_in = snapped
            sig_n = self.problem.traction(Hn)
            u = e[:, None] * u + b[:, None] * sig[None, :] + f_new[:, None] * sig_n[None, :]
            jo = self._jump_of
            jump = jo[2] if jo is not None and jo[0] is H and jo[1] is Hn else self._jump(H, Hn)
            self._jump_of = None
            if snapped or Hprev is None:
                self._hpp = None
            else:
                self._hpp = (Hprev, dtprev / (tn - t))
            Hprev, dtprev = (None, None) if snapped else (H, tn - t)
            H, sig, t, delta = Hn, sig_n, tn, dnew
            steps += 1
            if record:
                self._record(t, delta, H, sig, stage, snap=snapped)
            if t_land is not None and t >= t_land * (1 - 1e-15) - 1e-300:
                t_land, dt = None, dt_resume
                dt_good = dt
                continue
            if refine and len(saved) == 2 and not snapped:
                back = self._peak_refinement(saved)
                if back is not None:
                    j, t_land = back
                    dt_resume = dt_good
                    (t, delta, H, sig, u, Hprev, dtprev, nrec, self.best, snap_in,
                     dt_good) = saved[j]
                    for v in self.records.values():
                        del v[nrec:]
                    for f in [f for f in self.snapshots
                              if isinstance(f, float) and self.snapshots[f][0] > t]:
                        del self.snapshots[f]
                    saved = saved[:j]
                    self._hpp = None
                    dt = t_land - t
                    continue
            if stop is not None and stop(H):
                return H, sig, u, t, True
            grow = 2.0 if jump < 0.25 else min(2.0, max(0.5, 0.9 / max(jump, 1e-12) ** 0.5))
            # the cap on the change of delta binds only where the predictor is poor: it
            # grows (up to CAP_RELAX times) while the predictor's error stays below a
            # quarter of step_tol, shrinks back when it exceeds step_tol
            err = None
            if self._pred is not None and not snapped:
                err = float(np.max(np.abs(H - self._pred) / np.maximum(1.0, Hprev)))
                if record:
                    self.pred_errors.append((t, err))
            if num.step_tol > 0 and err is not None:
                if err < 0.25 * num.step_tol:
                    cap_mult = min(2.0 * cap_mult, CAP_RELAX)
                elif err > num.step_tol:
                    cap_mult = max(0.5 * cap_mult, 1.0)
            else:
                cap_mult = 1.0
            # after a snap, go on with the step size that reached the fold
            dt = max(dt_good if snapped else dt * grow, dt_min)
            dt_good = dt
        return H, sig, u, t, True

    def run(self):
        p, mat = self.protocol, self.material
        n = self.comp.n
        H = np.ones(n)
        sig = np.zeros(n)
        u = np.zeros((mat.n_terms, n))
        t = 0.0
        ok = True
        if isinstance(p.rate_load, str):
            # quasi-static path 0 -> delta_load with the instantaneous (E_inf) or relaxed (E0)
            # response; not recorded: the run starts at the end of loading
            mode = 0.0 if p.rate_load == INSTANT else math.inf
            d_end = p.delta_load
            H, sig, u, _, ok = self.march(H, sig, u, 0.0, 1.0, lambda s: d_end * s,
                                          max(abs(d_end), 1e-12), LOADING, dt_mode=mode,
                                          record=False)
            if p.rate_load == RELAXED:
                u[:] = sig
        else:
            if p.delta0 != 0.0:
                d0 = p.delta0
                H, sig, u, _, ok = self.march(H, sig, u, 0.0, 1.0, lambda s: d0 * s,
                                              max(abs(d0), 1e-12), LOADING, dt_mode=0.0,
                                              record=False)
        if not ok:
            self.status = "failed: preload: " + self.status
            return
        self._record(t, p.delta_at(0.0, self.rate), H, sig, LOADING, label="start")
        delta_of_t = lambda s: p.delta_at(s, self.rate)  # noqa: E731
        if p.t_load > 0:
            H, sig, u, t, ok = self.march(H, sig, u, 0.0, p.t_load, delta_of_t,
                                          float(p.rate_load), LOADING)
        if ok and p.dwell > 0:
            H, sig, u, t, ok = self.march(H, sig, u, t, p.t_unload, delta_of_t, 0.0, DWELL)
        if not ok:
            return
        self.snapshots.setdefault("unload", (t, H.copy())) if "unload" in self.fields else None
        H_stop, below = self.numerics.H_stop, self.numerics.stop_below
        sm = self.records["sigma_mean"]

        def stop(Hs):
            return float(Hs.min()) >= H_stop or (
                below > 0 and self.best[0] > 0 and sm[-1] < below * self.best[0])
        if not self.numerics.stop_when_detached:
            stop = None
        t_end = math.inf if stop is not None else p.t_unload + (p.delta_load + H_stop) / self.rate
        H, sig, u, t, ok = self.march(H, sig, u, t, t_end, delta_of_t, self.rate, UNLOADING,
                                      stop=stop)
        if ok:
            self.status = "detached" if float(H.min()) >= H_stop else (
                f"not detached: stopped after pull-off (sigma_mean < {below:g} x peak)"
                if below > 0 else "not detached: stopped")
        if "end" in self.fields:
            self.snapshots["end"] = (t, H.copy())
        if "pulloff" in self.fields and self.best[1] is not None:
            self.snapshots["pulloff"] = self.best[1]


def _full_field(mesh, half_vals):
    """Values at all nodes from the x >= 0 unknowns (mirror image)."""
    half = mesh.half
    out = np.empty(mesh.n)
    out[half] = half_vals
    out[mesh.mirror[half]] = half_vals
    return out


def parabola_vertex(x0, x1, x2, y0, y1, y2):
    """(x, y) of the vertex of the parabola through three points (x0 < x1 < x2); (nan, nan)
    if it is not concave."""
    d0, d2 = x0 - x1, x2 - x1
    if not (d0 < 0 < d2):
        return math.nan, math.nan
    q0, q2 = (y0 - y1) / d0, (y2 - y1) / d2          # y = y1 + B d + A d^2, d = x - x1
    A = (q0 - q2) / (d0 - d2)
    if not A < 0:
        return math.nan, math.nan
    B = q0 - A * d0
    return x1 - B / (2 * A), y1 - B * B / (4 * A)


def _sampling_error(t, s, snap=None):
    """Relative error of max(sigma_mean) from its sampling.  A smooth peak: the gain of the
    vertex of the parabola through the three samples around the maximum over it.  A fold
    (the step after the maximum was a snap, ``snap[i + 1]``; without ``snap``: a drop after
    the maximum more than three times the rise before it): the relative change over the
    last step into the maximum, which bounds how far the fold lies beyond it."""
    i = int(np.argmax(s))
    if i == 0 or i == s.size - 1:
        return float("nan")
    y0, y1, y2 = s[i - 1], s[i], s[i + 1]
    fold = bool(snap[i + 1]) if snap is not None else (y1 - y2) > 3 * abs(y1 - y0) + 1e-12
    if fold:
        return float(abs(y1 - y0) / abs(y1))
    _, yv = parabola_vertex(t[i - 1], t[i], t[i + 1], y0, y1, y2)
    return float(abs(yv - y1) / abs(y1)) if math.isfinite(yv) else float(abs(y1 - y0) / abs(y1))


def tip_resolution(x, H, H_peak, H_zone=1.7):
    """Elements per process zone at the crack tip: the distance from the tip (the outermost
    x where H <= H_peak) to where the gap reaches H_zone (sigma ~ sigma0/2 for the LJ law)
    over the element at the tip; nan without a developed crack (no closed node, the edge
    node still closed, or no gap up to H_zone between the tip and the edge: uniform or
    incipient detachment)."""
    closed = np.nonzero(H <= H_peak)[0]
    if closed.size == 0 or closed[-1] >= H.size - 1:
        return math.nan
    i = closed[-1]
    j = np.nonzero(H[i + 1:] >= H_zone)[0]
    if j.size == 0:
        return math.nan
    xt = x[i] + (H_peak - H[i]) / (H[i + 1] - H[i]) * (x[i + 1] - x[i])
    j = i + 1 + j[0]
    xz = x[j - 1] + (H_zone - H[j - 1]) / (H[j] - H[j - 1]) * (x[j] - x[j - 1])
    return float((xz - xt) / (x[i + 1] - x[i]))


#: the error model of sigma_po (relative, see error_estimate); fitted on the 31 cases of
#: docs/certification.md (benchmarks/certify.py), checked on the 8 of
#: benchmarks/validation.py.  Mesh, blended quadrature (NODAL_WEIGHT): a smooth part
#: ERR_SMOOTH (1 - k)/0.9 min(1, (N_SMOOTH/N)^2) and a lattice-trapping part ERR_TRAP k
#: (N_TRAP/N)^8, N = tip_resolution at pull-off; nodal quadrature (solver version 3):
#: ERR_NODAL (1 - k)/0.9 N^-1.9 (order 1.9, docs/convergence.md) and the same trapping
#: part; uniform or incipient detachment (no developed crack): ERR_UNIFORM.  Time step:
#: ERR_TIME (1 - k)/0.9 (max_dH/0.05)^2 (1 - exp(-t_u/(T_RELAX tau))) with a developed
#: crack, t_u the time from the start of unloading to pull-off, tau the mean retardation
#: time (the history has little time to go wrong in a fast pull-off);
#: ERR_TIME_UNIFORM (1 - k)/0.9 (max_dH/0.05)^2 without; both uniform terms times
#: UNIFORM_SCALE of the geometry (the circular punch's near-uniform detachments have
#: time-step errors up to 3.7e-5, the strip's up to 6e-6: the 28 cases of
#: docs/certification_axisymmetric.md).  Never below ERR_FLOOR.
ERR_SMOOTH, N_SMOOTH = 2.5e-4, 5.6
ERR_TRAP, N_TRAP = 1.3e-4, 1.91
ERR_NODAL = 3.7e-2
ERR_UNIFORM = 5e-6
ERR_TIME, T_RELAX = 1.6e-4, 0.15
ERR_TIME_UNIFORM = 1.5e-5
UNIFORM_SCALE = {"plane": 1.0, "axisymmetric": 3.0}
ERR_FLOOR = 1e-5


def error_estimate(run):
    """Estimated relative error of sigma_po (the largest sample of sigma_mean during
    unloading) against the converged solution: mesh + time step + sampling of the peak.

    The mesh and time-step parts are the calibrated model above (ERR_*), evaluated with
    the resolution N of the process zone at pull-off (:func:`tip_resolution`), k of the
    material and max_dH; the sampling part is :func:`_sampling_error`.  NaN for numerics
    the model is not calibrated for: the uniform mesh (the paper's scheme) and nodal
    weights other than NODAL_WEIGHT and 1."""
    from .numerics import NODAL_WEIGHT
    r = run.records
    stage = np.asarray(r["stage"])
    s = np.asarray(r["sigma_mean"])[stage == UNLOADING]
    t = np.asarray(r["t"])[stage == UNLOADING]
    snap = np.asarray(r["snap"])[stage == UNLOADING]
    if s.size < 3 or run.best[1] is None:
        return math.nan
    num = run.numerics
    nw = num.interaction_weight
    if num.mesh != "graded" or nw not in (1.0, NODAL_WEIGHT):
        return math.nan
    samp = _sampling_error(t, s, snap)
    if not math.isfinite(samp):
        samp = 0.0
    k = float(run.material.k)
    visc = (1.0 - k) / 0.9
    N = tip_resolution(run.x, run.best[1][1], run.law.H_peak)
    dt_scale = (num.max_dH / 0.05) ** 2
    if math.isfinite(N):
        if nw == 1.0:
            mesh = ERR_NODAL * visc * N ** -1.9 + ERR_TRAP * k * (N_TRAP / N) ** 8
        else:
            mesh = ERR_SMOOTH * visc * min(1.0, (N_SMOOTH / N) ** 2) \
                + ERR_TRAP * k * (N_TRAP / N) ** 8
        mat = run.material
        tau = float(np.sum(np.asarray(mat.weights) * mat.tau))
        t_u = run.best[1][0] - float(t[0])
        time = ERR_TIME * visc * dt_scale * -math.expm1(-t_u / (T_RELAX * tau))
    else:
        g = UNIFORM_SCALE[run.spec.geometry.name]
        mesh = ERR_UNIFORM * g
        time = ERR_TIME_UNIFORM * g * visc * dt_scale
    return float(max(mesh + time + samp, ERR_FLOOR))


def simulate(a_a0, b_a0, rate, protocol="T2", k=None, Sigma0=0.05, foundation="frictionless",
             nu=None, M=None, mesh=None, fields=(), material=None, law=None,
             geometry="plane", numerics=None, **numerics_kw):
    """Simulate the pull-off of the flat punch: one run as an xarray.Dataset.

    Parameters (the paper's dimensionless groups)
    ----------
    a_a0 : punch semi-width a/a0, in (0, 1e4]
    b_a0 : layer thickness b/a0, in (0, 1e6]
    rate : unloading rate r_hat = (d delta/dt) tau/h0, in (0, 1e8]
    protocol : "T1" ... "T6" (Table 1) or a :class:`~adhesion_db.physics.protocol.Trapezoid`
    k : E0/E_inf in (0, 1] (k = 1: elastic layer of modulus E0); default 0.1, or the k of
        ``material`` (giving both with different values is an error)
    Sigma0 : sigma0/E0* in (0, 1]; enters only the time/length units of the output
        (V_c tau/h0 ~ 1/Sigma0), since S = Sigma0 a/h0 depends on a/a0 only
    foundation : "frictionless" (the paper) or "bonded" (then ``nu`` in [0, 0.5))
    M, mesh : leave out for the certified default (graded mesh); ``M=200`` (mesh
        "uniform") is the paper's discretisation
    fields : snapshots of p(x), h(x) to keep: "start", "unload", "pulloff", "end" or
        times t/tau (floats)
    material : a :class:`~adhesion_db.physics.viscoelastic.CreepCompliance` (Prony series),
        instead of the standard linear solid of ``k``
    law : a traction-separation law object with the methods of
        :data:`~adhesion_db.physics.interaction.LAW_PROTOCOL` (default Lennard-Jones 3-9,
        eq. LJ)
    geometry : "plane" (the paper's strip, default) or "axisymmetric" (a circular punch
        of radius a: a_a0 = a/a0, mean traction P/(pi a^2 sigma0))
    numerics : a :class:`~adhesion_db.physics.numerics.Numerics` (instead of M, mesh and
        numerics_kw)
    numerics_kw : further fields of :class:`~adhesion_db.physics.numerics.Numerics`

    Every argument is checked before any work: a value of the wrong type (True or "1"
    for a number, None for ``fields``, an unknown numerics setting) raises
    :class:`~adhesion_db.physics.validation.InputTypeError` (a TypeError and a
    ValueError), a value out of range, or one that does not apply (``nu`` with the
    frictionless foundation, ``M`` with mesh="graded"), raises ValueError; each message
    names the parameter.

    Returns the run as an ``xarray.Dataset`` in the layout of :mod:`adhesion_db.schema`:
    sigma_mean, a_c, stage along ``time`` with coordinates t and delta; the run's
    parameters as scalar coordinates; status and the other per-run scalars as 0-d
    variables; the material and numerics in attributes.
    """
    # every argument checked before any work (adhesion_db.physics.validation)
    a_a0 = check_real("a_a0", a_a0, 0.0, 1e4, lo_open=True)
    b_a0 = check_real("b_a0", b_a0, 0.0, 1e6, lo_open=True)
    rate = check_real("rate", rate, 0.0, 1e8, lo_open=True)
    prot = get_protocol(protocol)
    spec = RunSpec.build(k=k, Sigma0=Sigma0, foundation=foundation, nu=nu, geometry=geometry,
                         M=M, mesh=mesh, fields=fields, material=material, law=law,
                         numerics=numerics, **numerics_kw)
    return simulate_spec(a_a0, b_a0, rate, prot, spec)


def simulate_spec(a_a0, b_a0, rate, protocol, spec: RunSpec):
    """:func:`simulate` of a checked grid point and :class:`RunSpec`."""
    from threadpoolctl import threadpool_limits
    t_start = _time.perf_counter()
    with threadpool_limits(limits=1):
        run = Run(a_a0, b_a0, rate, protocol, spec)
        run.run()
    return _to_dataset(run, _time.perf_counter() - t_start)


def _to_dataset(run, wall):
    """The run in the layout of adhesion_db.schema."""
    from ..schema import SERIES, run_dataset
    r = run.records
    fields = None
    if run.snapshots:
        labels = list(run.snapshots)
        Hs = np.array([_full_field(run.mesh, run.snapshots[s][1]) for s in labels])
        fields = {"x": run.mesh.x, "h": Hs, "p": run.law.traction(Hs),
                  "snapshot": [s if isinstance(s, str) else f"t={s:g}" for s in labels],
                  "t_snapshot": [run.snapshots[s][0] for s in labels]}
    s = np.asarray(r["sigma_mean"])
    identity = run.spec.identity()
    info = {"n_steps": int(s.size), "n_newton": int(run.n_newton), "wall_time": float(wall),
            "error_estimate": error_estimate(run)}
    numerics = identity.pop("numerics_fingerprint"), identity.pop("solver_version")
    info.update(numerics_fingerprint=numerics[0], solver_version=numerics[1])
    return run_dataset({k: r[k] for k in SERIES}, fields=fields, status=run.status,
                       params={"a_a0": run.a_a0, "b_a0": run.b_a0, "rate": run.rate},
                       protocol=run.protocol, identity=identity, info=info,
                       attrs={"n_nodes": int(run.mesh.n), "n_rejected": int(run.n_rejected),
                              "n_snaps": int(run.n_snaps)})
