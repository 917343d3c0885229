"""The forward operator (forces -> responses): closed forms, linearity and its adjoint."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import table1, table1_dict
from movingforce.model import closed_form
from movingforce.model.measure import Record
from movingforce.model.operator import make_operator
from movingforce.scenario import scenario_from_dict


def operator_for(scenario, duration=None, rate=None):
    rate = rate or scenario.record.sampling_rate
    end = duration or scenario.crossing_end()
    time = np.arange(0.0, end + 0.5 / rate, 1.0 / rate)
    record = Record(time, np.zeros((time.size, scenario.sensors.count)), scenario.sensors.names,
                    scenario.sensors.quantity)
    return make_operator(scenario, record)


@pytest.mark.parametrize("quantity", ["bending_moment", "displacement"])
@pytest.mark.parametrize("damping", [0.0, 0.03])
def test_constant_loads_match_the_closed_form(quantity, damping):
    """Oracle: the exact damped modal series for constant moving loads (paper eqs 9, 14;
    closed_form.response). The operator's first-order hold is exact for constant forces."""
    scenario = table1(bridge={"damping_ratio": damping}, sensors={"quantity": quantity})
    operator = operator_for(scenario)
    loads = np.array([40e3, 60e3])
    forces = np.broadcast_to(loads, operator.on_span.shape)
    layout = scenario.vehicle.layout
    exact = closed_form.response(scenario.bridge, layout, loads, operator.time,
                                 scenario.sensors.positions, quantity)
    ours = operator(forces)
    assert np.max(np.abs(ours - exact)) < 1e-6 * np.max(np.abs(exact))


def test_linearity_and_superposition():
    """Oracle: linearity - the response to a P + b Q is a R(P) + b R(Q)."""
    operator = operator_for(table1())
    rng = np.random.default_rng(1)
    P, Q = (rng.normal(size=operator.on_span.shape) * 1e4 for _ in range(2))
    combined = operator(2.0 * P - 3.0 * Q)
    assert np.allclose(combined, 2.0 * operator(P) - 3.0 * operator(Q), rtol=1e-10,
                       atol=1e-12 * np.abs(combined).max())


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1),
       quantities=st.sampled_from([("bending_moment",) * 3,
                                   ("displacement", "velocity", "acceleration"),
                                   ("acceleration",) * 3]),
       damping=st.sampled_from([0.0, 0.02]))
def test_dot_test_adjoint(seed, quantities, damping):
    """Oracle: the dot-test (PyLops' dottest): <A p, r> = <p, A^T r> for random p, r, to
    rounding, with every kind of sensor (static, velocity, the direct force term of
    accelerations)."""
    data = table1_dict(bridge={"damping_ratio": damping, "modes": 3},
                       sensors={"quantities": list(quantities), "positions": [6.85, 13.7, 20.55]})
    del data["sensors"]["quantity"]
    scenario = scenario_from_dict(data)
    operator = operator_for(scenario, duration=1.0, rate=200.0)
    rng = np.random.default_rng(seed)
    p = rng.normal(size=operator.on_span.shape)
    r = rng.normal(size=(operator.time.size, scenario.sensors.count))
    forward = np.vdot(operator(p), r)
    backward = np.vdot(p, operator.adjoint(r))
    assert forward == pytest.approx(backward, rel=1e-9, abs=1e-12 * abs(forward))


def test_linear_operator_wraps_forward_and_adjoint():
    """Oracle: the scipy LinearOperator's matvec/rmatvec equal the operator and its adjoint,
    and its dense matrix is the transpose of the adjoint's (checked column by column)."""
    operator = operator_for(table1(sensors={"positions": [6.85, 13.7, 20.55]}),
                            duration=0.3, rate=100.0)
    A = operator.linear_operator()
    steps, axles = operator.on_span.shape
    rng = np.random.default_rng(0)
    p = rng.normal(size=steps * axles)
    assert np.allclose(A.matvec(p), operator(p.reshape(steps, axles)).ravel())
    dense = A @ np.eye(A.shape[1])
    dense_adjoint = A.H @ np.eye(A.shape[0])
    assert np.allclose(dense, dense_adjoint.T, rtol=1e-9, atol=1e-12 * np.abs(dense).max())


def test_forces_off_the_span_have_no_effect():
    """Oracle: an axle acts only while on the span (mode shapes are zero off it)."""
    operator = operator_for(table1())
    forces = np.where(operator.on_span, 0.0, 1e6)
    assert np.max(np.abs(operator(forces))) == 0.0


def test_responses_kept_across_operators_are_each_gauges_own():
    """The unit, free and static-correction responses one operator computes are reused by
    another of the same bridge, vehicles and times, a subset of its gauges taking their
    columns: the same numbers as computed afresh, read-only; on a deck, five gauges at one x
    on five girder lines stay five different gauges."""
    import sys
    from pathlib import Path

    import movingforce as mf
    from movingforce.identification.sensor_checks import keep_gauges
    from movingforce.model.operator import forget_kept_responses, make_operator

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from deck_cases import deck_scenario

    deck = mf.scenario_from_dict(deck_scenario([{"speed": 15.0, "axle_offsets": [0.0, 4.0],
                                                 "model": "forces", "lane": "1",
                                                 "axle_weights": [60e3, 80e3]}]))
    beam = mf.example_scenario("table1")
    for scenario in (beam, deck):
        record = mf.simulate(scenario).record
        forget_kept_responses()
        whole = make_operator(scenario, record)
        kinds = ("unit_responses", "free_responses")
        kept = {kind: getattr(whole, kind)() for kind in kinds}
        if scenario is beam:  # (a deck's vehicles on wheel lines: computed per operator)
            for kind in kinds:
                assert not kept[kind].flags.writeable
        keep = [2, 0] if scenario.sensors.count > 2 else [1]
        local, part = keep_gauges(scenario, record, keep)
        subset = make_operator(local, part)
        taken = {kind: getattr(subset, kind)() for kind in kinds}
        forget_kept_responses()
        fresh = make_operator(local, part)
        for kind in kinds:
            np.testing.assert_array_equal(taken[kind], getattr(fresh, kind)())
            np.testing.assert_array_equal(taken[kind], kept[kind][:, keep])
        np.testing.assert_array_equal(subset.direct, fresh.direct)
    columns = kept["unit_responses"]  # the deck's: one x, five girders, five responses
    assert np.max(np.abs(columns[:, 0] - columns[:, 4])) > 0.1 * np.max(np.abs(columns[:, 0]))


def test_one_operator_serves_every_request_for_a_record():
    """make_operator gives the same operator (its responses computed once) for the same
    scenario and record times, another for other times or other gauges, and the free
    responses it combines from their time histories and gains equal the formed ones."""
    import movingforce as mf
    from movingforce.identification.sensor_checks import keep_gauges
    from movingforce.model.operator import forget_kept_responses

    scenario = mf.example_scenario("table1")
    record = mf.simulate(scenario).record
    forget_kept_responses()
    first = make_operator(scenario, record)
    assert make_operator(scenario, record) is first
    shorter = Record(record.time[:-10], record.values[:-10], record.names, record.quantity)
    assert make_operator(scenario, shorter) is not first
    local, part = keep_gauges(scenario, record, [0, 2])
    assert make_operator(local, part) is not first
    free = first.free_responses()
    state = np.linspace(-1.0, 1.0, free.shape[2])
    n = scenario.bridge.modes
    np.testing.assert_allclose(first.free_response(state[:n], state[n:]),
                               free.reshape(-1, free.shape[2]).dot(state).reshape(free.shape[:2]),
                               rtol=0, atol=1e-12 * np.max(np.abs(free)))


def test_a_slow_unit_load_reads_the_static_influence_line_each_way():
    """Oracle: statics - a 1 N load crawling over a simple span (0.2 m/s: the first mode at
    18 Hz sees no dynamics) gives the moment at x as a (L - x) / L for a < x and
    x (L - a) / L beyond, a = v t from the entry support; right to left the same line read
    from the other end (the moment at x is the one at L - x, mirrored)."""
    from movingforce.model.bridge import Beam
    from movingforce.model.operator import unit_load_response

    span, x, speed = 10.0, 3.0, 0.2
    beam = Beam(span, 1e9, 1000.0, modes=4, damping_ratio=0.05)
    times = np.arange(0.0, span / speed, 0.01)
    a = speed * times
    expected = np.where(a < x, a * (span - x) / span, x * (span - a) / span)
    ahead = unit_load_response(beam, 1, speed, times, ("bending_moment",), (x,))[:, 0]
    back = unit_load_response(beam, -1, speed, times, ("bending_moment",), (span - x,))[:, 0]
    assert np.max(np.abs(ahead - expected)) < 2e-3 * expected.max()
    np.testing.assert_allclose(back, ahead, atol=1e-9 * expected.max())
