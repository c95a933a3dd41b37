"""The viscoelastic coating in the model: the Kelvin chain's retarded stresses and gap map.

For a time-independent Poisson ratio the layer's response is
``w = K_1 int J(t - t') dsigma/dt' dt'`` (``K_1`` the unit-modulus operator), and the
Kelvin-chain creep compliance ``J(t) = J_0 + sum_k J_k (1 - exp(-t/lambda_k))``
(:mod:`drainage_model.physics.viscoelastic`) makes it

.. math::  w = K_{ref} [j_0 \\sigma + \\sum_k j_k q_k], \\qquad
           \\lambda_k \\dot q_k + q_k = \\sigma ,

with ``K_ref`` the elastic matrix of the relaxed modulus and ``j = J E_ref``
(``j_0 + sum j_k = 1``). The ``q_k`` (m n of them) follow the Newton unknowns in the state.
The NDF corrector's q rows ``lambda_k (d_q + psi_q) = c (sigma - q_k)`` are linear and
diagonal and are solved exactly for every iterate,

.. math::  q_k = \\beta_k \\sigma + (1 - \\beta_k)(q_{k,pred} - \\psi_{q_k}), \\qquad
           \\beta_k = \\frac{c}{\\lambda_k + c},

so Newton runs on the n (+2) unknowns alone, the gap moving by ``G_eff dsigma`` with
``G_eff = J_eff K_ref + k^-1 1 W^T`` and ``J_eff = j_0 + sum_k j_k beta_k``; the iteration
matrix is ``G_eff - c A^-1 (L + (dL/dh p) G_eff)``, assembled from the Jacobian's
tridiagonal parts for the ``c`` of each LU.
"""

from __future__ import annotations

import numpy as np

from ..physics.viscoelastic import creep_spectrum


class ViscoelasticChain:
    """The Kelvin chain of a viscoelastic coating on ``n`` unknown nodes: weights ``j0``,
    ``jk`` (compliances relative to the relaxed one, ``J E_ref``; sum 1) and retardation times
    ``lam`` (s) of :func:`~drainage_model.physics.viscoelastic.creep_spectrum`."""

    def __init__(self, j0: float, jk: np.ndarray, lam: np.ndarray, n: int):
        self.j0 = float(j0)
        self.jk = np.asarray(jk, dtype=float)
        self.lam = np.asarray(lam, dtype=float)
        self.m = self.lam.size
        self.n = n
        self.rate = self.jk / self.lam  # j_k / lambda_k

    @classmethod
    def of(cls, coating, n: int) -> ViscoelasticChain | None:
        spec = creep_spectrum(coating)
        if spec is None:
            return None
        j0, jk = spec.weights
        return cls(j0, jk, np.array(spec.retardation_times), n)

    def beta(self, c: float) -> np.ndarray:
        """``beta_k = c/(lambda_k + c) = h/(h + alpha lambda_k)``: the NDF corrector's
        ``q_k = beta_k sigma + (1 - beta_k)(q_pred - psi_q)`` (module doc)."""
        return c / (self.lam + c)

    def compliance(self, c: float) -> float:
        """``J_eff(c) E_ref = j_0 + sum_k j_k beta_k``: the iteration matrix's compliance."""
        return self.j0 + float(self.jk @ self.beta(c))


class ViscoelasticLayer:
    """The chain on the model's grid: the state's q block, the gap map and the layer's
    energies (``K``: the relaxed elastic matrix, ``(n + 1, n)``)."""

    def __init__(self, chain: ViscoelasticChain, model):
        self.chain = chain
        self.K = model.K
        self.W = model.W
        self.n = model.n
        self.n_y = model.n_y
        self.free = model.free
        self.inv_k = model.inv_k

    def q(self, y: np.ndarray) -> np.ndarray:
        """The retarded stresses ``q_k`` of the state ``y`` as an ``(m, n)`` view."""
        return y[self.n_y:].reshape(self.chain.m, self.n)

    def compliance_stress(self, y: np.ndarray) -> np.ndarray:
        """``j_0 sigma + sum_k j_k q_k`` (Pa): the stress whose elastic response (of the
        relaxed modulus) is the deformation. A vector of the Newton unknowns alone (no q)
        counts as q = 0."""
        ve = self.chain
        out = ve.j0 * y[:self.n]
        if y.shape[0] > self.n_y:
            out = out + ve.jk @ self.q(y)
        return out

    def deformation(self, y: np.ndarray) -> np.ndarray:
        """``w`` (m) at all nodes for the state ``y``."""
        return self.K @ self.compliance_stress(y)

    def gap_map(self, y: np.ndarray) -> np.ndarray:
        """The linear part of the gap, ``h - base + X_m``, of the state ``y``: deformation,
        spring (``W^T sigma / k``) and a free sphere's ``-Y``."""
        g = self.deformation(y)
        if self.free:
            return g - y[self.n]
        if self.inv_k:
            g = g + self.inv_k * float(self.W @ y[:self.n])
        return g

    def gap_matrix(self, c: float) -> np.ndarray:
        """``G_eff = dh/dy`` at all nodes with the q_k eliminated: ``J_eff K_ref`` plus the
        spring's ``1 W^T/k``, or a free sphere's ``-1`` column; shape ``(n + 1, n_y)``."""
        n = self.n
        s = self.chain.compliance(c)
        if self.free:
            G = np.zeros((n + 1, n + 2))
            G[:, :n] = s * self.K
            G[:, n] = -1.0
            return G
        return s * self.K + self.inv_k * np.outer(np.ones(n + 1), self.W)

    # ------------------------------------------------------------------ energies
    def energy(self, y: np.ndarray) -> float:
        """Energy stored in the layer (J): ``1/2 j_0 <sigma, K sigma> + 1/2 sum_k j_k
        <q_k, K q_k>`` (``<f, g> = sum W f g``; the Kelvin chain's springs)."""
        n = self.n
        sigma = y[:n]
        ve = self.chain
        e = 0.5 * ve.j0 * float((self.W * sigma) @ (self.K[:n] @ sigma))
        for k, q in enumerate(self.q(y)):
            e += 0.5 * ve.jk[k] * float((self.W * q) @ (self.K[:n] @ q))
        return e

    def dissipation(self, y: np.ndarray) -> float:
        """Dissipation rate (W): ``sum_k (j_k/lambda_k) <sigma - q_k, K (sigma - q_k)>``
        (the Kelvin chain's dashpots)."""
        n = self.n
        out = 0.0
        for k, q in enumerate(self.q(y)):
            r = y[:n] - q
            out += self.chain.rate[k] * float((self.W * r) @ (self.K[:n] @ r))
        return out

    def power(self, y: np.ndarray, *, symmetric: bool = True) -> float:
        """Power the stress puts into the retarded part (W), ``<sigma, K sum_k j_k q_k'>``
        (``symmetric``: with the W-symmetric part of the discrete operator, for which
        ``power = d/dt energy + dissipation`` holds exactly)."""
        n = self.n
        sigma = y[:n]
        qdot = (self.chain.jk / self.chain.lam) @ (sigma[None, :] - self.q(y))
        Kn = self.K[:n]
        forward = float((self.W * sigma) @ (Kn @ qdot))
        if not symmetric:
            return forward
        return 0.5 * (forward + float((self.W * qdot) @ (Kn @ sigma)))
