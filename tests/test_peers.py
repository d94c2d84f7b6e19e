"""The benchmark's closed-loop peers (virhc/host/peers/): the continuous model, the protocol, the
IPOPT peer, and acados when .venv-acados exists (skipped with the reason when it does not).

Bounds are loose, from measurements (3 s of nominal at 10 Hz, true state; docs/peers.md):
IPOPT 1.71 cm RMS / 6.58 cm max, acados SQP 1.69 / 6.23, SQP-RTI 2.37 / 7.66. On `limited`
(3 s at 10 Hz, told the servos and bounds): IPOPT 7.39 / 16.58, acados SQP-RTI 7.35 / 16.56,
where without them every peer diverged (67 to 93 cm RMS over 10 s). On `limited` at 30 Hz
(3 s, N = 15) with the LQR terminal cost of CONFIGURE terminal_lqr: IPOPT 5.86 / 14.15, acados
SQP-RTI 6.08 / 14.99; without it (terminal_lqr=False) 24.72 / 72.10 and 19.28 / 43.04.
"""
from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from virhc.host.peers import acados_env
from virhc.host.peers import continuous_crane as cc
from virhc.host.peers import peer_actuation, terminal_cost
from virhc.host.peers.bench_peers import report_lines
from virhc.host.peers.peer_loop import peer_settings, run_peer, violations
from virhc.host.peers.peer_protocol import PeerError, PeerProcess, decode, encode
from virhc.host.plant import SCENARIOS, CranePlant


def test_continuous_model_is_the_nominal_plant():
    # The model's claim: in (xr, r, th, vt) with velocity inputs, the ideal servos' velocity
    # jumps are no event, so integrating it reproduces the nominal plant across jumps.
    import casadi as ca

    from virhc.models import CRANE

    prm, dt = dict(CRANE.params), 0.1
    x, u = ca.SX.sym("x", cc.NX), ca.SX.sym("u", cc.NU)
    step = ca.integrator("F", "cvodes", {"x": x, "p": u, "ode": cc.rhs(ca, x, u, prm)}, 0.0, dt,
                         {"abstol": 1e-12, "reltol": 1e-12})
    y = ca.Function("y", [x], [cc.payload(ca, x, prm)])
    plant = CranePlant(SCENARIOS["nominal"], [0.0, 0.0, 0.0, 1.0])
    xs = np.array(cc.from_plant(0.0, 0.0, 0.0, 0.0, 1.0, 0.0))
    for cmd in ([0.5, 0.0], [-0.3, 0.2], [0.8, -0.4], [0.0, 0.0], [-1.0, 0.1]):
        plant.advance(cmd, dt)
        xs = np.asarray(step(x0=xs, p=cmd)["xf"]).ravel()
        assert np.allclose(np.asarray(y(xs)).ravel(), plant.payload(), atol=1e-8)
        th, om = plant.angle()
        assert math.isclose(xs[2], th, abs_tol=1e-8)


def test_servo_model_is_the_servo_plant():
    # With the servos' velocities as states, the model is the plant with 30 ms servos
    # (the `servo` scenario: nominal parameters) while the servos stay within their
    # acceleration (|vc - v| <= 20 m/s^2 x 30 ms = 0.6 m/s per command here).
    import casadi as ca

    from virhc.models import CRANE

    prm, dt, tau = dict(CRANE.params), 0.1, (0.03, 0.03)
    x, u = ca.SX.sym("x", cc.NX_SERVO), ca.SX.sym("u", cc.NU)
    step = ca.integrator("F", "cvodes", {"x": x, "p": u, "ode": cc.rhs_servo(ca, x, u, prm, tau)}, 0.0, dt,
                         {"abstol": 1e-12, "reltol": 1e-12})
    y = ca.Function("y", [x], [cc.payload(ca, x, prm)])
    plant = CranePlant(SCENARIOS["servo"], [0.0, 0.0, 0.0, 1.0])
    xs = np.array([*cc.from_plant(0.0, 0.0, 0.0, 0.0, 1.0, 0.0), 0.0, 0.0])
    for cmd in ([0.5, 0.0], [0.2, 0.3], [-0.3, -0.2], [0.0, 0.1], [0.4, 0.0]):
        plant.advance(cmd, dt)
        xs = np.asarray(step(x0=xs, p=cmd)["xf"]).ravel()
        assert np.allclose(np.asarray(y(xs)).ravel(), plant.payload(), atol=1e-8)
        assert np.allclose(xs[4:], plant.velocities()[2:], atol=1e-9)


def test_protocol_round_trips_exactly():
    msg = {"op": "step", "x": [0.1, 1 / 3, -2.5e-17, math.pi], "yref": [[1e300, -0.0]], "yref_e": []}
    assert decode(encode(msg)) == msg
    assert encode(msg).count("\n") == 1
    with pytest.raises(ValueError):
        encode({"x": [float("nan")]})  # a NaN must not cross silently
    with pytest.raises(ValueError):
        decode("[1, 2]")


def test_protocol_through_a_process():
    # The stand-in peer (no solver) behind the same serve() loop the acados peer uses.
    argv = [sys.executable, str(acados_env.SOURCE_ROOT / "virhc" / "host" / "peers" / "peer_protocol.py"), "--echo"]
    with PeerProcess(argv) as p:
        info = p.request({"op": "configure", "rate_hz": 10.0})
        assert info["echo"]["rate_hz"] == 10.0
        reply = p.request({"op": "step", "x": [0.25, 1 / 3, 0.0, 0.0], "yref": [[0.0]] * 15, "yref_e": [0.0]})
        assert reply["u"] == [-0.25, -1 / 3] and reply["n_yref"] == 15
        with pytest.raises(PeerError, match="unknown op"):
            p.request({"op": "bogus"})
        assert p.request({"op": "step", "x": [1.0, 2.0]})["u"] == [-1.0, -2.0]  # still serving after an error
    assert p.proc.returncode == 0


@pytest.mark.parametrize("state", ["true", "fd"])
def test_ipopt_peer_tracks_nominal(state):
    from virhc.host.peers.ipopt_peer import IpoptPeer

    settings = peer_settings(10.0, "nominal", duration_s=3.0)
    peer = IpoptPeer(settings)
    s = run_peer(peer, settings, state)["summary"]
    assert s["rms_error_m"] < 0.025 and s["max_error_m"] < 0.08, s
    assert s["violations"]["total"] == 0 and s["failed_solves"] == 0
    assert s["solve_us"]["median"] > 0


def test_acados_peers_track_nominal():
    if not acados_env.available():
        pytest.skip(acados_env.how_to_create())
    from virhc.host.peers.acados_client import AcadosPeer

    settings = peer_settings(10.0, "nominal", duration_s=3.0)
    for nlp, rms_bound, max_bound in (("rti", 0.035, 0.10), ("sqp", 0.025, 0.08)):
        peer = AcadosPeer(settings, nlp=nlp)
        try:
            s = run_peer(peer, settings, "true")["summary"]
        finally:
            peer.close()
        assert s["rms_error_m"] < rms_bound and s["max_error_m"] < max_bound, (nlp, s)
        assert s["violations"]["total"] == 0 and s["failed_solves"] == 0, (nlp, s)
        assert 0 < s["solve_us"]["median"] <= s["step_us"]["median"], (nlp, s)


def test_peers_are_told_what_the_firmware_prediction_is():
    # nominal: nothing (the peers as before the servo model existed); limited: servos, the
    # servos' speed, and |vc - v| <= accel_max tau = 4 m/s^2 x 30 ms.
    nominal = peer_actuation.of(peer_settings(10.0, "nominal"))
    assert not nominal.servo and nominal.accel_bound is None
    assert nominal.as_message() == {"limits": list(peer_settings(10.0, "nominal").limits), "servo_tau": None,
                                    "accel_bound": None}
    limited = peer_actuation.of(peer_settings(30.0, "limited"))
    assert limited.servo_tau == (0.03, 0.03) and limited.limits[4:] == (1.5, 1.5)
    assert limited.accel_bound == pytest.approx((0.12, 0.12))
    realistic = peer_actuation.of(peer_settings(10.0, "realistic"))
    assert realistic.servo and realistic.accel_bound is None  # the firmware does not plan within 20 m/s^2
    with pytest.raises(ValueError, match="both axes or on none"):
        peer_actuation.PeerActuation((0.03, 0.0), nominal.limits, (0.0, 0.0), False, 0.0, 0.1)


def test_violations_count_each_limit():
    settings = peer_settings(10.0, "limited")  # speed 1.5 m/s, accel 4 m/s^2 with tau 30 ms: |vc - v| <= 0.12
    x = np.zeros((4, 8))
    x[:, 2:4] = [0.0, 1.0]
    x[:, 6:8] = [1.0, 0.0]  # the servos' velocities now
    x[3, 2] = 0.95  # near the robot's end of the rail
    vc = np.array([[1.1, 0.1], [1.6, 0.0], [0.8, -0.2], [1.05, 0.0]])
    v = violations(settings, x, vc)
    # tick 1: speed (1.6) and accel (0.6); tick 2: accel on both; tick 3: position (0.95 + 0.105 > 1)
    assert (v["speed"], v["position"], v["accel"], v["total"]) == (1, 1, 3, 5), v
    nominal = violations(peer_settings(10.0, "nominal"), x, vc)  # 3 m/s, no acceleration limit
    assert (nominal["speed"], nominal["accel"]) == (0, 0), nominal


def _closed_loop(name: str, settings, check_peer=None) -> dict:
    """One closed-loop run of peer ``name`` given the true state (skipped without acados);
    ``check_peer(peer)`` must hold of the peer before it runs."""
    if name.startswith("acados") and not acados_env.available():
        pytest.skip(acados_env.how_to_create())
    from virhc.host.peers.bench_peers import make_peer

    peer = make_peer(name, settings)
    try:
        assert check_peer is None or check_peer(peer)
        return run_peer(peer, settings, "true")
    finally:
        peer.close()


@pytest.mark.parametrize("name", ["acados-rti", "ipopt"])
def test_peer_on_limited_stays_bounded_within_the_limits(name):
    # Told the servos and the firmware's bounds, a peer tracks `limited` and its commands keep
    # them; without them every peer diverged there (docs/peers.md).
    settings = peer_settings(10.0, "limited", duration_s=3.0)
    res = _closed_loop(name, settings)
    s = res["summary"]
    assert s["ended_early"] is None and s["rms_error_m"] < 0.12 and s["max_error_m"] < 0.30, s
    assert s["violations"]["total"] == 0 and s["failed_solves"] == 0, s
    vc, v = res["velocity"], res["x_true"][:-1, 6:8]  # the commands, and the servos' velocity at each tick
    assert np.max(np.abs(vc)) <= 1.5 + 1e-6 and np.max(np.abs(vc - v)) <= 4.0 * 0.03 + 1e-6
    target = res["q_true"][:-1, 2:] + settings.dt * vc
    assert np.all(target >= np.array([-1.0, 0.3]) - 1e-6) and np.all(target <= np.array([1.0, 1.5]) + 1e-6)


def test_each_peers_terminal_lqr_cost_is_the_same_cost_to_go():
    # Each peer's P is the DARE of its own model at rest on the reference's start; in their own
    # coordinates the two must price the same displacement alike (measured at 30 Hz: a rigid
    # translation 957.8 / 954.6, a swing of the payload 743.9 / 774.5, the winch 186.5 / 186.5).
    assert not terminal_cost.wanted(peer_settings(30.0, "nominal"))  # nominal, realistic: as before
    settings = peer_settings(30.0, "limited")
    assert terminal_cost.wanted(settings)
    tau = peer_actuation.of(settings).servo_tau
    p_vi = terminal_cost.vi_cost_to_go(settings, tau)  # [xm, ym, xr, r, p_xm, p_ym, v_xr, v_r]
    p_cont = terminal_cost.continuous_cost_to_go(settings, tau, steps_per_period=3)  # [xr, r, th, vt, v_xr, v_r]
    assert p_vi.shape == (8, 8) and p_cont.shape == (6, 6)
    assert np.min(np.linalg.eigvalsh(p_cont)) > 0 and np.min(np.linalg.eigvalsh(p_vi)) > 0
    for vi, cont, rel in (([1, 0, 1, 0], [1, 0, 0, 0], 0.01), ([1, 0, 0, 0], [0, 0, 1, 0], 0.06),
                          ([0, -1, 0, 1], [0, 1, 0, 0], 0.01)):
        e_vi, e_cont = np.r_[vi, np.zeros(4)], np.r_[cont, np.zeros(2)]
        assert e_cont @ p_cont @ e_cont == pytest.approx(e_vi @ p_vi @ e_vi, rel=rel), (vi, cont)


def test_acados_discretization_at_rest_is_the_rk4_maps_jacobian():
    # continuous_cost_to_go's (A, B): RK4's stability function of the linearization, which at
    # an equilibrium is the Jacobian of acados's ERK map itself (here by CasADi's derivative).
    import casadi as ca

    from virhc.models import CRANE

    prm, tau, dt, steps = dict(CRANE.params), (0.03, 0.03), 1 / 30, 3
    x, u = ca.SX.sym("x", cc.NX_SERVO), ca.SX.sym("u", cc.NU)
    f = ca.Function("f", [x, u], [cc.rhs_servo(ca, x, u, prm, tau)])
    xf, h = x, dt / steps
    for _ in range(steps):
        k1 = f(xf, u)
        k2 = f(xf + h / 2 * k1, u)
        k3 = f(xf + h / 2 * k2, u)
        k4 = f(xf + h * k3, u)
        xf = xf + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    rest = ([0.2, 0.8, 0, 0, 0, 0], [0, 0])
    a, b = (np.asarray(m) for m in ca.Function("j", [x, u], [ca.jacobian(xf, x), ca.jacobian(xf, u)])(*rest))
    fx, fu = (np.asarray(m) for m in ca.Function("c", [x, u], [ca.jacobian(f(x, u), x),
                                                                ca.jacobian(f(x, u), u)])(*rest))
    a_rest, b_rest = terminal_cost.discretize_at_rest(fx, fu, dt, steps, "ERK")
    assert np.allclose(a_rest, a, atol=1e-13) and np.allclose(b_rest, b, atol=1e-13)


@pytest.mark.parametrize("name", ["acados-rti", "ipopt"])
def test_peer_on_limited_at_30hz_stays_bounded_with_the_terminal_lqr_cost(name):
    # At 30 Hz a 15-step window is 0.5 s: with the diagonal terminal weights every peer let the
    # swing run away (24.7 cm RMS after 3 s for IPOPT, 19.3 for SQP-RTI, and 68 to 78 cm over
    # 10 s); with the firmware's terminal_lqr, each in its own coordinates, it stays near 6 cm.
    settings = peer_settings(30.0, "limited", duration_s=3.0)
    s = _closed_loop(name, settings, lambda peer: peer.terminal is not None)["summary"]
    assert s["ended_early"] is None and s["rms_error_m"] < 0.09 and s["max_error_m"] < 0.22, s
    assert s["violations"]["total"] == 0 and s["failed_solves"] == 0, s


def test_report_says_how_to_get_acados_when_it_is_missing():
    row = {"controller": "ipopt", "rate_hz": 10.0, "scenario": "nominal", "state": "true", "rms_error_m": 0.01,
           "max_error_m": 0.06, "violations": {"speed": 0, "position": 0, "accel": 0, "beyond_servo_speed": 0},
           "iterations": {"median": 5, "max": 8}, "failed_solves": 0, "solve_us_median": 3000.0,
           "solve_us_max": 7000.0, "step_us_median": 8000.0, "step_us_max": 9000.0}
    text = "\n".join(report_lines({"rows": [row], "note": acados_env.how_to_create(), "acados": None,
                                   "duration_s": 10.0, "horizon": 15, "labels": {}, "states": {}}))
    assert "tools/setup-acados-venv.sh" in text and "| nominal | 10 Hz | ipopt | true | 1.00 | 6.00 |" in text
