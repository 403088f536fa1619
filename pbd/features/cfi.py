r"""Contact force index (CFI), Matsuo et al. 2009, eq. (1)-(8).

For N contacts with force vectors f_i [N] at positions p_i [m] (torque origin o):

.. math::

    W_f = [f_1 \dots f_N] \in R^{3 \times N}, \quad
    W_t = [\lambda t_1 \dots \lambda t_N], \quad t_i = (p_i - o) \times f_i, \quad \lambda = 1/r   (1)-(3)

    W_f = U_f \Sigma_f V_f^T, \quad W_t = U_t \Sigma_t V_t^T                                      (4)-(7)

    CFI = (\sigma_{f1}, \sigma_{f2}, \sigma_{f3}, \sigma_{t1}, \sigma_{t2}, \sigma_{t3})          (8)

with r the largest distance of a contact from the torque origin. The singular values are the
square roots of the eigenvalues of the 3x3 second moments S_f = W_f W_fᵀ and S_t = W_t W_tᵀ.

Fast path for a fixed sensor layout (:class:`CFIBasis`, :func:`normal_force_cfi`, :func:`log_cfi`)
---------------------------------------------------------------------------------------------------
Pads measure normal force only, f_i = -F_i n_i, so S_f = Σ F_i² n_i n_iᵀ and
S_t = λ² Σ F_i² m_i m_iᵀ with m_i = (p_i - o) × n_i: both are LINEAR in the squared readings.
Pads sharing a direction (up to sign) are grouped: with D distinct directions u_a,
G_a = Σ_{i∈a} w_i F_i² (w_i = |n_i|² or λ²|m_i|²) and S = Σ_a G_a u_a u_aᵀ, so one matrix
product ``F² @ M`` (M: (N, D_f + D_t)) gives everything. The span of the directions is found once
per layout (rank r ≤ 3, orthonormal basis Q); singular values outside the span are exactly 0.

* r = 2 (Matsuo's prism: all normals and all pad torques lie in the xy plane): the reduced 2x2
  matrix [[a, b], [b, d]] has λ₁ = (a+d)/2 + sqrt(((a-d)/2)² + b²) and λ₂ = det/λ₁ with the
  determinant from the Cauchy–Binet formula det = Σ_{a<b} G_a G_b (u_a × u_b)², a sum of
  non-negative terms. Both are therefore accurate to a few ulps RELATIVE to themselves, also for
  a single contact (det = 0 exactly) or equal singular values. Forming ad - b² directly would lose
  half the digits of a small σ₂ (σ = sqrt(λ) turns an absolute eigenvalue error ε·λ₁ into √ε·σ₁).
* r = 3 (general layouts) and :func:`contact_force_index` on arbitrary force vectors: closed-form
  trigonometric eigenvalues of the symmetric 3x3 matrix (Smith 1961). Frames where that formula
  is ill-conditioned (nearly rank deficient, λ₃ < 1e-6 λ₁, or two nearly equal eigenvalues) are
  recomputed with ``np.linalg.svd`` of their W, so the result always equals the SVD to ~1e-12
  relative to the largest σ.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import LayoutError, shorten
from pbd.features._threads import single_blas_thread
from pbd.sensing.layout import SensorLayout

__all__ = [
    "CFI_NAMES",
    "CFIBasis",
    "CFIDecomposition",
    "cfi_decomposition",
    "contact_force_index",
    "log_cfi",
    "normal_force_cfi",
    "second_moments",
]

CFI_NAMES = ("sigma_f1", "sigma_f2", "sigma_f3", "sigma_t1", "sigma_t2", "sigma_t3")
"""Names of the six CFI components (eq. 8); all in [N] (torques are scaled by λ = 1/r)."""

_RANK_TOL = 1e-11  # directions: relative singular value below which a span direction is dropped
_GROUP_TOL = 1e-13  # 1 - |cos angle| below which two pad directions are one group
_FALLBACK_RANK = 1e-6  # r = 3 path: λ3 < this * λ1 -> exact SVD for that frame
_FALLBACK_DEGEN = 1e-8  # r = 3 path: 1 - |cos 3φ| below this (two equal eigenvalues) -> exact SVD
_CHUNK = 2048  # frames per chunk of the fast path (keeps temporaries in cache)


class CFIDecomposition(NamedTuple):
    """Full singular value decompositions of W_f and W_t (eq. 4-7), thin form.

    Attributes
    ----------
    U_f : ndarray (..., 3, 3)
        Principal force directions (columns), object frame.
    sigma_f : ndarray (..., 3)
        σ_f1 ≥ σ_f2 ≥ σ_f3 [N].
    V_f : ndarray (..., N, 3)
        Right singular vectors (first 3 columns of the paper's N×N V_f).
    U_t, sigma_t, V_t
        The same for the scaled torques λ t_i [N].
    """

    U_f: NDArray[np.float64]
    sigma_f: NDArray[np.float64]
    V_f: NDArray[np.float64]
    U_t: NDArray[np.float64]
    sigma_t: NDArray[np.float64]
    V_t: NDArray[np.float64]

    @property
    def cfi(self) -> NDArray[np.float64]:
        """The CFI (..., 6), eq. (8)."""
        return np.concatenate([self.sigma_f, self.sigma_t], axis=-1)


# ---------------------------------------------------------------------------------------------- helpers
def _lambda(positions: NDArray[np.float64], origin: NDArray[np.float64], radius: float | None) -> float:
    if radius is None:
        radius = float(np.max(np.linalg.norm(positions - origin, axis=1))) if positions.size else 0.0
    if not (np.isfinite(radius) and radius > 0):
        raise LayoutError(
            f"CFI torque multiplier λ = 1/r needs r > 0; got r = {radius!r} (all contacts at the torque origin?). "
            "Pass radius=<metres>."
        )
    return 1.0 / float(radius)


def _float_array(value: ArrayLike, what: str) -> NDArray[np.float64]:
    """``value`` as a float64 array; LayoutError naming ``what`` if it is not an array of numbers."""
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise LayoutError(f"{what} must be an array of numbers, got {shorten(value)}") from None


def _check_inputs(
    forces: ArrayLike, positions: ArrayLike, torque_origin: ArrayLike | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    f = _float_array(forces, "forces [N]")
    p = _float_array(positions, "positions [m]")
    if p.ndim != 2 or p.shape[1] != 3:
        raise LayoutError(f"positions must be (N, 3) [m], got shape {p.shape}")
    if f.ndim < 2 or f.shape[-2:] != p.shape:
        raise LayoutError(f"forces must be (..., {p.shape[0]}, 3) [N] to match positions {p.shape}, got {f.shape}")
    o = np.zeros(3) if torque_origin is None else _float_array(torque_origin, "torque_origin [m]")
    if o.shape != (3,):
        raise LayoutError(f"torque_origin must be 3 numbers [m], got shape {o.shape}")
    return f, p, o


def _scaled_torques(f: NDArray[np.float64], p: NDArray[np.float64], o: NDArray[np.float64], lam: float) -> NDArray:
    """λ (p_i - o) × f_i, (..., N, 3)."""
    return lam * np.cross(p - o, f)


def second_moments(
    forces: ArrayLike,
    positions: ArrayLike,
    *,
    torque_origin: ArrayLike | None = None,
    radius: float | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """S_f = W_f W_fᵀ and S_t = W_t W_tᵀ, each (..., 3, 3) [N²].

    Parameters are those of :func:`contact_force_index`.
    """
    f, p, o = _check_inputs(forces, positions, torque_origin)
    lam = _lambda(p, o, radius)
    t = _scaled_torques(f, p, o, lam)
    return np.einsum("...ni,...nj->...ij", f, f), np.einsum("...ni,...nj->...ij", t, t)


def _sym3_eigvals(
    a00: NDArray, a11: NDArray, a22: NDArray, a01: NDArray, a02: NDArray, a12: NDArray
) -> tuple[NDArray, NDArray]:
    """Eigenvalues (k, 3), descending, of symmetric 3x3 matrices given by their 6 entries (k,).

    Trigonometric closed form (Smith 1961). Also returns a mask (k,) of frames where the formula
    is ill-conditioned (near rank deficiency or two near-equal eigenvalues), to be recomputed.
    """
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    off = a01 * a01 + a02 * a02 + a12 * a12
    p2 = (b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off) / 6.0
    p = np.sqrt(p2)
    safe = np.where(p > 0, p, 1.0)
    # det(B) / 2 with B = (A - qI) / p
    det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
    r = np.clip(det / (2.0 * safe * safe * safe), -1.0, 1.0)
    r = np.where(p > 0, r, 0.0)
    phi = np.arccos(r) / 3.0
    l1 = q + 2.0 * p * np.cos(phi)
    l3 = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    l2 = 3.0 * q - l1 - l3
    lam = np.stack([l1, l2, l3], axis=-1)
    lam = np.sort(lam, axis=-1)[..., ::-1]
    scale = np.maximum(lam[..., 0], 0.0)
    bad = (lam[..., 2] < _FALLBACK_RANK * scale) | ((1.0 - np.abs(r)) < _FALLBACK_DEGEN)
    bad &= scale > 0
    return lam, bad


def _sigma_from_eig(lam: NDArray) -> NDArray:
    return np.sqrt(np.maximum(lam, 0.0))


def _sym3_sigma_with_fallback(S: NDArray, W_of: Callable[[NDArray[np.intp]], NDArray]) -> NDArray:
    """σ (k, 3) from S (k, 3, 3); frames flagged ill-conditioned get np.linalg.svd(W_of(idx))."""
    lam, bad = _sym3_eigvals(S[:, 0, 0], S[:, 1, 1], S[:, 2, 2], S[:, 0, 1], S[:, 0, 2], S[:, 1, 2])
    sig = _sigma_from_eig(lam)
    idx = np.flatnonzero(bad)
    if idx.size:
        sv = np.linalg.svd(W_of(idx), compute_uv=False)  # (k, min(3, N)): fewer than 3 contacts give fewer
        sig[idx] = 0.0
        sig[idx, : sv.shape[-1]] = sv
    return sig


# ---------------------------------------------------------------------------------------------- general API
def contact_force_index(
    forces: ArrayLike,
    positions: ArrayLike,
    *,
    torque_origin: ArrayLike | None = None,
    radius: float | None = None,
) -> NDArray[np.float64]:
    """The contact force index of Matsuo et al. 2009, eq. (1)-(8).

    Parameters
    ----------
    forces : array_like, (..., N, 3)
        Contact force vectors f_i [N] (any leading axes, e.g. time).
    positions : array_like, (N, 3)
        Contact positions p_i [m], same frame as the forces.
    torque_origin : array_like (3,), optional
        Origin of the torques t_i = (p_i - o) × f_i [m]; default the frame origin.
    radius : float, optional
        r [m] of λ = 1/r (eq. 3). Default: the largest distance of a contact from the torque origin.

    Returns
    -------
    ndarray, (..., 6)
        (σ_f1, σ_f2, σ_f3, σ_t1, σ_t2, σ_t3) [N], each triple descending.
    """
    f, p, o = _check_inputs(forces, positions, torque_origin)
    lam = _lambda(p, o, radius)
    lead = f.shape[:-2]
    f2 = f.reshape(-1, *p.shape)
    t2 = _scaled_torques(f2, p, o, lam)
    out = np.empty((f2.shape[0], 6))
    for j, w in enumerate((f2, t2)):
        S = np.einsum("kni,knj->kij", w, w)
        Wt = np.swapaxes(w, -1, -2)  # (k, 3, N): W of every frame, for the ill-conditioned ones
        out[:, 3 * j : 3 * j + 3] = _sym3_sigma_with_fallback(S, Wt.__getitem__)
    return out.reshape(*lead, 6)


def cfi_decomposition(
    forces: ArrayLike,
    positions: ArrayLike,
    *,
    torque_origin: ArrayLike | None = None,
    radius: float | None = None,
) -> CFIDecomposition:
    """Full SVDs of W_f and W_t (eq. 4-7) for the target mapping; see :func:`contact_force_index`.

    Returns
    -------
    CFIDecomposition
        U (..., 3, 3), σ (..., 3), V (..., N, 3) for forces and scaled torques. Signs of singular
        vector pairs are LAPACK's (u, v and -u, -v are equivalent).
    """
    f, p, o = _check_inputs(forces, positions, torque_origin)
    lam = _lambda(p, o, radius)
    t = _scaled_torques(f, p, o, lam)
    Uf, sf, Vfh = np.linalg.svd(np.swapaxes(f, -1, -2), full_matrices=False)
    Ut, st, Vth = np.linalg.svd(np.swapaxes(t, -1, -2), full_matrices=False)
    return CFIDecomposition(Uf, sf, np.swapaxes(Vfh, -1, -2), Ut, st, np.swapaxes(Vth, -1, -2))


# ---------------------------------------------------------------------------------------------- fast path
def _direction_groups(vectors: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Group rows of ``vectors`` (N, 3) by direction up to sign.

    Returns M (N, D) with M[i, a] = |v_i|² if v_i belongs to group a, and the unit directions (D, 3).
    Zero vectors belong to no group.
    """
    norms = np.linalg.norm(vectors, axis=1)
    scale = norms.max() if norms.size else 0.0
    dirs: list[NDArray[np.float64]] = []
    member = np.full(len(vectors), -1)
    for i, (v, n) in enumerate(zip(vectors, norms, strict=True)):
        if n <= 1e-14 * scale or n == 0:
            continue
        u = v / n
        for a, d in enumerate(dirs):
            if 1.0 - abs(float(u @ d)) < _GROUP_TOL:
                member[i] = a
                break
        else:
            member[i] = len(dirs)
            dirs.append(u)
    M = np.zeros((len(vectors), len(dirs)))
    ok = member >= 0
    M[np.flatnonzero(ok), member[ok]] = norms[ok] ** 2
    return M, (np.array(dirs) if dirs else np.zeros((0, 3)))


class _Part:
    """One of the two halves (force / torque) of a CFIBasis."""

    def __init__(self, vectors: NDArray[np.float64]) -> None:
        self.M, dirs = _direction_groups(vectors)
        self.D = dirs.shape[0]
        if self.D:
            _, s, vt = np.linalg.svd(dirs, full_matrices=False)
            self.rank = int(np.sum(s > _RANK_TOL * s[0]))
        else:
            self.rank, vt = 0, np.eye(3)
        self.Q = vt[: self.rank].T  # (3, r) orthonormal basis of the span
        u = dirs @ self.Q  # (D, r) reduced directions
        self.u = u
        if self.rank == 1:
            self.P = (u[:, 0] ** 2)[:, None]
        elif self.rank == 2:
            self.P = np.stack([u[:, 0] ** 2, u[:, 0] * u[:, 1], u[:, 1] ** 2], axis=1)
            cross = u[:, None, 0] * u[None, :, 1] - u[:, None, 1] * u[None, :, 0]
            self.C = 0.5 * cross**2  # Cauchy–Binet: det = Gᵀ C G (= Σ_{a<b} G_a G_b (u_a × u_b)²)
            np.fill_diagonal(self.C, 0.0)
        elif self.rank == 3:
            self.P = np.stack(
                [u[:, 0] ** 2, u[:, 1] ** 2, u[:, 2] ** 2, u[:, 0] * u[:, 1], u[:, 0] * u[:, 2], u[:, 1] * u[:, 2]],
                axis=1,
            )


class CFIBasis:
    """Precomputed basis of the CFI of normal-force readings on a fixed layout (fast path).

    Parameters
    ----------
    positions : array_like, (N, 3)
        Pad centres [m].
    normals : array_like, (N, 3)
        Outward unit pad normals (f_i = -F_i n_i).
    torque_origin : array_like (3,), optional
        [m], default origin.
    radius : float, optional
        r [m] of λ = 1/r; default the largest pad distance from the torque origin.

    Notes
    -----
    ``cfi(F)`` equals ``contact_force_index(-F[..., None] * normals, positions, ...)``.
    """

    def __init__(
        self,
        positions: ArrayLike,
        normals: ArrayLike,
        *,
        torque_origin: ArrayLike | None = None,
        radius: float | None = None,
    ) -> None:
        p = _float_array(positions, "positions [m]")
        n = _float_array(normals, "normals")
        if p.ndim != 2 or p.shape[1] != 3 or n.shape != p.shape:
            raise LayoutError(f"positions and normals must both be (N, 3); got {p.shape} and {n.shape}")
        o = np.zeros(3) if torque_origin is None else _float_array(torque_origin, "torque_origin [m]")
        self.positions, self.normals, self.torque_origin = p, n, o
        self.lam = _lambda(p, o, radius)
        self.radius = 1.0 / self.lam
        self.n_sensors = p.shape[0]
        self.force = _Part(n)
        self.torque = _Part(self.lam * np.cross(p - o, n))
        self.M = np.ascontiguousarray(np.concatenate([self.force.M, self.torque.M], axis=1))

    @classmethod
    def from_layout(cls, layout: SensorLayout, *, radius: float | None = None) -> CFIBasis:
        """Basis for ``layout`` (cached per layout content and radius)."""
        key = (layout.positions.tobytes(), layout.normals.tobytes(), layout.torque_origin.tobytes(), radius)
        return _cached_basis(key, layout.n_sensors)

    # ------------------------------------------------------------------ evaluation
    def _part_sigma(self, part: _Part, G: NDArray, F: NDArray, out: NDArray, vecs: NDArray) -> None:
        """Fill out (k, 3) with the σ of one half from its group sums G (k, D)."""
        out[:] = 0.0
        if part.rank == 0:
            return
        if part.rank == 1:
            np.sqrt(G @ part.P[:, 0], out=out[:, 0])
            return
        if part.rank == 2:
            abd = G @ part.P
            a, b, d = abd[:, 0], abd[:, 1], abd[:, 2]
            half = 0.5 * (a + d)
            h = 0.5 * (a - d)
            np.multiply(h, h, out=h)
            h += b * b
            np.sqrt(h, out=h)
            l1 = half
            l1 += h
            det = np.einsum("ij,ij->i", G @ part.C, G)
            l2 = np.divide(det, l1, out=np.zeros_like(det), where=l1 > 0)
            np.minimum(l2, l1, out=l2)
            np.sqrt(l1, out=out[:, 0])
            np.sqrt(l2, out=out[:, 1])
            return
        e = G @ part.P
        lam, bad = _sym3_eigvals(e[:, 0], e[:, 1], e[:, 2], e[:, 3], e[:, 4], e[:, 5])
        out[:] = _sigma_from_eig(lam)
        idx = np.flatnonzero(bad)
        if idx.size:
            W = F[idx, None, :] * vecs.T[None, :, :]  # sign irrelevant for σ
            out[idx] = np.linalg.svd(W, compute_uv=False)

    def _fused_matrices(self) -> None:
        """Both halves of rank <= 2: one product F² @ A gives a, b, d of both 2x2 matrices and G."""
        cols_a, cols_b, cols_d, Cs = [], [], [], []
        for part in (self.force, self.torque):
            P = np.zeros((part.D, 3))
            C = np.zeros((part.D, part.D))
            if part.rank == 1:
                P[:, 0] = part.P[:, 0]
            elif part.rank == 2:
                P, C = part.P, part.C
            MP = part.M @ P
            cols_a.append(MP[:, 0])
            cols_b.append(MP[:, 1])
            cols_d.append(MP[:, 2])
            Cs.append(C)
        Df, Dt = self.force.D, self.torque.D
        C = np.zeros((Df + Dt, Df + Dt))
        C[:Df, :Df], C[Df:, Df:] = Cs
        summ = np.zeros((Df + Dt, 2))
        summ[:Df, 0], summ[Df:, 1] = 1.0, 1.0
        A = np.column_stack([*cols_a, *cols_b, *cols_d, self.M])
        self._A, self._C, self._sum = np.ascontiguousarray(A), C, summ

    def cfi(self, F: ArrayLike, *, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """CFI (..., 6) [N] of normal forces F (..., N) [N]."""
        with single_blas_thread():
            return self._cfi(F, out)

    def _cfi(self, F: ArrayLike, out: NDArray[np.float64] | None) -> NDArray[np.float64]:
        F = _float_array(F, "normal forces [N]")
        if F.ndim < 1 or F.shape[-1] != self.n_sensors:
            raise LayoutError(f"normal forces must be (..., {self.n_sensors}) [N], got shape {F.shape}")
        lead = F.shape[:-1]
        F2d = F.reshape(-1, self.n_sensors)
        T = F2d.shape[0]
        res = np.empty((T, 6)) if out is None else out.reshape(T, 6)
        if T == 0:
            return res.reshape(*lead, 6)
        sq = np.empty((min(_CHUNK, T), self.n_sensors))
        if self.force.rank <= 2 and self.torque.rank <= 2:
            if not hasattr(self, "_A"):
                self._fused_matrices()
            res3 = res.reshape(T, 2, 3)
            res3[:, :, 2] = 0.0
            for s in range(0, T, _CHUNK):
                e = min(s + _CHUNK, T)
                sqc = sq[: e - s]
                np.multiply(F2d[s:e], F2d[s:e], out=sqc)
                X = sqc @ self._A
                a, b, d, G = X[:, 0:2], X[:, 2:4], X[:, 4:6], X[:, 6:]
                det = (G * (G @ self._C)) @ self._sum  # Cauchy–Binet, relatively accurate
                tr = a + d
                h = a - d
                h *= h
                b *= b
                b *= 4.0
                h += b
                np.sqrt(h, out=h)
                h += tr
                h *= 0.5  # λ1 = ((a+d) + sqrt((a-d)² + 4b²)) / 2
                l2 = np.divide(det, h, out=np.zeros_like(det), where=h > 0)  # λ2 = det / λ1
                np.minimum(l2, h, out=l2)
                np.sqrt(h, out=res3[s:e, :, 0])
                np.sqrt(l2, out=res3[s:e, :, 1])
            return res.reshape(*lead, 6)
        fvec = self.normals
        tvec = self.lam * np.cross(self.positions - self.torque_origin, self.normals)
        Df = self.force.D
        for s in range(0, T, _CHUNK):
            e = min(s + _CHUNK, T)
            Fc = F2d[s:e]
            sqc = sq[: e - s]
            np.multiply(Fc, Fc, out=sqc)
            G = sqc @ self.M
            self._part_sigma(self.force, G[:, :Df], Fc, res[s:e, 0:3], fvec)
            self._part_sigma(self.torque, G[:, Df:], Fc, res[s:e, 3:6], tvec)
        return res.reshape(*lead, 6)


@lru_cache(maxsize=16)
def _cached_basis(key: tuple[bytes, bytes, bytes, float | None], n: int) -> CFIBasis:
    p = np.frombuffer(key[0]).reshape(n, 3)
    nr = np.frombuffer(key[1]).reshape(n, 3)
    o = np.frombuffer(key[2])
    return CFIBasis(p, nr, torque_origin=o, radius=key[3])


def normal_force_cfi(F: ArrayLike, layout: SensorLayout, *, radius: float | None = None) -> NDArray[np.float64]:
    """CFI (..., 6) [N] of normal forces F (..., N) [N] on ``layout`` (f_i = -F_i n_i), fast path."""
    return CFIBasis.from_layout(layout, radius=radius).cfi(F)


def log_cfi(log: object, *, radius: float | None = None) -> NDArray[np.float64]:
    """CFI (T, 6) [N] of every frame of a :class:`pbd.logs.DemoLog` (readings converted to newtons).

    ``radius`` overrides r of λ = 1/r (default: ``log.layout.radius``).
    """
    layout: SensorLayout = log.layout  # type: ignore[attr-defined]
    return normal_force_cfi(layout.to_newtons(log.readings), layout, radius=radius)  # type: ignore[attr-defined]
