r"""Residuals and Jacobian products of the one-hidden-layer tanh network (TSNN).

:class:`TanhMLPProblem` is the :class:`~classify._evidence.LeastSquaresProblem` of
:math:`h(x) = \tanh(W_2^\top \tanh(W_1^\top x + b_1) + b_2)` against coded targets:
the residuals, the products :math:`J v` and :math:`J^\top r`, and the Gauss-Newton
curvature in sample space (:math:`J J^\top`) or weight space (:math:`J^\top J`, from its
Kronecker blocks), so that :func:`~classify.trainbr` never forms :math:`J` where it can
avoid it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["TanhMLPProblem"]


class TanhMLPProblem:
    """Residuals h(x) - t of the tanh-tanh network and their Jacobian products."""

    def __init__(
        self, X: np.ndarray, T: np.ndarray, hidden: int, weights: np.ndarray | None = None
    ) -> None:
        self.X, self.T = X, T
        # per-sample weights enter as sqrt(w_n) on every residual of sample n
        self.sw = None if weights is None else np.sqrt(np.asarray(weights, float))[:, None]
        self.N, self.p = X.shape
        self.K = T.shape[1]
        self.H = hidden
        self.n_errors = self.N * self.K
        self.n_weights = self.p * self.H + self.H + self.H * self.K + self.K
        self._Gp1: np.ndarray | None = None

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, ...]:
        p, H, K = self.p, self.H, self.K
        i = p * H
        W1 = w[:i].reshape(p, H)
        b1 = w[i : i + H]
        W2 = w[i + H : i + H + H * K].reshape(H, K)
        b2 = w[i + H + H * K :]
        return W1, b1, W2, b2

    def prepare(self, w: np.ndarray) -> dict[str, np.ndarray]:
        W1, b1, W2, b2 = self.unpack(w)
        # h(x) = tanh(W2' tanh(W1' x + b1) + b2)
        z = np.tanh(self.X @ W1 + b1)
        h = np.tanh(z @ W2 + b2)
        return dict(W2=W2, z=z, h=h, g=1.0 - h * h, dz=1.0 - z * z)

    def residuals(self, st: dict[str, np.ndarray]) -> np.ndarray:
        r = st["h"] - self.T
        return (r if self.sw is None else r * self.sw).ravel()

    def jvp(self, st: dict[str, np.ndarray], v: np.ndarray) -> np.ndarray:
        U1, ub1, U2, ub2 = self.unpack(v)
        A = self.X @ U1 + ub1
        out = st["g"] * (st["z"] @ U2 + ub2 + (st["dz"] * A) @ st["W2"])
        return (out if self.sw is None else out * self.sw).ravel()

    def vjp(self, st: dict[str, np.ndarray], r: np.ndarray) -> np.ndarray:
        r = r.reshape(self.N, self.K)
        s = st["g"] * (r if self.sw is None else r * self.sw)
        back = (s @ st["W2"].T) * st["dz"]
        return np.concatenate(
            [(self.X.T @ back).ravel(), back.sum(0), (st["z"].T @ s).ravel(), s.sum(0)]
        )

    def _D(self, st: dict[str, np.ndarray]) -> np.ndarray:
        # D[n, k, j] = g[n, k] W2[j, k] (1 - z[n, j]^2): d h_nk / d a1_nj
        return st["g"][:, :, None] * st["W2"].T[None] * st["dz"][:, None, :]

    def gram(self, st: dict[str, np.ndarray]) -> np.ndarray:
        """J J' (N_e, N_e) from small Grams, without forming J.

        Row (n, k) of J is [x~_n (x) D_nk, z~_n (x) g_nk e_k] (times sqrt(w_n) when
        weighted), so ``(J J')[(n,k), (n',k')] = (x_n . x_n' + 1) (D_nk . D_n'k')
        + delta_kk' g_nk g_n'k (z_n . z_n' + 1)``: one Hadamard product of the cached
        N x N input Gram with the (N K) x (N K) Gram of D, plus one rank-(H+1) term per
        output.
        """
        N, K = self.N, self.K
        if self._Gp1 is None:
            self._Gp1 = self.X @ self.X.T + 1.0
        D = self._D(st)  # (N, K, H)
        g = st["g"]
        Zt = np.hstack([st["z"], np.ones((N, 1))])
        if self.sw is not None:
            # sqrt(w_n) on every row of sample n: on D and g before the products
            D = D * self.sw[:, :, None]
            g = g * self.sw
        D = D.reshape(N * K, self.H)
        G = D @ D.T
        G4 = G.reshape(N, K, N, K)
        # first layer: (x_n . x_n' + 1) (D_nk . D_n'k')
        G4 *= self._Gp1[:, None, :, None]
        # second layer: delta_kk' (g_nk z~_n) . (g_n'k z~_n')
        for k in range(K):
            Zg = Zt * g[:, k : k + 1]
            G4[:, k, :, k] += Zg @ Zg.T
        return G

    def normal_matrix(self, st: dict[str, np.ndarray]) -> np.ndarray:
        """J' J (N_w, N_w) from its Kronecker blocks, without forming J.

        With x~ = [x, 1] and z~ = [z, 1], row (n, k) of J is
        [x~_n (x) D_nk, z~_n (x) g_nk e_k] (times sqrt(w_n) when weighted).
        """
        N, K, H, p = self.N, self.K, self.H, self.p
        w = np.ones(N) if self.sw is None else self.sw[:, 0] ** 2
        Xt = np.hstack([self.X, np.ones((N, 1))])
        Zt = np.hstack([st["z"], np.ones((N, 1))])
        D = self._D(st)  # (N, K, H)
        g = st["g"]
        n1, n2 = (p + 1) * H, (H + 1) * K
        A = np.empty((n1 + n2, n1 + n2))
        # first layer: sum_n w_n (x~ x~') (x) M_n, M_n = sum_k D_nk D_nk'
        M = np.einsum("nkj,nkl->njl", D, D) * w[:, None, None]
        A11 = np.empty((p + 1, H, p + 1, H))
        for j in range(H):
            for j2 in range(j, H):
                blk = Xt.T @ (M[:, j, j2][:, None] * Xt)
                A11[:, j, :, j2] = blk
                A11[:, j2, :, j] = blk.T
        A[:n1, :n1] = A11.reshape(n1, n1)
        # cross: sum_n w_n (x~_n (x) D_nk)(z~_n (x) g_nk e_k)'
        A12 = np.zeros((p + 1, H, H + 1, K))
        for k in range(K):
            B = (w * g[:, k])[:, None] * D[:, k, :]  # (N, H)
            C = (B[:, :, None] * Zt[:, None, :]).reshape(N, H * (H + 1))
            A12[:, :, :, k] = (Xt.T @ C).reshape(p + 1, H, H + 1)
        A[:n1, n1:] = A12.reshape(n1, n2)
        A[n1:, :n1] = A[:n1, n1:].T
        # second layer: delta_kk' sum_n w_n g_nk^2 z~ z~'
        A22 = np.zeros((H + 1, K, H + 1, K))
        for k in range(K):
            A22[:, k, :, k] = Zt.T @ ((w * g[:, k] ** 2)[:, None] * Zt)
        A[n1:, n1:] = A22.reshape(n2, n2)
        return A

    def jacobian(self, st: dict[str, np.ndarray]) -> np.ndarray:
        N, K, H, p = self.N, self.K, self.H, self.p
        D = self._D(st)
        J1 = np.einsum("ni,nkj->nkij", self.X, D).reshape(N * K, p * H)
        Jb1 = D.reshape(N * K, H)
        eye = np.eye(K)
        J2 = st["g"][:, :, None, None] * st["z"][:, None, :, None] * eye[None, :, None, :]
        J2 = J2.reshape(N * K, H * K)
        Jb2 = (st["g"][:, :, None] * eye[None]).reshape(N * K, K)
        J = np.hstack([J1, Jb1, J2, Jb2])
        return J if self.sw is None else J * np.repeat(self.sw[:, 0], K)[:, None]
