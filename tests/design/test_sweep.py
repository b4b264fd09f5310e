"""Sweeps through executors: process pool, threads, Dask; CasADi map batches; CSV out."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from suspopt import design
from suspopt.models import dampers, quarter_car

from .oracle import batch_unweighted, quarter_car_rms

CAR = {"ms": 250.0, "mu": 35.0, "ks": 16e3, "kt": 160e3}
GRID = {"ks": [12e3, 20e3, 30e3], "cs": [500.0, 1500.0, 4000.0]}


def car():
    return quarter_car(**CAR, damper=dampers.Linear(c=1500.0))


def travel(design_):
    """A module-level (picklable) design function: RMS travel by the independent formula."""
    if design_["cs"] <= 0:
        raise ValueError("cs must be > 0")
    r = quarter_car_rms(CAR["ms"], CAR["mu"], design_["ks"], design_["cs"], CAR["kt"])
    return {"travel": r["susp_defl"]}


def test_batch_by_casadi_map_equals_the_independent_formula():
    ev = design.Evaluation(car(), ["body_acc", "body_acc_w", "susp_defl"])
    designs = design.grid_designs(GRID)
    tab = ev.batch(designs)
    ks = np.array([d["ks"] for d in designs])
    cs = np.array([d["cs"] for d in designs])
    acc, defl = batch_unweighted(CAR["ms"], CAR["mu"], ks, cs, CAR["kt"])
    np.testing.assert_allclose(tab["body_acc"], acc, rtol=1e-8)
    np.testing.assert_allclose(tab["susp_defl"], defl, rtol=1e-8)
    w = [
        quarter_car_rms(CAR["ms"], CAR["mu"], k, c, CAR["kt"], weighted=True)["body_acc"]
        for k, c in zip(ks, cs, strict=True)
    ]
    np.testing.assert_allclose(tab["body_acc_w"], w, rtol=1e-8)
    # an undamped (unstable-in-covariance) design is NaN, never a finite number
    assert np.isnan(ev.batch([{"cs": 0.0}])["susp_defl"][0])


def test_default_process_pool_keeps_order_and_writes_csv(tmp_path, capsys):
    ev = design.Evaluation(car(), ["body_acc_w", "tyre_force/static"])
    res = design.sweep(ev, GRID, chunksize=2)
    assert res.columns == ("ks", "cs", "body_acc_w", "tyre_force/static", "error")
    assert len(res) == 9
    ref = ev.batch(design.grid_designs(GRID))
    np.testing.assert_array_equal(res["body_acc_w"], ref["body_acc_w"])
    assert "sweep" in capsys.readouterr().err  # the tqdm bar
    path = res.to_csv(tmp_path / "sweep.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == "ks,cs,body_acc_w,tyre_force/static,error" and len(lines) == 10
    assert float(lines[1].split(",")[2]) == ref["body_acc_w"][0]


def test_function_sweep_in_threads_records_errors():
    designs = [{"ks": 16e3, "cs": 1500.0}, {"ks": 16e3, "cs": -1.0}]
    with ThreadPoolExecutor(2) as ex:
        res = design.sweep(travel, designs, ex, progress=False)
    assert res["travel"][0] == pytest.approx(
        quarter_car_rms(250.0, 35.0, 16e3, 1500.0, 160e3)["susp_defl"], rel=1e-12
    )
    assert np.isnan(res["travel"][1]) and "cs must be > 0" in res["error"][1]
    assert res["error"][0] == ""


def test_scatter_is_reproducible_and_scatters_only_what_is_asked():
    a = design.scatter({"ks": 16e3, "cs": 1500.0}, {"cs": 0.1}, 200, seed=4)
    b = design.scatter({"ks": 16e3, "cs": 1500.0}, {"cs": 0.1}, 200, seed=4)
    assert a == b
    cs = np.array([d["cs"] for d in a])
    assert {d["ks"] for d in a} == {16e3}
    assert cs.std() / 1500.0 == pytest.approx(0.1, rel=0.15)


@pytest.mark.slow
def test_dask_local_cluster_executor():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with distributed.Client(cluster) as client:
            ev = design.Evaluation(car(), ["susp_defl"])
            res = design.sweep(ev, GRID, client.get_executor(), progress=False)
    np.testing.assert_array_equal(
        res["susp_defl"], ev.batch(design.grid_designs(GRID))["susp_defl"]
    )


def test_sweep_bad_input():
    ev = design.Evaluation(car(), ["susp_defl"])
    with pytest.raises(ValueError, match="no designs"):
        design.sweep(ev, [], progress=False)
    with pytest.raises(TypeError, match="executor must be a concurrent.futures.Executor"):
        design.sweep(ev, GRID, executor="local", progress=False)
    with pytest.raises(ValueError, match="chunksize must be an integer >= 1"):
        design.sweep(ev, GRID, ThreadPoolExecutor(1), chunksize=0, progress=False)
    with pytest.raises(ValueError, match="unknown parameter 'kss'"):
        ev.batch([{"kss": 1.0}])
    with pytest.raises(ValueError, match="quantities must be a non-empty list"):
        design.Evaluation(car(), "susp_defl")
