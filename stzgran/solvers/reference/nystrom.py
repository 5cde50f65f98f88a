"""Spectral-element Nyström quadrature in t, y = H(1 − t²), for :mod:`stzgran.solvers.reference`.

The variable t with y = H(1 − t²) makes ε̇ ∝ √(H − y) = √H t smooth. [0, 1] in t is split
into elements graded geometrically towards the surface (t → 0) and, in y, towards the base
boundary layer; each carries p Gauss–Legendre nodes. K[χ] at a node is integrated element
by element: by the element's own Gauss rule where the kernel is smooth and slowly varying
across it (a bound of that rule's error below 1e-18), otherwise (the element containing
the node, or a wide one within 50 ℓ) by product integration: the element is cut at the node and at the distances
ℓ·:data:`_BREAKS`, and Gauss–Legendre of :data:`_SUB_NODES` points on each piece
integrates the exponential times the element's degree-(p − 1) interpolant of χ (error
below 1e-16 relative).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from stzgran.solvers.reference.model import _mpmath

#: Product-integration cut points, in units of ℓ from the target (or the element's near
#: end): pieces of ≤ 8ℓ keep e^{−x/ℓ} resolved by _SUB_NODES points to < 1e-16.
_BREAKS = np.array([0.0, 0.5, 1.0, 2.0, 3.0, 4.5, 6.5, 9.0, 12.0, 16.0, 21.0, 27.0,
                    34.0, 42.0, 50.0])
#: Beyond this many ℓ the kernel is below e^{-50} ≈ 2e-22 and is dropped.
_CUTOFF = 50.0
#: Gauss points per product-integration piece.
_SUB_NODES = 16
#: Smallest surface breakpoint in t (the surface layer of width ~b^{3/2} in t below it
#: changes ∫φ by < 1e-14 relative).
_T_MIN = 1e-7
#: First base element width in units of ℓ.
_BASE_FIRST = 0.5

# ---------------------------------------------------------------------- Nyström mesh


@dataclass(frozen=True)
class _Points:
    """Points in t with both s = 1 − t, height y = H s(2 − s) and depth z = H t² kept to
    full relative precision (y near the base, z near the surface), shape (n,) each."""
    t: np.ndarray
    s: np.ndarray
    y: np.ndarray
    z: np.ndarray


def _points(H, t, s):
    t, s = np.asarray(t, dtype=float), np.asarray(s, dtype=float)
    upper = t * t <= 0.5
    z = np.where(upper, H * t * t, H - H * s * (2.0 - s))
    y = np.where(upper, H - H * t * t, H * s * (2.0 - s))
    return _Points(t, s, y, z)


def _distance(H, a: _Points, b: _Points):
    """|y_a − y_b| (arrays broadcast), from differences of the accurate variable: in the
    upper half H |t_a − t_b| (t_a + t_b), in the lower half H |s_a − s_b| (2 − s_a − s_b).

    Differencing t or s, not absolute positions, keeps the kernel free of the O(H eps)
    noise of y itself; only pairs straddling the middle (kernel ~ e^{−dist/ℓ} there) use y.
    """
    up_a, up_b = a.t * a.t <= 0.5, b.t * b.t <= 0.5
    return np.where(up_a & up_b, H * np.abs(a.t - b.t) * (a.t + b.t),
                    np.where(~up_a & ~up_b, H * np.abs(a.s - b.s) * (2.0 - a.s - b.s),
                             np.abs(a.y - b.y)))


def _sub(pts: _Points, index) -> _Points:
    return _Points(pts.t[index], pts.s[index], pts.y[index], pts.z[index])


@dataclass(frozen=True)
class _Mesh:
    t_edges: np.ndarray    # (M + 1,) element ends in t, 0 … 1
    s_edges: np.ndarray    # (M + 1,) the same as 1 − t
    p: int
    nodes: _Points         # (N,) Gauss nodes, N = M p
    q: np.ndarray          # (N,) weights: ∫_0^H f dy ≈ q · f
    ref_inv: np.ndarray    # (p, p) Legendre coefficients from nodal values
    H: float

    @property
    def elements(self) -> int:
        return len(self.t_edges) - 1

    def upper(self, e) -> bool:
        """Element e lies in the upper half (t² ≤ 1/2), where t is the accurate variable."""
        return self.t_edges[e + 1] ** 2 <= 0.5 + 1e-15


@functools.lru_cache(maxsize=None)
def _gauss(p):
    """Gauss–Legendre nodes and weights on [−1, 1] polished in 40-digit arithmetic (numpy's
    carry errors up to ~3e-15 in the moments, visible at the digits this module aims at)."""
    mpmath = _mpmath()
    x, w = np.polynomial.legendre.leggauss(p)
    xs, ws = [], []
    with mpmath.workdps(40):
        for x0 in x:
            r = mpmath.mpf(x0)
            for _ in range(3):
                r -= mpmath.legendre(p, r) / mpmath.diff(lambda u: mpmath.legendre(p, u), r)
            dp = mpmath.diff(lambda u: mpmath.legendre(p, u), r)
            xs.append(float(r))
            ws.append(float(2 / ((1 - r * r) * dp * dp)))
    return np.array(xs), np.array(ws)


def _capped(edges, width):
    out = [edges[0]]
    for x in edges[1:]:
        n = max(1, int(math.ceil((x - out[-1]) / width - 1e-9)))
        out.extend(np.linspace(out[-1], x, n + 1)[1:])
    return np.array(out)


def _mesh(H, ell, p, surface_ratio, base_ratio) -> _Mesh:
    """Elements graded geometrically in t towards the surface and in y towards the base."""
    t_mid = math.sqrt(0.5)
    up = [0.0] + [surface_ratio ** j for j in range(60, 0, -1)
                  if _T_MIN <= surface_ratio ** j < t_mid] + [t_mid]
    d = _BASE_FIRST * min(ell, H)
    lo = [0.0]
    while d < 0.5 * H * (1.0 - 1e-9):
        lo.append((d / H) / (1.0 + math.sqrt(1.0 - d / H)))
        d *= base_ratio
    lo.append(1.0 - t_mid)
    lo = sorted(set(lo))
    # Drop base breakpoints that would make a sliver next to the mid point.
    if len(lo) > 2 and lo[-1] - lo[-2] < 0.25 * (lo[-2] - lo[-3] if len(lo) > 2 else 1.0):
        del lo[-2]
    up = _capped(np.array(up), 0.2)
    lo = _capped(np.array(lo), 0.1)
    t_edges = np.concatenate([up, 1.0 - lo[-2::-1]])
    s_edges = np.concatenate([1.0 - up, lo[-2::-1]])
    xg, wg = _gauss(p)
    ts, ss, ws = [], [], []
    for e in range(len(t_edges) - 1):
        ta, tb, sa, sb = t_edges[e], t_edges[e + 1], s_edges[e], s_edges[e + 1]
        hw = 0.5 * (tb - ta) if tb * tb <= 0.5 + 1e-15 else 0.5 * (sa - sb)
        ts.append(0.5 * (ta + tb) + hw * xg)
        ss.append(0.5 * (sa + sb) - hw * xg)
        ws.append(hw * wg)
    nodes = _points(H, np.concatenate(ts), np.concatenate(ss))
    inv = np.linalg.inv(np.polynomial.legendre.legvander(xg, p - 1))
    return _Mesh(t_edges, s_edges, p, nodes, np.concatenate(ws) * 2.0 * H * nodes.t, inv, H)


def _offsets(x, v0, upper, sign, H):
    """Offset δ ≷ 0 (sign) from v0 along the element's variable reaching y-distance x."""
    r = x / H
    if upper:                       # x = H |δ| (2 t0 + δ)
        root = np.sqrt(np.maximum(v0 * v0 + sign * r, 0.0))
    else:                           # x = H |δ| (2 (1 − s0) − δ)
        r0 = 1.0 - v0
        root = np.sqrt(np.maximum(r0 * r0 - sign * r, 0.0))
        v0 = r0
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(r > 0, sign * r / (v0 + root), 0.0)


def _kernel_rows(H, ell, mesh: _Mesh, tg: _Points):
    """Matrix W (n_targets, N) with (W f)(y_i) ≈ (1/2ℓ) ∫_0^H e^{−|y_i − y'|/ℓ} f(y') dy'.

    Product-integration points are placed by their offset δ from the target (or the near
    end) in the element's accurate variable, and their distances are H|δ|(2t0 + δ): the
    absolute coordinate t has a resolution of only ~H eps in y, which would be an O(H eps/ℓ)
    relative error in the kernel.
    """
    p = mesh.p
    nd = mesh.nodes
    dist = _distance(H, _sub(tg, (slice(None), None)), _sub(nd, (None, slice(None))))
    W = np.exp(-dist / ell) * mesh.q[None, :] / (2.0 * ell)
    xg, wg = _gauss(_SUB_NODES)
    log_gauss = math.lgamma(2 * p + 1)
    for e in range(mesh.elements):
        ta, tb = mesh.t_edges[e], mesh.t_edges[e + 1]
        ends = _points(H, [ta, tb], [mesh.s_edges[e], mesh.s_edges[e + 1]])
        upper = mesh.upper(e)
        width = ends.z[1] - ends.z[0] if upper else ends.y[0] - ends.y[1]
        cols = slice(e * p, (e + 1) * p)
        inside = (tg.t >= ta) & (tg.t <= tb)
        to_a, to_b = _distance(H, tg, _sub(ends, 0)), _distance(H, tg, _sub(ends, 1))
        gap = np.where(inside, 0.0, np.minimum(to_a, to_b))
        W[gap >= _CUTOFF * ell, cols] = 0.0
        # Native Gauss error ~ w (w/2ℓ)^{2p}/(2p)! e^{−gap/ℓ} (1.5: margin for the t map).
        with np.errstate(divide="ignore"):
            native_log = (math.log(width / ell) + 2 * p * math.log(0.75 * width / ell)
                          - log_gauss - gap / ell)
        idx = np.nonzero(inside | ((native_log > math.log(1e-18)) & (gap < _CUTOFF * ell)))[0]
        if idx.size == 0:
            continue
        # The element's accurate variable v (t above the middle, s below), its range, and
        # the near point v0 (the target itself when inside).
        if upper:
            v_lo, v_hi, v_t = ta, tb, tg.t[idx]
        else:
            v_lo, v_hi, v_t = mesh.s_edges[e + 1], mesh.s_edges[e], tg.s[idx]
        near_lo = np.where(inside[idx], False, to_a[idx] <= to_b[idx]) if upper else \
            np.where(inside[idx], False, to_b[idx] <= to_a[idx])
        v0 = np.where(inside[idx], v_t, np.where(near_lo, v_lo, v_hi))[:, None]
        g0 = gap[idx][:, None, None]
        rows = np.zeros((idx.size, p))
        for sign, v_end in ((-1.0, v_lo), (1.0, v_hi)):
            span = sign * (v_end - v0)                     # ≥ 0, in the variable v
            if np.all(span <= 0.0):
                continue
            x_end = np.where(span > 0, _distance_along(v0, v_end, upper, H), 0.0)
            nb = min(len(_BREAKS), int(np.searchsorted(_BREAKS * ell, x_end.max())) + 1)
            cut_x = np.minimum(_BREAKS[None, :nb] * ell, x_end)
            dv = _offsets(cut_x, v0, upper, sign, H)
            dv = sign * np.minimum(sign * dv, span)
            d0, d1 = dv[:, :-1, None], dv[:, 1:, None]
            dq = 0.5 * (d0 + d1) + 0.5 * (d1 - d0) * xg
            vq0 = v0[..., None]
            if upper:
                xq, tq = H * np.abs(dq) * (2.0 * vq0 + dq), vq0 + dq
            else:
                xq, tq = H * np.abs(dq) * (2.0 * (1.0 - vq0) - dq), 1.0 - (vq0 + dq)
            wq = 0.5 * np.abs(d1 - d0) * wg * 2.0 * H * tq
            kern = np.exp(-(g0 + xq) / ell) * wq / (2.0 * ell)
            vq = vq0 + dq
            ref = (2.0 * vq - v_lo - v_hi) / (v_hi - v_lo)
            if not upper:
                ref = -ref
            rows += np.einsum("nkq,nkqm->nm", kern, np.polynomial.legendre.legvander(ref, p - 1))
        W[idx, cols] = rows @ mesh.ref_inv
    return W


def _distance_along(v0, v1, upper, H):
    """y-distance between two points given in the same accurate variable."""
    if upper:
        return H * np.abs(v1 - v0) * (v1 + v0)
    return H * np.abs(v1 - v0) * (2.0 - v1 - v0)


def _interpolate(mesh: _Mesh, values, t, s, element=None):
    """Element-wise polynomial interpolant of nodal values at points (t, s = 1 − t)."""
    t, s = np.asarray(t, dtype=float), np.asarray(s, dtype=float)
    e = (np.clip(np.searchsorted(mesh.t_edges, t, side="right") - 1, 0, mesh.elements - 1)
         if element is None else np.full(t.shape, element))
    out = np.empty_like(t)
    for k in np.unique(e):
        sel = e == k
        if mesh.upper(k):
            lo, hi, v = mesh.t_edges[k], mesh.t_edges[k + 1], t[sel]
        else:
            lo, hi, v = mesh.s_edges[k], mesh.s_edges[k + 1], s[sel]
        ref = (2.0 * v - lo - hi) / (hi - lo)
        basis = np.polynomial.legendre.legvander(ref, mesh.p - 1) @ mesh.ref_inv
        out[sel] = basis @ values[k * mesh.p:(k + 1) * mesh.p]
    return out


def _integral_from_base(mesh: _Mesh, phi_nodes, pts: _Points):
    """∫_0^y φ dy' at each point, from the nodal interpolant (Gauss on the partial element)."""
    e = np.clip(np.searchsorted(mesh.t_edges, pts.t, side="right") - 1, 0, mesh.elements - 1)
    per_element = (mesh.q * phi_nodes).reshape(mesh.elements, mesh.p).sum(axis=1)
    below = np.append(np.cumsum(per_element[::-1])[::-1][1:], 0.0)   # elements k+1 … end
    xg, wg = _gauss(mesh.p)
    out = np.empty_like(pts.t)
    for i, k in enumerate(e):
        # Element k from the point to its base-side end, in the element's accurate variable.
        if mesh.upper(k):
            v0, v1 = pts.t[i], mesh.t_edges[k + 1]
            tq = 0.5 * (v0 + v1) + 0.5 * (v1 - v0) * xg
            sq = 1.0 - tq
        else:
            v0, v1 = pts.s[i], mesh.s_edges[k + 1]
            sq = 0.5 * (v0 + v1) + 0.5 * (v1 - v0) * xg
            tq = 1.0 - sq
        vals = _interpolate(mesh, phi_nodes, tq, sq, element=k)
        out[i] = below[k] + np.sum(0.5 * abs(v1 - v0) * wg * 2.0 * mesh.H * tq * vals)
    return out

