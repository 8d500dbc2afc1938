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
