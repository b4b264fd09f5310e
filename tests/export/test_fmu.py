"""suspopt.export.fmu: the FMU is valid FMI 2.0 (FMPy) and runs as suspopt.simulate does.

Every FMU is built once per module (fixtures). The reference of every run is
``suspopt.simulate(method="rk4")`` with the same substeps, driven with the same samples;
the FMU is driven by hand (``FMU2Slave``), each road input's derivative set to its slope
to the next sample (linear in between, as ``simulate`` takes it).
"""

from __future__ import annotations

import ctypes
import math
import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import suspopt
from suspopt import export
from suspopt.errors import SuspoptError, SuspoptWarning
from suspopt.export.fmi2 import base_unit
from suspopt.models import dampers, full_car, presets, quarter_car, single_dof
from suspopt.models.semiactive import SemiActive

from .fmi import FMICallException, Slave, road, zoh_commands
from .native import cc, sanitizers_work

fmpy = pytest.importorskip("fmpy")
from fmpy.validation import validate_fmu  # noqa: E402

DT = 1e-3
ERROR, WARNING = 3, 1


def _quarter():
    return quarter_car(
        **presets.QUARTER_CAR, damper=dampers.Asymmetric(c_bump=1000.0, c_rebound=3000.0)
    )


def _full():
    return full_car(
        **presets.MIDSIZE_CAR,
        k_arb1=15e3,
        dampers={
            "FL": dampers.Asymmetric(c_bump=1200.0, c_rebound=2500.0),
            "FR": dampers.Asymmetric(c_bump=1200.0, c_rebound=2500.0),
            "RL": dampers.Maxwell(c=1500.0, k=3e5),
            "RR": dampers.Linear(c=1500.0),
        },
    )


def _semi():
    return quarter_car(
        **presets.QUARTER_CAR, damper=SemiActive(c_min=300.0, c_max=4000.0, tau=0.01)
    )


#: name -> (model, substeps)
CASES = {"quarter": (_quarter, 2), "full": (_full, 1), "semi": (_semi, 1)}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """name -> (model, substeps, FMU path), each FMU written once."""
    folder = tmp_path_factory.mktemp("fmus")
    out = {}
    for name, (make, substeps) in CASES.items():
        model = make()
        out[name] = (
            model,
            substeps,
            export.fmu(model, folder / f"{name}.fmu", dt=DT, substeps=substeps),
        )
    return out


def _inputs(model, t):
    w = road(model.disturbance_names, t)
    u = zoh_commands(model.input_names, t, 300.0, 4000.0)
    W = np.array([w[n] for n in model.disturbance_names])
    U = np.array([u[n] for n in model.input_names]).reshape(model.nu, t.size)
    return w, u, W, U


def _fmu_run(path, model, t, W, U, *, params=None, x0=None, stride=1):
    s = Slave(path)
    try:
        s.start(params=params, x0=x0)
        return s.run(
            t, W, U, model.disturbance_names, model.input_names, model.output_names, stride
        )
    finally:
        s.close()


def _relative_error(Y, Yref):
    scale = np.maximum(np.max(np.abs(Yref), axis=1), 1e-300)
    return np.max(np.abs(Y - Yref), axis=1) / scale


# ------------------------------------------------------------------ valid FMI 2.0
@pytest.mark.parametrize("name", sorted(CASES))
def test_fmpy_finds_no_problem(built, name):
    assert validate_fmu(str(built[name][2])) == []


@pytest.mark.parametrize("name", sorted(CASES))
def test_variables_parameters_and_units(built, name):
    model, substeps, path = built[name]
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        root = ET.fromstring(z.read("modelDescription.xml"))
    ident = path.stem
    assert {
        "modelDescription.xml",
        f"binaries/linux64/{ident}.so",
        "sources/model.c",
        "sources/fmu.c",
        "sources/fmu_config.h",
        "sources/fmi2Functions.h",
        "documentation/licenses/fmi2_headers.txt",
    } <= names
    assert float(root.find("DefaultExperiment").get("stepSize")) == DT
    cs = root.find("CoSimulation")
    assert cs.get("modelIdentifier") == ident and cs.get("canInterpolateInputs") == "true"
    svs = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    order = [sv.get("name") for sv in root.find("ModelVariables")]
    assert order == [
        *model.input_names,
        *model.disturbance_names,
        *model.output_names,
        *model.state_names,
        *[f"der({n})" for n in model.state_names],
        *model.param_names,
    ]
    assert [int(svs[n].get("valueReference")) for n in order] == list(range(len(order)))
    for n in model.state_names:  # der(x) names its state by 1-based index
        assert int(svs[f"der({n})"].find("Real").get("derivative")) == order.index(n) + 1
    me = root.find("ModelExchange")
    assert me.get("modelIdentifier") == ident
    derivatives = [int(u.get("index")) for u in root.find("ModelStructure/Derivatives")]
    assert derivatives == [order.index(f"der({n})") + 1 for n in model.state_names]
    for n in model.output_names:
        assert svs[n].get("causality") == "output"
    for n in (*model.input_names, *model.disturbance_names):
        assert svs[n].get("causality") == "input"
    for n in model.state_names:
        assert svs[n].get("causality") == "local" and svs[n].get("initial") == "exact"
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    for n in model.param_names:
        info, real = model.param_info[n], svs[n].find("Real")
        assert svs[n].get("causality") == "parameter" and svs[n].get("variability") == "tunable"
        assert float(real.get("start")) == model.params[n]
        assert real.get("unit", "") == info.unit and (not info.unit or info.unit in units)
        assert info.doc in svs[n].get("description")
        admitted_bound = not info.strict and info.lower > -math.inf
        assert (real.get("min") is not None) == admitted_bound
    # base units written by hand: N s/m = kg s^-1, N/m = kg s^-2
    base = {u.get("name"): u.find("BaseUnit") for u in root.find("UnitDefinitions")}
    assert dict(base["N s/m"].attrib) == {"kg": "1", "s": "-1"}
    assert dict(base["N/m"].attrib) == {"kg": "1", "s": "-2"}
    if name == "full":
        assert dict(base["kg m²"].attrib) == {"kg": "1", "m": "2"}


# ------------------------------------------------------------------ the same numbers
@pytest.mark.parametrize("name", sorted(CASES))
def test_fmu_equals_simulate_at_the_samples(built, name):
    model, substeps, path = built[name]
    t = np.arange(401) * DT
    w, u, W, U = _inputs(model, t)
    ref = suspopt.simulate(model, t, w=w, u=u or None, method="rk4", substeps=substeps)
    Y = _fmu_run(path, model, t, W, U)
    assert np.all(_relative_error(Y, ref.y) < 1e-8), dict(
        zip(model.output_names, _relative_error(Y, ref.y), strict=True)
    )
    # the run is not trivial: every body and wheel moves, the nonlinear laws switch
    assert np.ptp(ref["body_acc"]) > 0.1
    vel = ref.y[[i for i, n in enumerate(model.output_names) if n.startswith("damper_vel")]]
    assert np.all(vel.max(axis=1) > 0) and np.all(vel.min(axis=1) < 0)


def test_parameters_and_initial_state_set_through_fmpy(built):
    model, substeps, path = built["quarter"]
    t = np.arange(301) * DT
    w, _, W, U = _inputs(model, t)
    params = {"ks": 22e3, "c_rebound": 1800.0, "kt": 180e3}
    x0 = {"zs": 0.01, "zu_dot": -0.05}
    ref = suspopt.simulate(model, t, w=w, params=params, x0=x0, method="rk4", substeps=substeps)
    default = suspopt.simulate(model, t, w=w, x0=x0, method="rk4", substeps=substeps)
    Y = _fmu_run(path, model, t, W, U, params=params, x0=x0)
    assert np.all(_relative_error(Y, ref.y) < 1e-8)
    assert np.max(_relative_error(default.y, ref.y)) > 1e-2  # the parameters matter


def test_a_parameter_tuned_between_steps(built):
    """ks changed at t = 0.15 s: the rest of the run is simulate from that state with it."""
    model, substeps, path = built["quarter"]
    t = np.arange(301) * DT
    w, _, W, _ = _inputs(model, t)
    mid = 150
    first = suspopt.simulate(
        model,
        t[: mid + 1],
        w={k: v[: mid + 1] for k, v in w.items()},
        method="rk4",
        substeps=substeps,
    )
    second = suspopt.simulate(
        model,
        t[mid:] - t[mid],
        w={k: v[mid:] for k, v in w.items()},
        x0=first.x[:, -1],
        params={"ks": 25e3},
        method="rk4",
        substeps=substeps,
    )
    s = Slave(path)
    try:
        s.start()
        names = model.disturbance_names
        Y1 = s.run(t[: mid + 1], W[:, : mid + 1], W[:0], names, (), model.output_names)
        # run() ended at t[mid] with the inputs set there; now the new stiffness
        s.set({"ks": 25e3})
        w_vr = [s.vr[n] for n in names]
        Y2 = np.empty((model.ny, t.size - mid))
        for j, k in enumerate(range(mid, t.size)):
            s.set(dict(zip(names, W[:, k], strict=True)))
            if k + 1 < t.size:
                s.slave.setRealInputDerivatives(
                    w_vr, [1] * len(w_vr), list((W[:, k + 1] - W[:, k]) / DT)
                )
            Y2[:, j] = s.get(model.output_names)
            if k + 1 < t.size:
                s.slave.doStep(t[k], DT)
    finally:
        s.close()
    assert np.all(_relative_error(Y1, first.y) < 1e-8)
    assert np.all(_relative_error(Y2, second.y) < 1e-8)


def test_a_step_of_two_dt_takes_two_steps(built):
    """doStep(2 dt) = two steps of dt with the road linear over both (simulate on the dt
    grid with the midpoint samples of that line)."""
    model, substeps, path = built["quarter"]
    t = np.arange(201) * DT
    _, _, W, U = _inputs(model, t)
    W_lin = W.copy()
    W_lin[:, 1::2] = 0.5 * (W[:, :-1:2] + W[:, 2::2])
    w = dict(zip(model.disturbance_names, W_lin, strict=True))
    ref = suspopt.simulate(model, t, w=w, method="rk4", substeps=substeps)
    Y = _fmu_run(path, model, t, W, U, stride=2)
    assert np.all(_relative_error(Y, ref.y[:, ::2]) < 1e-8)


# ------------------------------------------------------------------ refusals
def test_a_parameter_outside_its_range_is_refused(built):
    model, _, path = built["quarter"]
    s = Slave(path)
    try:
        s.start()
        for bad in (-1.0, 0.0, math.nan, math.inf):
            with pytest.raises(FMICallException) as info:
                s.set({"ks": bad})
            assert info.value.status == ERROR
            status, message = s.log[-1]
            assert status == ERROR and "ks = " in message and "> 0 [N/m]" in message, message
        assert s.get(["ks"])[0] == model.params["ks"]  # unchanged
        # a refused call changes nothing, not even the values before the bad one
        with pytest.raises(FMICallException):
            s.set({"ms": 300.0, "c_bump": -1e-9})
        assert s.get(["ms", "c_bump"]).tolist() == [model.params["ms"], model.params["c_bump"]]
        assert ">= 0 [N s/m]" in s.log[-1][1]
        s.set({"c_bump": 0.0})  # the bound is admitted (strict=True)
        assert s.get(["c_bump"])[0] == 0.0
    finally:
        s.close()


def test_a_wrong_step_or_time_is_an_error(built):
    s = Slave(built["quarter"][2])
    try:
        s.start()
        for h in (1.5 * DT, 0.5 * DT, 0.0, -DT):
            with pytest.raises(FMICallException) as info:
                s.slave.doStep(0.0, h)
            assert info.value.status == ERROR
            assert "whole multiple" in s.log[-1][1] and "0.001" in s.log[-1][1]
        with pytest.raises(FMICallException):
            s.slave.doStep(1.0, DT)
        assert "is not the FMU's time" in s.log[-1][1]
        s.slave.doStep(0.0, DT)  # still usable: the refused calls changed nothing
        assert s.slave.getRealStatus(2) == pytest.approx(DT)  # fmi2LastSuccessfulTime
    finally:
        s.close()


def test_a_non_finite_state_is_an_error_until_reset(built):
    model, _, path = built["quarter"]
    s = Slave(path)
    try:
        s.start()
        with pytest.raises(FMICallException):
            s.set({"zr": math.nan})
        s.set({"zr": 1e306})  # finite, but the tyre force overflows
        with pytest.raises(FMICallException) as info:
            s.slave.doStep(0.0, DT)
        assert info.value.status == ERROR
        assert "became non-finite" in s.log[-1][1] and "t = 0 s" in s.log[-1][1]
        assert np.all(np.isfinite(s.get(model.state_names)))  # the last finite state
        with pytest.raises(FMICallException):
            s.slave.doStep(0.0, DT)
        assert "error state" in s.log[-1][1]
        s.slave.reset()
        s.start()
        s.slave.doStep(0.0, DT)
        assert s.get(model.state_names).tolist() == [0.0] * model.nx
    finally:
        s.close()


def test_states_outputs_and_command_derivatives(built):
    model, _, path = built["semi"]
    s = Slave(path)
    try:
        s.start()
        with pytest.raises(FMICallException):
            s.set({"zs": 0.01})  # the initial state is set before exitInitializationMode
        with pytest.raises(FMICallException):
            s.set({"body_acc": 1.0})
        s.slave.setRealInputDerivatives([s.vr["u"]], [1], [0.0])
        s.slave.setRealInputDerivatives([s.vr["u"]], [1], [5.0])  # ignored with a warning
        assert s.log[-1][0] == WARNING and "held over each step" in s.log[-1][1]
        with pytest.raises(FMICallException):
            s.slave.setRealInputDerivatives([s.vr["zr"]], [2], [1.0])
    finally:
        s.close()


def test_fmpy_simulate_fmu_runs_it(built):
    """FMPy's own master, its start values setting a road step and a stiffness: the step
    response of simulate (the inputs are constant, so holding them is exact)."""
    model, substeps, path = built["quarter"]
    t = np.arange(401) * DT
    res = fmpy.simulate_fmu(
        str(path),
        start_time=0.0,
        stop_time=t[-1],
        output_interval=DT,
        start_values={"zr": 0.01, "ks": 20e3},
        validate=True,
    )
    ref = suspopt.simulate(
        model,
        t,
        w={"zr": 0.01, "zr_dot": 0.0},
        params={"ks": 20e3},
        method="rk4",
        substeps=substeps,
    )
    assert np.allclose(res["time"], t, rtol=0, atol=1e-12)
    Y = np.array([res[n] for n in model.output_names])
    assert np.all(_relative_error(Y, ref.y) < 1e-8)
    assert np.ptp(ref["body_pos"]) > 0.009
    with pytest.raises(FMICallException, match="fmi2DoStep failed with status 3"):
        fmpy.simulate_fmu(str(path), stop_time=0.01, output_interval=1.5 * DT)


# ------------------------------------------------------------------ model exchange
@pytest.mark.parametrize("name", sorted(CASES))
def test_model_exchange_derivatives_are_the_models(built, name):
    """At random states and inputs, fmi2GetDerivatives and der(x) are model.ode
    (CasADi's virtual machine); the outputs are model.out."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    model, _, path = built[name]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    me = FMU2Model(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.modelExchange.modelIdentifier,
        instanceName="me",
    )
    me.instantiate()
    try:
        me.setupExperiment(startTime=0.0)
        me.enterInitializationMode()
        me.exitInitializationMode()
        me.newDiscreteStates()
        me.enterContinuousTimeMode()
        rng = np.random.default_rng(7)
        p = model.param_values()
        dx = (ctypes.c_double * model.nx)()
        inputs = [vr[n] for n in (*model.input_names, *model.disturbance_names)]
        for _ in range(5):
            x = rng.normal(scale=0.05, size=model.nx)
            u = rng.uniform(300.0, 4000.0, size=model.nu)
            w = rng.normal(scale=0.05, size=model.nw)
            me.setTime(0.1)
            me.setContinuousStates((ctypes.c_double * model.nx)(*x), model.nx)
            if inputs:
                me.setReal(inputs, [*u, *w])
            me.getDerivatives(dx, model.nx)
            ref = np.array(model.ode(x, u, w, p)).ravel()
            assert np.allclose(np.array(dx), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
            der = me.getReal([vr[f"der({n})"] for n in model.state_names])
            assert np.allclose(der, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
            y = me.getReal([vr[n] for n in model.output_names])
            yref = np.array(model.out(x, u, w, p)).ravel()
            assert np.allclose(y, yref, rtol=1e-12, atol=1e-12 * np.abs(yref).max())
        do_step = me.dll.fmi2DoStep  # a co-simulation function: FMU2Model has no wrapper
        do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        do_step.restype = ctypes.c_int
        assert do_step(me.component, 0.0, DT, 1) == ERROR
        with pytest.raises(FMICallException):
            me.setContinuousStates((ctypes.c_double * model.nx)(*([math.nan] * model.nx)), model.nx)
    finally:
        me.freeInstance()


def test_model_exchange_under_fmpys_cvode(car, tmp_path):
    """FMPy's CVode on the FMU's right-hand side: the linear car's step response as
    simulate's exact discretisation gives it."""
    path = export.fmu(car, tmp_path / "car.fmu", dt=DT)
    t = np.arange(301) * DT
    res = fmpy.simulate_fmu(
        str(path),
        fmi_type="ModelExchange",
        stop_time=t[-1],
        output_interval=DT,
        relative_tolerance=1e-10,
        start_values={"zr": 0.01, "cs": 1200.0},
    )
    ref = suspopt.simulate(
        car, t, w={"zr": 0.01, "zr_dot": 0.0}, params={"cs": 1200.0}, method="exact"
    )
    assert np.allclose(res["time"], t, rtol=0, atol=1e-12)
    Y = np.array([res[n] for n in car.output_names])
    assert np.all(_relative_error(Y, ref.y) < 1e-6)


# ------------------------------------------------------------------ the C
def _sources(path: Path, folder: Path) -> Path:
    with zipfile.ZipFile(path) as z:
        for n in z.namelist():
            if n.startswith("sources/"):
                z.extract(n, folder)
    return folder / "sources"


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_sources_build_with_every_warning_an_error(built, name, tmp_path):
    src = _sources(built[name][2], tmp_path)
    for unit in ("model.c", "fmu.c"):
        done = subprocess.run(
            [
                cc(),
                "-std=c99",
                "-Wall",
                "-Wextra",
                "-Werror",
                "-pedantic",
                "-I",
                str(src),
                "-c",
                str(src / unit),
                "-o",
                str(tmp_path / (unit + ".o")),
            ],
            capture_output=True,
            text=True,
        )
        assert done.returncode == 0 and done.stderr == "", done.stderr


HARNESS = r"""
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "fmu_config.h"

static int errors = 0;
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list ap;
    (void)env; (void)category;
    if (status == fmi2Error) ++errors;
    va_start(ap, message);
    fprintf(stderr, "[%s] ", name);
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static double road(int i, double t) {  /* elevation or rate of wheel input i */
    const double s = 2.0 * 3.14159265358979323846 * 2.0;
    return strncmp(fmu_names[FMU_NU + i], "zr_dot", 6) == 0 ? 0.01 * s * cos(s * t)
                                                             : 0.01 * sin(s * t);
}

int main(void) {
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference vr[FMU_NU + FMU_NW + FMU_NY + 2 * FMU_NX + FMU_NP];
    double value[FMU_NU + FMU_NW + FMU_NY + 2 * FMU_NX + FMU_NP], d[FMU_NW + 1];
    fmi2Integer order[FMU_NW + 1];
    const int nv = FMU_NU + FMU_NW + FMU_NY + 2 * FMU_NX + FMU_NP, steps = 300;
    fmi2Component c;
    int i, k, round;
    if (fmi2Instantiate("bad", (fmi2Type)7, FMU_GUID, "", &cb, 0, 0) != NULL) return 10;
    if (fmi2Instantiate("guid", fmi2CoSimulation, "{0}", "", &cb, 0, 0) != NULL) return 11;
    c = fmi2Instantiate("harness", fmi2CoSimulation, FMU_GUID, "", &cb, 0, 1);
    if (c == NULL) return 12;
    for (round = 0; round < 2; ++round) {  /* the second after fmi2Reset */
        if (fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) != fmi2OK) return 13;
        if (fmi2EnterInitializationMode(c) != fmi2OK) return 14;
        if (fmi2ExitInitializationMode(c) != fmi2OK) return 15;
        vr[0] = FMU_NU + FMU_NW + FMU_NY + 2 * FMU_NX; value[0] = -1.0;
        if (fmi2SetReal(c, vr, 1, value) != fmi2Error) return 16;
        if (fmi2DoStep(c, 0.0, 1.5 * FMU_DT, 1) != fmi2Error) return 17;
        if (fmi2GetInteger(c, vr, 1, order) != fmi2Error) return 18;
        for (k = 0; k < steps; ++k) {
            double t = k * FMU_DT;
            for (i = 0; i < FMU_NW; ++i) {
                vr[i] = FMU_NU + i;
                value[i] = road(i, t);
                d[i] = (road(i, t + FMU_DT) - value[i]) / FMU_DT;
                order[i] = 1;
            }
            if (fmi2SetReal(c, vr, FMU_NW, value) != fmi2OK) return 19;
            if (fmi2SetRealInputDerivatives(c, vr, FMU_NW, order, d) != fmi2OK) return 20;
            if (fmi2DoStep(c, t, FMU_DT, 1) != fmi2OK) return 21;
        }
        for (i = 0; i < nv; ++i) vr[i] = (fmi2ValueReference)i;
        if (fmi2GetReal(c, vr, (size_t)nv, value) != fmi2OK) return 22;
        /* value now holds u, w, y, x, der(x), p at t = 0.3 s */
        if (round == 0) {
            for (i = 0; i < FMU_NY; ++i) printf("%.17g\n", value[FMU_NU + FMU_NW + i]);
            if (fmi2Terminate(c) != fmi2OK) return 23;
            if (fmi2Reset(c) != fmi2OK) return 24;
        }
    }
    fmi2FreeInstance(c);
    /* model exchange: the derivatives at the state the co-simulation ended in */
    c = fmi2Instantiate("me", fmi2ModelExchange, FMU_GUID, "", &cb, 0, 0);
    if (c == NULL) return 25;
    if (fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) != fmi2OK) return 26;
    if (fmi2EnterInitializationMode(c) != fmi2OK) return 27;
    if (fmi2ExitInitializationMode(c) != fmi2OK) return 28;
    if (fmi2EnterContinuousTimeMode(c) != fmi2OK) return 29;
    if (fmi2SetTime(c, 0.3) != fmi2OK) return 31;
    if (fmi2SetContinuousStates(c, value + FMU_NU + FMU_NW + FMU_NY, FMU_NX) != fmi2OK) return 32;
    for (i = 0; i < FMU_NW; ++i) {
        vr[i] = FMU_NU + i;
        d[i] = road(i, 0.3);
    }
    if (fmi2SetReal(c, vr, FMU_NW, d) != fmi2OK) return 33;
    if (fmi2GetDerivatives(c, value, FMU_NX) != fmi2OK) return 34;
    for (i = 0; i < FMU_NX; ++i) printf("%.17g\n", value[i]);
    if (fmi2DoStep(c, 0.3, FMU_DT, 1) != fmi2Error) return 35;
    if (fmi2GetDerivatives(c, value, FMU_NX + 1) != fmi2Error) return 36;
    fmi2FreeInstance(c);
    /* 2 refused instantiations, 3 refusals per round, 2 model-exchange refusals */
    return errors == 10 ? 0 : 30;
}
"""


def test_a_sanitizer_build_runs_clean_and_agrees(built, tmp_path):
    if cc() is None or not sanitizers_work(tmp_path):
        pytest.skip("the C compiler has no address/undefined sanitizer runtime")
    model, substeps, path = built["quarter"]
    src = _sources(path, tmp_path)
    (src / "harness.c").write_text(HARNESS)
    exe = tmp_path / "harness"
    subprocess.run(
        [
            cc(),
            "-std=c99",
            "-g",
            "-O1",
            "-fno-omit-frame-pointer",
            "-fsanitize=address,undefined",
            "-fno-sanitize-recover=all",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-I",
            str(src),
            str(src / "harness.c"),
            str(src / "model.c"),
            str(src / "fmu.c"),
            "-lm",
            "-o",
            str(exe),
        ],
        check=True,
        capture_output=True,
    )
    env = {
        **os.environ,
        "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
        "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1",
    }
    done = subprocess.run([str(exe)], capture_output=True, text=True, env=env, timeout=120)
    report = [ln for ln in done.stderr.splitlines() if "Sanitizer" in ln or "runtime error" in ln]
    assert done.returncode == 0 and report == [], done.stderr[-3000:]
    assert "ms = -1 is outside its admissible range: finite and > 0 [kg]" in done.stderr
    # the harness's road, sampled the same way: the outputs at t = 0.3 s
    t = np.arange(301) * DT
    s = 2 * np.pi * 2.0
    w = {
        n: (0.01 * s * np.cos(s * t) if n.startswith("zr_dot") else 0.01 * np.sin(s * t))
        for n in model.disturbance_names
    }
    ref = suspopt.simulate(model, t, w=w, method="rk4", substeps=substeps)
    printed = np.array([float(v) for v in done.stdout.split()])
    y, xdot = printed[: model.ny], printed[model.ny :]
    scale = np.maximum(np.max(np.abs(ref.y), axis=1), 1e-300)
    assert np.all(np.abs(y - ref.y[:, -1]) / scale < 1e-8)
    # model exchange: the right-hand side at the state and road the run ended in
    x_end, w_end = ref.x[:, -1], ref.w[:, -1]
    f = np.array(model.ode(x_end, np.zeros(model.nu), w_end, model.param_values())).ravel()
    assert np.allclose(xdot, f, rtol=1e-7, atol=1e-7 * np.abs(f).max())


# ------------------------------------------------------------------ the Python side
@pytest.fixture
def car():
    return quarter_car(**presets.QUARTER_CAR, damper=dampers.Linear(c=1500.0))


def test_bad_arguments_are_one_value_error_each(car, tmp_path):
    good = tmp_path / "car.fmu"
    cases = [
        ((object(), good), {"dt": DT}, "model must be a suspopt Model"),
        ((car, good), {"dt": 0.0}, r"dt must be finite and > 0 \[s\]"),
        ((car, good), {"dt": -1e-3}, r"dt must be finite and > 0 \[s\]"),
        ((car, good), {"dt": math.nan}, r"dt must be finite and > 0 \[s\]"),
        ((car, good), {"dt": "1e-3"}, r"dt must be a real number \[s\]"),
        ((car, good), {"dt": DT, "substeps": 0}, r"substeps must be an integer in \[1, 1000\]"),
        ((car, good), {"dt": DT, "substeps": 2.0}, r"substeps must be an integer"),
        ((car, tmp_path), {"dt": DT}, "path must end in .fmu"),
        ((car, tmp_path / "x.fmu"), {"dt": DT}, None),  # a folder named x.fmu, below
        ((car, tmp_path / "car.zip"), {"dt": DT}, "path must end in .fmu"),
        ((car, tmp_path / "missing" / "car.fmu"), {"dt": DT}, "does not exist"),
        ((car, 3), {"dt": DT}, "path must be a file name"),
    ]
    (tmp_path / "x.fmu").mkdir()
    for args, kw, match in cases:
        with pytest.raises(ValueError, match=match or "is a folder"):
            export.fmu(*args, **kw)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.fmu"]


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root writes anywhere")
def test_an_unwritable_folder_is_refused(car, tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(ValueError, match="is not writable"):
            export.fmu(car, folder / "car.fmu", dt=DT)
    finally:
        folder.chmod(0o700)


def test_a_failed_build_leaves_the_old_file_and_nothing_else(car, tmp_path, monkeypatch):
    target = tmp_path / "car.fmu"
    target.write_bytes(b"the earlier FMU")
    monkeypatch.setenv("CC", shutil.which("false"))
    with pytest.raises(SuspoptError, match="compiling the FMU's binary failed"):
        export.fmu(car, target, dt=DT)
    assert target.read_bytes() == b"the earlier FMU"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["car.fmu"]


def test_a_step_past_rk4s_limit(tmp_path):
    one = single_dof(**presets.SINGLE_DOF, damper=dampers.Linear(c=1500.0))
    lam = float(np.max(np.abs(np.linalg.eigvals(one.linearize().A))))
    dt = 3.0 / lam  # |λ| dt = 3 > 2.5: RK4 diverges on the linear model
    with pytest.raises(ValueError, match="Pass substeps >= 2"):
        export.fmu(one, tmp_path / "one.fmu", dt=dt)
    # the wheel hop alone, sqrt(kt / mu) = 68 1/s, is past |λ| dt = 2.5 at dt = 0.1 s
    with pytest.warns(SuspoptWarning, match="may not be valid"):
        export.fmu(_quarter(), tmp_path / "q.fmu", dt=0.1)
    assert validate_fmu(str(tmp_path / "q.fmu")) == []


def test_the_identifier_is_the_file_stem_as_a_c_identifier(car, tmp_path):
    path = export.fmu(car, tmp_path / "2-car v1.fmu", dt=DT)
    md = fmpy.read_model_description(str(path))
    assert md.coSimulation.modelIdentifier == "_2_car_v1"
    assert validate_fmu(str(path)) == []


# ------------------------------------------------------------------ units
# SI exponents (kg, m, s, A, rad) of the symbols, written out here
_SI = {
    "kg": (1, 0, 0, 0, 0),
    "m": (0, 1, 0, 0, 0),
    "s": (0, 0, 1, 0, 0),
    "N": (1, 1, -2, 0, 0),
    "rad": (0, 0, 0, 0, 1),
    "V": (1, 2, -3, -1, 0),
    "Hz": (0, 0, -1, 0, 0),
}
_KEYS = ("kg", "m", "s", "A", "rad")
_TOKEN = st.tuples(st.sampled_from(sorted(_SI)), st.sampled_from(["", "²", "³", "^4"]))


@given(st.lists(_TOKEN, min_size=1, max_size=3), st.lists(_TOKEN, max_size=3))
def test_base_units_of_any_product_and_quotient(num, den):
    power = {"": 1, "²": 2, "³": 3, "^4": 4}
    text = " ".join(s + p for s, p in num)
    if den:
        inner = " ".join(s + p for s, p in den)
        text += "/" + (f"({inner})" if len(den) > 1 else inner)
    total = np.zeros(5, dtype=int)
    for tokens, sign in ((num, 1), (den, -1)):
        for s, p in tokens:
            total += sign * power[p] * np.array(_SI[s])
    expected = {k: int(v) for k, v in zip(_KEYS, total, strict=True) if v}
    assert base_unit(text) == expected


def test_units_without_known_symbols_have_no_base_unit():
    assert base_unit("1/m^n") is None and base_unit("furlong") is None
    assert base_unit("-") == {} and base_unit("1") == {}
    assert base_unit("N s/(m V)") == {"m": -2, "s": 2, "A": 1}
