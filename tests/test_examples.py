"""The worked examples in examples/ run and show what they claim (issue 11)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("control")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_lqr_holds_the_cart_pendulum_up_from_20_degrees_and_its_region_is_finite():
    out = load("cart_pendulum_lqr").run()
    assert out["open_loop"] == "unstable"
    theta = out["res"]["theta"]
    assert abs(theta[0] - np.radians(20)) < 1e-12 and abs(theta[-1]) < 2e-3
    # the loop linearized about the upright is stable (the eigenvalues of A - B K)
    assert out["loop"].linearize(params=out["vals"]).stability() == "stable"
    # with |F| <= 20 N it recovers from 20 degrees but not from every angle below 60
    ok = dict(zip(out["angles"], out["recovers"], strict=True))
    assert ok[20.0] and not ok[60.0]
    assert 20.0 <= out["largest_recovered"] < 60.0


def test_anti_windup_keeps_a_saturated_servo_step_close_to_the_linear_one():
    info = load("servo_pid").run()
    for key in (None, "clamping", "back-calculation"):
        assert info[key]["max_voltage"] == pytest.approx(6.0)  # the actuator saturates
    assert info["linear"]["max_voltage"] > 100.0
    assert info["clamping"]["Overshoot"] < info[None]["Overshoot"]
    assert info["clamping"]["SettlingTime"] < info[None]["SettlingTime"]
    assert info["back-calculation"]["Overshoot"] < info[None]["Overshoot"]


def test_the_1khz_digital_servo_matches_python_controls_sampled_data_loop():
    out = load("servo_discrete").run()
    assert out["samples"] == 2000
    assert out["max_difference"] < 1e-9


def test_stiction_makes_the_pid_servo_hunt_and_coulomb_friction_alone_does_not():
    out = load("servo_hunting").run()
    # Coulomb friction: no limit cycle predicted, none simulated (the error shrinks)
    assert len(out["prediction"]) == 0
    assert out["coulomb"]["amplitude"] < 5e-3 and out["coulomb"]["crossings"] <= 2
    # stiction: a sustained cycle of fixed period, larger with Fs - Fc
    for key in ("mild_stiction", "stiction"):
        h = out[key]
        assert h["status"] == "ok" and h["crossings"] >= 10 and h["period_spread"] < 0.01
    assert out["stiction"]["amplitude"] > 3 * out["mild_stiction"]["amplitude"] > 0.1
