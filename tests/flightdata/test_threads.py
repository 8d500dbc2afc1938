"""flightdata._threads: the one thread policy (issue 18): BLAS/OpenMP pools and torch limited
inside thread_limits, FDI_THREADS overrides, n_jobs resolved and checked."""

from __future__ import annotations

import os

import pytest
from threadpoolctl import threadpool_info

from flightdata import ConfigError
from flightdata._threads import resolve_jobs, thread_limits, threads


def _blas_threads() -> set[int]:
    return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}


def test_limits_blas_and_torch_and_restores_torch():
    import torch

    torch.set_num_threads(2)
    try:
        with thread_limits(1) as n:
            assert n == 1
            assert _blas_threads() == {1}
            assert torch.get_num_threads() == 1
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(1)


def test_fdi_threads_overrides(monkeypatch):
    monkeypatch.setenv("FDI_THREADS", "2")
    assert threads() == 2 and threads(3) == 3
    with thread_limits() as n:
        assert n == 2 and _blas_threads() <= {2}
    monkeypatch.delenv("FDI_THREADS")
    assert threads() == 1


@pytest.mark.parametrize("raw", ["two", "0", "-1", "1.5"])
def test_bad_fdi_threads_is_a_config_error(monkeypatch, raw):
    monkeypatch.setenv("FDI_THREADS", raw)
    with pytest.raises(ConfigError, match="FDI_THREADS"):
        threads()


def test_resolve_jobs():
    assert resolve_jobs(None) == 1 and resolve_jobs(3) == 3
    assert resolve_jobs(-1) == len(os.sched_getaffinity(0))
    for bad in (0, -2, 1.0, True, "2"):
        with pytest.raises(ConfigError, match="n_jobs must be"):
            resolve_jobs(bad)
