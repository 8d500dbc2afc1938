"""The healthy-model stage of an assessment: order selection, one VARX per fold, validation
on a healthy flight not used for estimation, collected in one frozen :class:`HealthyModel`
(as statsmodels' ``LagOrderResults`` collects an order selection).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from flightdata import HEALTHY, FDIError, Flight
from sysid import VARX, ValidationResult, select_order, validate

from .progress import Clock
from .specs import DatasetSpec
from .splits import Fold

__all__ = ["HealthyModel", "identify"]


@dataclass(frozen=True, eq=False)
class HealthyModel:
    """The healthy VARX of one dataset and the facts a report shows about it.

    Attributes
    ----------
    status : {"ok", "failed", "skipped"}
        ``"failed"``: identification raised (``reason`` says why), so only the detectors
        without a model run; ``"skipped"``: no detector of the dataset needs a model.
    reason : str
        Why the status is not ``"ok"``.
    order : tuple of int
        ``(na, nb, nk)`` of the chosen model.
    model : sysid.VARX or None
        Fitted on the order-selection flights (the reference for the report).
    fold_models : tuple of sysid.VARX
        One per fold, fitted on that fold's healthy training flights.
    order_selection : sysid.OrderSelection or None
        The order sweep, when the configuration gave more than one candidate.
    validation : sysid.ValidationResult or None
        Whiteness and input-correlation checks on ``validation_flight``.
    validation_flight : str or None
        The healthy flight left out of estimation and used for validation.
    validation_error : str
        Why the model is not validated (empty when it is).
    summary : str
        ``model.summary()``.

    Notes
    -----
    ``n_samples`` is N, the samples before lag start-up: the same N the samples per
    parameter ``SPP = N (m + n) / d`` are computed from (DESIGN.md: 83.33 at N = 3000 for
    VARX(12, 12, 0), m = 3, n = 4).
    """

    status: str
    reason: str = ""
    order: tuple[int, int, int] = (0, 0, 0)
    model: VARX | None = None
    fold_models: tuple[VARX, ...] = ()
    order_selection: pd.DataFrame | None = None
    validation: ValidationResult | None = None
    validation_flight: str | None = None
    validation_error: str = ""
    summary: str = ""

    @property
    def ok(self) -> bool:
        """True when the model was identified."""
        return self.status == "ok"

    def _attr(self, name: str) -> float:
        return math.nan if self.model is None else float(getattr(self.model, name))

    @property
    def n_params(self) -> int | None:
        """d = m (m na + n nb), the number of parameters."""
        return None if self.model is None else int(self.model.n_params_)

    @property
    def n_samples(self) -> int | None:
        """N, the samples before lag start-up (the N of SPP)."""
        return None if self.model is None else int(self.model.n_samples_)

    @property
    def spp(self) -> float:
        """Samples per parameter, N (m + n) / d."""
        return self._attr("spp_")

    @property
    def rss_sss(self) -> float:
        """RSS/SSS in %."""
        return self._attr("rss_sss_")

    @property
    def bic(self) -> float:
        """The paper's BIC, ln trace(Sigma) + d ln(N) / N."""
        return self._attr("bic_")

    @property
    def bic_det(self) -> float:
        """BIC with ln det(Sigma)."""
        return self._attr("bic_det_")

    @property
    def aic(self) -> float:
        """AIC."""
        return self._attr("aic_")

    def to_frame(self) -> pd.DataFrame:
        """One row: orders, d, N, SPP, RSS/SSS and the information criteria."""
        na, nb, nk = self.order
        return pd.DataFrame(
            [
                {
                    "orders": f"VARX({na}, {nb}, {nk})",
                    "parameters d": self.n_params,
                    "samples N": self.n_samples,
                    "SPP": self.spp,
                    "RSS/SSS %": self.rss_sss,
                    "BIC (trace)": self.bic,
                    "BIC (det)": self.bic_det,
                    "AIC": self.aic,
                }
            ]
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready facts (no arrays): status, orders, criteria, validation text."""
        out: dict[str, Any] = {"status": self.status}
        if self.reason:
            out["reason"] = self.reason
        if not self.ok:
            return out
        na, nb, nk = self.order
        out.update(
            orders={"na": na, "nb": nb, "nk": nk},
            rss_sss=self.rss_sss,
            spp=self.spp,
            bic=self.bic,
            bic_det=self.bic_det,
            aic=self.aic,
            n_params=self.n_params,
            n_samples=self.n_samples,
            summary=self.summary,
            validation_flight=self.validation_flight,
        )
        if self.validation_error:
            out["validation_error"] = self.validation_error
        sel, val = self.order_selection, self.validation
        out["order_table"] = None if sel is None else sel.table.to_dict(orient="records")
        out["validation"] = None if val is None else val.summary()
        return out


def identify(
    ds: DatasetSpec, flights: Sequence[Flight], folds: Sequence[Fold], clock: Clock
) -> HealthyModel:
    """Order selection once, coefficients per fold; validation on an unused healthy flight.

    Parameters
    ----------
    ds : DatasetSpec
        The dataset (its ``model`` settings).
    flights : sequence of Flight
        All flights of the dataset.
    folds : sequence of (train, test)
        Flight indices of each fold.
    clock : Clock
        Times the stages.

    Returns
    -------
    HealthyModel
        ``status = "failed"`` with the reason when identification raises an
        :class:`~flightdata.FDIError` (data too short for the orders, rank deficiency),
        so the model-free detectors still run.

    Notes
    -----
    Choice: with leave-one-flight-out the orders are selected once, on every healthy
    flight but the last (which validates the model); the coefficients are refitted in
    each fold without the held-out flight. The folds share the work
    (:meth:`sysid.VARX.fit_folds`: each healthy flight's regressor is factorised once),
    with the same estimates as a fresh fit per fold.
    """
    try:
        return _identify(ds, flights, folds, clock)
    except FDIError as exc:
        return HealthyModel("failed", f"identification failed: {exc}")


def _identify(ds: DatasetSpec, flights, folds, clock: Clock) -> HealthyModel:
    spec = ds.model
    healthy = [i for i in range(len(flights)) if flights[i].label == HEALTHY]
    train0 = [i for i in folds[0][0] if flights[i].label == HEALTHY]
    if len(folds) > 1:  # leave-one-out: selection on all healthy flights but the last
        train0 = healthy[:-1] or healthy
    held = [i for i in healthy if i not in train0]
    sel_flights = [flights[i] for i in train0]
    na, nb, nk = spec.na[0], spec.nb[0], spec.nk[0]
    selection = None
    if spec.searches:
        with clock.stage("identify: order selection"):
            selection = select_order(
                sel_flights,
                na=list(spec.na),
                nb=list(spec.nb),
                nk=list(spec.nk),
                criterion=spec.criterion,
                progress=False,
            )
        na, nb, nk = selection.order
    # every fold's model and the reference from one factorisation per healthy flight
    pos = {i: j for j, i in enumerate(healthy)}
    train = [[pos[i] for i in tr if i in pos] for tr, _test in folds]
    with clock.stage("identify: fit"):
        *models, ref = VARX(na, nb, nk).fit_folds(
            [flights[i] for i in healthy],
            train=[*train, [pos[i] for i in train0]],
            method=spec.method,
        )
    validation, error = None, ""
    if held:
        with clock.stage("identify: validation"):
            try:
                validation = validate(
                    ref, flights[held[0]], max_lag=spec.max_lag, alpha=spec.alpha
                )
            except FDIError as exc:
                error = str(exc)
    else:
        error = (
            "no healthy flight is left out of estimation, so the model is not validated "
            "on unseen data; add a healthy test flight"
        )
    return HealthyModel(
        "ok",
        order=(int(na), int(nb), int(nk)),
        model=ref,
        fold_models=tuple(models),
        order_selection=selection,
        validation=validation,
        validation_flight=flights[held[0]].name if held else None,
        validation_error=error,
        summary=ref.summary(),
    )
