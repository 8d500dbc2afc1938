"""The text summary of a fitted VARX (:meth:`VARX.summary`): orders, sizes, criteria,
Sigma, and every coefficient with its standard error. Identical fits give identical text.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flightdata import Summary

__all__ = ["varx_summary"]


def varx_summary(model: Any) -> Summary:
    """The summary of a fitted ``model`` (see :meth:`VARX.summary`)."""
    model._check_fitted()
    na, nb, nk = int(model.na), int(model.nb), int(model.nk)
    lines = [
        f"VARX(na={na}, nb={nb}, nk={nk}), trend={model.trend!r}, method={model.method_!r}",
        f"  outputs y: {model.y_names_}",
        f"  inputs u:  {model.u_names_}",
        f"  N = {model.n_samples_} samples, N_eff = {model.n_obs_} rows, "
        f"d = {model.n_params_} parameters, SPP = {model.spp_:.2f}",
        f"  BIC (ln tr) = {model.bic_:.6f}   BIC (ln det) = {model.bic_det_:.6f}   "
        f"AIC = {model.aic_:.6f}   RSS/SSS = {model.rss_sss_:.4f} %",
        "  Sigma (dof-corrected):",
    ]
    lines += ["    " + "  ".join(f"{v: .6e}" for v in row) for row in model.sigma_]
    for i in range(na):
        lines.append(f"  A_{i + 1} (coefficient / standard error):")
        lines += _matrix_lines(model.A_[i], model.stderr_A_[i])
    for i in range(nb):
        lines.append(f"  B_{i} (multiplies u[t-{i + nk}]):")
        lines += _matrix_lines(model.B_[i], model.stderr_B_[i])
    return Summary("\n".join(lines), "VARX")


def _matrix_lines(M: np.ndarray, SE: np.ndarray) -> list[str]:
    return [
        "    " + "  ".join(f"{v: .4e} ({s:.1e})" for v, s in zip(row, srow))
        for row, srow in zip(M, SE)
    ]
