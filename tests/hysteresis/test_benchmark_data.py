"""The Bouc-Wen benchmark (Noël and Schoukens 2016): reproduction and identification.

The model with its true parameters reproduces the benchmark's noiseless test outputs,
and the identified grey box beats the published black-box models.

Oracle: the benchmark's own test data. The multisine pair is copied into
``tests/data/bouc_wen_multisine.npz`` (from ``../shared/data/bouc-wen-benchmark``:
``uval_multisine.mat``, ``yval_multisine.mat``); the sine sweep is read from that folder
(or ``$SUSPOPT_BOUC_WEN_DATA``) and its test skips without it.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location(
    "bouc_wen_benchmark", ROOT / "studies" / "bouc_wen_benchmark.py"
)
study = importlib.util.module_from_spec(spec)
spec.loader.exec_module(study)


def test_true_parameters_reproduce_the_multisine_test_output():
    data = np.load(ROOT / "tests" / "data" / "bouc_wen_multisine.npz")
    u, y = data["uval_multisine"], data["yval_multisine"]
    assert u.size == y.size == 8192
    sim = study.response(study.benchmark_model(study.TRUE), study.periodic_record(u, study.UP))
    assert study.e_rms(sim, y) < 1e-6  # the target; the README says "near 1e-7"
    assert study.e_rms(sim, y) < 3e-7  # what it gives (2.3e-7 m)
    assert np.std(y) == pytest.approx(6.669e-4, rel=1e-3)  # README: RMS 6.669e-4 m


def test_true_parameters_reproduce_the_sine_sweep_test_output():
    data, reason = study.load_test_data()
    if data is None:
        pytest.skip(reason)
    u, y = data["uval_sinesweep"], data["yval_sinesweep"]
    sim = study.response(study.benchmark_model(study.TRUE), study.transient_record(u, study.UP))
    assert study.e_rms(sim, y) < 1e-5  # the target (it gives 2.6e-6 m)


def test_missing_data_is_reported(monkeypatch, tmp_path):
    monkeypatch.setenv("SUSPOPT_BOUC_WEN_DATA", str(tmp_path))
    data, reason = study.load_test_data()
    assert data is None and str(tmp_path) in reason and "uval_multisine.mat" in reason


def test_identified_grey_box_beats_published_results():
    """The grey box's multisine e_RMS is an order of magnitude below PNLSS's 1.87e-5 m.

    Estimation data made as the benchmark prescribes, never from the test files.
    """
    res = study.run(quick=True)
    fit = res["ident"]["fit"]
    for k, v in study.TRUE.items():
        assert fit.params[k] == pytest.approx(v, rel=0.02), k
    e_ms = res["tests"]["multisine"]["e_rms_identified"]
    assert e_ms < study.PUBLISHED["PNLSS"] / 10
    assert res["tests"]["sinesweep"]["e_rms_identified"] < 1e-5
