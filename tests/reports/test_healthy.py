"""reports.assessment.healthy: the healthy-model stage as a frozen result; "samples N" and
SPP use the same N (DESIGN.md: SPP = N (m + n) / d)."""

from __future__ import annotations

import dataclasses

import pytest
from _assess_helpers import tiny_assessment


def test_samples_n_is_the_n_of_spp():
    mdl = tiny_assessment().datasets[0].model
    assert mdl.ok and mdl.order == (1, 1, 0)
    m, n = 3, 4
    d = m * (m * 1 + n * 1)  # d = m (m na + n nb) = 21
    assert mdl.n_params == d
    # two healthy 12 s flights at 50 Hz select the orders: N = 2 x 600 samples
    assert mdl.n_samples == 1200
    assert mdl.spp == pytest.approx(mdl.n_samples * (m + n) / d)
    row = mdl.to_frame().iloc[0]
    assert row["samples N"] == mdl.n_samples and row["SPP"] == pytest.approx(400.0)
    assert mdl.to_dict()["n_samples"] == 1200


def test_healthy_model_is_frozen_and_validated_on_an_unused_flight():
    ds = tiny_assessment().datasets[0]
    mdl = ds.model
    with pytest.raises(dataclasses.FrozenInstanceError):
        mdl.status = "failed"
    assert len(mdl.fold_models) == len(ds.folds)
    assert mdl.validation is not None and mdl.validation_flight == "healthy-2"
    assert mdl.to_dict()["validation"] == mdl.validation.summary()


def test_fold_models_equal_a_fresh_fit_per_fold():
    """The folds share one factorisation per flight (VARX.fit_folds); each fold's model
    must equal VARX.fit on that fold's healthy training flights, and the reference model
    the fit on the order-selection flights (all healthy but the last), to 1e-10."""
    import numpy as np

    from sysid import VARX

    ds = tiny_assessment().datasets[0]
    mdl = ds.model
    flights = ds.flights
    for (train, _test), got in zip(ds.folds, mdl.fold_models):
        tr = [flights[i] for i in train if flights[i].label == "healthy"]
        want = VARX(*mdl.order).fit(tr)
        for attr in ("A_", "B_", "sigma_"):
            np.testing.assert_allclose(getattr(got, attr), getattr(want, attr), atol=1e-10)
        assert got.n_samples_ == want.n_samples_
    ref = VARX(*mdl.order).fit([f for f in flights if f.label == "healthy"][:-1])
    np.testing.assert_allclose(mdl.model.A_, ref.A_, atol=1e-10)
    assert mdl.bic == pytest.approx(ref.bic_, abs=1e-10)
