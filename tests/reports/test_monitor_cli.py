"""reports.cli.monitor: ``--detector`` names come from detect.registry (its statistical
detectors) and build the registry's class; the old ``chi2-mean`` spelling is an alias.
(The end-to-end runs of ``fdi monitor`` are in tests/detect/test_monitor.py.)"""

from __future__ import annotations

import argparse

import pytest
from _assess_helpers import synth_flight

from detect import registry
from flightdata import ConfigError
from reports.cli import monitor
from sysid import VARX


def test_choices_are_the_registry_statistical_names_and_the_alias():
    statistical = {n for n, e in registry.DETECTORS.items() if e.kind == "statistical"}
    assert set(monitor.choices()) == statistical | {"chi2-mean"}
    assert monitor.choices() == sorted(monitor.choices())


def _args(**over) -> argparse.Namespace:
    base = dict(alpha=0.01, beta=0.02, k=3.0, arl0=500.0, window=2.0, step=1.0)
    return argparse.Namespace(**{**base, **over})


@pytest.mark.parametrize("name", ["chi2", "chi2-mean", "chi2_mean", "sprt", "cusum", "kalman"])
def test_built_detector_is_the_registry_class_with_the_options(name):
    model = VARX(1, 1).fit(synth_flight(0))
    det = monitor.build_detector(name, model, _args(), empirical=True)
    entry = registry.get(monitor.ALIASES.get(name, name))
    assert type(det) is entry.cls
    params = det.get_params()
    assert params["model"] is model
    assert params["threshold"] == "empirical"
    assert (params["window_s"], params["step_s"]) == (2.0, 1.0)
    for option, value in (("alpha", 0.01), ("beta", 0.02), ("k", 3.0), ("arl0", 500.0)):
        if option in params:
            assert params[option] == value
    if name in ("chi2-mean", "chi2_mean"):
        assert params["mode"] == "mean"
    elif name == "chi2":
        assert params["mode"] == "nis"


def test_a_learned_detector_is_refused():
    with pytest.raises(ConfigError, match="--detector must be one of"):
        monitor.build_detector("tsnn", None, _args(), empirical=False)
