"""Faults in the loop (issue 9): dropped frames, outliers, latency, blackout, lost/relocalize.

Under every fault the robot must never take a correction beyond the cap, keep the ZMP of its
corrected references inside the support polygon, and end within 2 cm of the goal once the
estimates resume; outliers are rejected by the Mahalanobis gate (walking.correction.estimator).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sotnav.core.geometry import se2_from_xyyaw
from sotnav.core.sensors import (
    ConfigurationMessage,
    EstimateStatus,
    PoseEstimate,
    SensorPlugin,
    Truth,
)
from sotnav.simulation.drift import DriftModel
from sotnav.simulation.faults import (
    AddedLatency,
    Blackout,
    FaultParameters,
    FrameDrops,
    LostThenRelocalize,
    Outliers,
    check_invariants,
    inject_faults,
    standard_faults,
)
from sotnav.simulation.mocap import MotionCapturePlugin
from sotnav.simulation.simulation import kinematic_simulation
from walking.control.controller import ControllerParameters
from walking.control.estimation import EstimateGates
from walking.control.executors import StackExecutor
from walking.control.scheme import DriftAwareScheme, PaperScheme
from walking.correction import (
    CHI2_3DOF_P999,
    CorrectionParameters,
    ErrorEstimator,
    OutlierGate,
    OutlierGateParameters,
)
from walking.errors import ParameterError
from walking.parameters import WalkingParameters
from walking.pattern.generator import generate_walk
from walking.planning.planner import plan_footsteps
from walking.whole_body.walking_stack import WalkingStack

CAP = CorrectionParameters().cap_xyyaw
WINDOW_START_S = 4.0  # fault windows of the 1.5 m walk (15.4 s): estimates resume by 9 s
FAULTS = standard_faults(WINDOW_START_S)


def _straight_walk(length_m: float):
    params = WalkingParameters().with_changes(max_forward_step_m=0.1)
    plan = plan_footsteps((0.0, 0.0, 0.0), (length_m, 0.0, 0.0), [], params)
    return generate_walk(plan, params)


@pytest.fixture(scope="module")
def walk():
    """A 1.5 m straight walk (16 steps, 15.4 s)."""
    return _straight_walk(1.5)


SCHEMES = {"paper": PaperScheme(), "drift_aware": DriftAwareScheme()}
UNGATED = "no Mahalanobis gate"


def _run(walk, faults, seed=0, mode="drift_aware", gate=None, drift=None, executor=None):
    outlier_gate = None if gate == UNGATED else gate or OutlierGateParameters()
    parameters = ControllerParameters(
        scheme=SCHEMES[mode], gates=EstimateGates(outlier_gate=outlier_gate)
    )
    frame = "left_ankle" if executor is None else "camera"
    plugin = MotionCapturePlugin(frame, seed=seed)
    wrapped = plugin if faults is None else inject_faults(plugin, faults, seed)
    sim = kinematic_simulation(walk, executor, parameters, drift or DriftModel(), seed, [wrapped])
    return sim.run(), wrapped


def _truth(time_s: float) -> Truth:
    """A truth without frames (the test plugins do not read it)."""
    return Truth(float(time_s), {})


def _wrappers(plugin):
    found = {}
    while hasattr(plugin, "inner"):
        found[type(plugin).__name__] = plugin
        plugin = plugin.inner
    return found


@pytest.fixture
def used(monkeypatch):
    """Every estimate the loop used (accepted by all the gates), in order."""
    accepted = []
    original = ErrorEstimator.accept

    def recording(self, estimates):
        pairs = original(self, estimates)
        accepted.extend(estimate for estimate, _ in pairs)
        return pairs

    monkeypatch.setattr(ErrorEstimator, "accept", recording)
    return accepted


def _outliers(estimates):
    return [e for e in estimates if "outlier_offset_m" in e.info]


def _assert_survived(result, tolerance_m=0.02):
    outcome = check_invariants(result, CAP, tolerance_m)
    for record in result.corrections:
        assert np.all(np.abs(record.applied_xyyaw) <= CAP + 1e-12)
    assert outcome.max_cap_ratio <= 1.0 + 1e-9
    assert outcome.min_zmp_margin_m >= 0.0
    assert outcome.final_error_m <= tolerance_m
    assert outcome.survived
    return outcome


# ---------------------------------------------------------------- the wrappers themselves


class _Recorder(SensorPlugin):
    """A plugin returning a fixed pose; records its calls."""

    name = "recorder"
    rate_hz = 50.0

    def __init__(self) -> None:
        self.captures: list[float] = []
        self.configurations = 0

    def on_configuration(self, message: ConfigurationMessage) -> None:
        self.configurations += 1

    def capture(self, truth: Truth) -> PoseEstimate | None:
        self.captures.append(truth.time_s)
        return PoseEstimate(
            self.name,
            "left_ankle",
            truth.time_s,
            0.01,
            np.eye(4),
            1e-6 * np.eye(6),
            EstimateStatus.TRACKING,
        )


def test_wrappers_keep_the_plugin_interface_and_compose():
    inner = _Recorder()
    plugin = inject_faults(
        inner,
        FaultParameters(
            0.3,
            0.2,
            0.5,
            0.3,
            blackout_start_s=1.0,
            blackout_duration_s=0.5,
            lost_start_s=2.0,
            lost_duration_s=0.5,
        ),
        seed=4,
    )
    assert isinstance(plugin, SensorPlugin) and plugin.name == "recorder"
    assert plugin.rate_hz == 50.0 and plugin.innermost is inner
    assert set(_wrappers(plugin)) == {
        "FrameDrops",
        "Blackout",
        "AddedLatency",
        "Outliers",
        "LostThenRelocalize",
    }
    plugin.on_configuration(ConfigurationMessage(0.0, np.zeros(3)))
    assert inner.configurations == 1
    estimates = {t: plugin.capture(_truth(t)) for t in np.arange(0.0, 4.0, 0.02)}
    assert all(e is None for t, e in estimates.items() if 1.0 <= t < 1.5)  # blackout
    assert not any(1.0 <= t < 1.5 or 2.0 <= t < 2.5 for t in inner.captures)  # never called
    lost = [e for t, e in estimates.items() if 2.0 <= t < 2.5 and e is not None]
    assert lost and all(e.status is EstimateStatus.LOST for e in lost)
    after = [e for t, e in estimates.items() if t >= 2.5 and e is not None]
    assert after[0].status is EstimateStatus.RELOCALIZED
    assert all(e.status is EstimateStatus.TRACKING for e in after[1:])
    kept = [e for e in estimates.values() if e is not None and e.usable]
    assert all(0.01 <= e.latency_s <= 0.31 for e in kept)
    moved = [e for e in kept if "outlier_offset_m" in e.info]
    assert moved and all(
        np.linalg.norm(e.transform_frame_to_world[:2, 3]) == pytest.approx(0.5) for e in moved
    )
    assert all(np.array_equal(e.covariance, 1e-6 * np.eye(6)) for e in moved)
    again = inject_faults(_Recorder(), FaultParameters(0.3, 0.2, 0.5, 0.3), seed=4)
    first = inject_faults(_Recorder(), FaultParameters(0.3, 0.2, 0.5, 0.3), seed=4)
    for t in np.arange(0.0, 1.0, 0.02):  # seeded: the same faults on the same frames
        a, b = again.capture(_truth(t)), first.capture(_truth(t))
        assert (a is None) == (b is None)
        if a is not None:
            assert a.latency_s == b.latency_s
            assert np.array_equal(a.transform_frame_to_world, b.transform_frame_to_world)


@pytest.mark.parametrize(
    "build, match",
    [
        (lambda p: FrameDrops(p, 1.0), "probability"),
        (lambda p: Outliers(p, 0.1, offset_m=0.0), "offset_m"),
        (lambda p: AddedLatency(p, -0.1), "max_latency_s"),
        (lambda p: Blackout(p, 1.0, float("nan")), "duration_s"),
        (lambda p: LostThenRelocalize(p, -1.0, 1.0), "start_s"),
        (lambda p: FrameDrops(object(), 0.1), "SensorPlugin"),
        (lambda p: FaultParameters(outlier_probability=1.5), "outlier_probability"),
        (lambda p: FaultParameters(outlier_offset_m=0.0), "outlier_offset_m"),
        (lambda p: OutlierGateParameters(reanchor_count=1), "reanchor_count"),
        (lambda p: OutlierGateParameters(initial_count=True), "initial_count"),
        (lambda p: OutlierGateParameters(chi2_threshold=0.0), "chi2_threshold"),
    ],
)
def test_bad_fault_and_gate_parameters_are_rejected(build, match):
    with pytest.raises(ParameterError, match=match):
        build(_Recorder())


# ---------------------------------------------------------------- the gate, in isolation


def _feed(gate, tick, world_m_odom, sigma=0.003):
    covariance = np.diag([sigma**2, sigma**2, 0.002**2])
    return gate.filter(tick, tick, world_m_odom, np.eye(3), covariance)


def test_gate_threshold_is_the_chi_square_quantile():
    assert OutlierGateParameters().chi2_threshold == CHI2_3DOF_P999 == pytest.approx(16.266)


def test_gate_rejects_outliers_and_widens_after_a_long_gap():
    gate = OutlierGate(OutlierGateParameters(), dt_s=0.005)
    world = np.eye(3)
    assert _feed(gate, 0, se2_from_xyyaw(np.array([0.0, 0.5, 0.0]))) == []  # no belief yet
    accepted = [item for tick in range(1, 5) for item in _feed(gate, tick, world)]
    assert accepted == [1, 2, 3, 4]  # the first belief: three consistent estimates
    outlier = se2_from_xyyaw(np.array([0.5, 0.0, 0.0]))
    assert _feed(gate, 5, outlier) == [] and gate.gated == 1
    moved = se2_from_xyyaw(np.array([0.06, 0.03, 0.0]))  # 6.7 cm of real drift ...
    assert _feed(gate, 6, moved) == []  # ... is an outlier 5 ms later
    for k in range(4):  # ... but not after 3 s and four landings without estimates
        gate.add_landing(100 + 100 * k, se2_from_xyyaw(np.array([0.1 * k, 0.1, 0.0])))
    assert _feed(gate, 606, moved) == [606]
    assert _feed(gate, 607, moved @ outlier) == []  # 0.5 m off is still rejected
    assert gate.reanchors == 0


@settings(max_examples=60, deadline=None)
@given(
    belief=st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-np.pi, np.pi)),
    ankle=st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-np.pi, np.pi)),
    gap_ticks=st.integers(1, 600),
    landings=st.integers(0, 4),
    heading=st.floats(-np.pi, np.pi),
)
def test_gate_property_half_a_metre_is_always_out_the_prediction_always_in(
    belief, ankle, gap_ticks, landings, heading
):
    """Within 3 s and four landings of the belief, wherever the robot stands and heads."""
    gate = OutlierGate(OutlierGateParameters(), dt_s=0.005)
    world = se2_from_xyyaw(np.array(belief))
    left = se2_from_xyyaw(np.array(ankle))
    covariance = np.diag([0.003**2, 0.003**2, 0.002**2])
    for tick in range(3):
        gate.filter(tick, tick, world, left, covariance)
    for k in range(landings):  # feet beside the ankle
        foot = left @ se2_from_xyyaw(np.array([0.1 * k, 0.19 * (k % 2), 0.0]))
        gate.add_landing(3 + k, foot)
    tick = 2 + gap_ticks + landings
    # an outlier: its left ankle 0.5 m off in the world, i.e. world_M_odom moved by 0.5 m
    offset = se2_from_xyyaw(np.array([0.5 * np.cos(heading), 0.5 * np.sin(heading), 0.0]))
    assert gate.filter("out", tick, offset @ world, left, covariance) == []
    assert gate.filter("in", tick + 1, world, left, covariance) == ["in"]


def test_gate_reanchors_on_a_persistent_offset_but_not_on_random_outliers():
    rng = np.random.default_rng(3)
    gate = OutlierGate(OutlierGateParameters(reanchor_count=5), dt_s=0.005)
    for tick in range(5):
        _feed(gate, tick, np.eye(3))
    tick = 5
    for _ in range(400):  # random 0.5 m outliers, between good estimates or in a row
        heading = rng.uniform(-np.pi, np.pi)
        offset = 0.5 * np.array([np.cos(heading), np.sin(heading), 0.0])
        assert _feed(gate, tick, se2_from_xyyaw(offset)) == []
        tick += 1
        if rng.random() < 0.5:
            assert _feed(gate, tick, np.eye(3)) == [tick]
            tick += 1
    assert gate.reanchors == 0 and gate.gated == 400
    slipped = se2_from_xyyaw(np.array([0.2, -0.1, 0.05]))  # the belief is the wrong one
    results = [_feed(gate, tick + k, slipped) for k in range(5)]
    assert results[:4] == [[], [], [], []] and results[4] == [tick + k for k in range(5)]
    assert gate.reanchors == 1 and gate.reanchored == 5
    assert np.allclose(gate.belief_transform_odom_to_world, slipped)
    assert _feed(gate, tick + 5, slipped) == [tick + 5]


# ---------------------------------------------------------------- one fault at a time


def test_half_of_the_frames_dropped(walk):
    result, plugin = _run(walk, FAULTS["drops"], seed=1)
    counters = result.counters
    dropped = _wrappers(plugin)["FrameDrops"].injected
    assert 0.45 < dropped / counters.captures < 0.55
    assert counters.dropouts >= dropped  # plus the motion capture's own 10 % dropouts
    _assert_survived(result)


@pytest.mark.parametrize("mode", ["drift_aware", "paper"])
def test_outliers_are_gated_out(walk, mode, used):
    result, plugin = _run(walk, FAULTS["outliers"], seed=2, mode=mode)
    injected = _wrappers(plugin)["Outliers"].injected
    assert len(used) > 1000 and _outliers(used) == []  # not one outlier was used
    # every delivered outlier is rejected (a few are still in flight at the end) and no good
    # estimate is: no re-anchor
    assert injected > 200 and injected - 3 <= result.gated_outliers <= injected
    assert result.reanchors == 0
    outcome = check_invariants(result, CAP)
    assert outcome.max_cap_ratio <= 1.0 + 1e-9 and outcome.min_zmp_margin_m >= 0.0
    clean, _ = _run(walk, None, seed=2, mode=mode)
    assert result.final_error_m == pytest.approx(clean.final_error_m, abs=0.003)
    if mode == "drift_aware":
        _assert_survived(result)


def test_random_latency_up_to_300_ms(walk):
    result, plugin = _run(walk, FAULTS["latency"], seed=3)
    assert _wrappers(plugin)["AddedLatency"].max_latency_s == 0.3
    lags = [r.time_s - r.capture_time_s for r in result.corrections]
    assert lags and min(lags) >= 0.02 - 1e-9
    assert result.gated_outliers == 0
    _assert_survived(result)


def test_three_second_blackout(walk):
    result, plugin = _run(walk, FAULTS["blackout"], seed=4)
    blackout = _wrappers(plugin)["Blackout"]
    assert blackout.end_s - blackout.start_s == 3.0 and blackout.injected == 600
    captures = [r.capture_time_s for r in result.corrections]
    assert FAULTS["blackout"].last_fault_end_s == 7.0
    assert not any(4.0 <= c < 7.0 for c in captures)
    assert any(c >= 7.0 for c in captures)  # corrections resume from fresh estimates
    assert result.gated_outliers == 0  # the widened gate accepts the first one after it
    _assert_survived(result)


def test_lost_then_relocalized(walk):
    result, plugin = _run(walk, FAULTS["lost"], seed=5)
    lost = _wrappers(plugin)["LostThenRelocalize"]
    assert lost.relocalized == 1 and lost.injected == 400
    assert result.rejected_estimates == 400  # every LOST frame, by its status
    assert result.gated_outliers == 0
    resumed = FAULTS["lost"].last_fault_end_s
    assert resumed == 6.0 and any(r.capture_time_s >= resumed for r in result.corrections)
    _assert_survived(result)


def test_a_large_real_slip_is_followed_after_a_reanchor(walk):
    @dataclass(frozen=True)
    class OneSlip(DriftModel):
        """The default drift plus one 7 cm slip of the whole robot at the fourth landing."""

        def land(self, world_m_odom, foot, rng):
            landed = super().land(world_m_odom, foot, rng)
            object.__setattr__(self, "count", getattr(self, "count", 0) + 1)
            if self.count == 4:
                landed = se2_from_xyyaw(np.array([0.06, -0.04, 0.0])) @ landed
            return landed

    result, _ = _run(walk, None, seed=0, drift=OneSlip())
    assert result.reanchors == 1 and result.gated_outliers == 5  # the chain, then followed
    _assert_survived(result)


# ---------------------------------------------------------------- all of them at once


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_combined_faults(walk, seed, used):
    result, plugin = _run(walk, FAULTS["combined"], seed=seed)
    assert len(used) > 500 and _outliers(used) == []
    assert set(_wrappers(plugin)) == {
        "FrameDrops",
        "Blackout",
        "AddedLatency",
        "Outliers",
        "LostThenRelocalize",
    }
    assert result.gated_outliers > 50 and result.reanchors == 0
    _assert_survived(result)


def test_combined_faults_without_the_gate_are_not_survived(walk):
    off = UNGATED
    end = walk.time_s.size - 1  # the last tick of the planned walk, before the settle steps
    for seed in range(2):
        ungated = _run(walk, FAULTS["combined"], seed=seed, gate=off)[0]
        gated = _run(walk, FAULTS["combined"], seed=seed)[0]
        # the outliers' corrections leave the robot 4.6-5.6 cm off when the walk ends (gated:
        # under 1 cm) and the settle steps cannot win it all back (1.2-1.7 cm left; gated:
        # 0.3-0.6 cm)
        assert ungated.left_ankle_error_m[end] > 0.04 > 0.02 > gated.left_ankle_error_m[end]
        assert ungated.final_error_m > 0.01 > gated.final_error_m


def test_combined_faults_in_paper_mode_keep_the_cap_and_the_balance(walk):
    result, _ = _run(walk, FAULTS["combined"], seed=0, mode="paper")
    outcome = check_invariants(result, CAP)
    assert outcome.max_cap_ratio <= 1.0 + 1e-9 and outcome.min_zmp_margin_m >= 0.0
    assert result.gated_outliers > 50
    # the paper's scheme ends 2-3 cm off even without faults (README); faults add little
    clean, _ = _run(walk, None, seed=0, mode="paper")
    assert outcome.final_error_m < clean.final_error_m + 0.01


def test_combined_faults_through_the_full_ik_with_camera_mocap(hrp2):
    short = _straight_walk(0.6)  # 7 steps; windows inside it: 1 s blackout, 1 s lost
    faults = FaultParameters(
        drop_probability=0.5,
        outlier_probability=0.1,
        max_added_latency_s=0.3,
        blackout_start_s=1.5,
        blackout_duration_s=1.0,
        lost_start_s=2.5,
        lost_duration_s=1.0,
    )
    result, _ = _run(short, faults, seed=7, executor=StackExecutor(WalkingStack(hrp2)))
    assert result.failed_ticks == 0 and result.gated_outliers > 0
    _assert_survived(result)


# ---------------------------------------------------------------- with the vision plugin


@pytest.mark.slow
def test_combined_faults_with_the_vision_localizer(used):
    """The paper's experiment (2 m, full IK, head cameras localized in the SLAM map) under
    every fault at once, the windows from 8 s (about 20 s; the first run builds the map)."""
    from sotnav.experiments.mapping_run import load_or_build_room_map
    from sotnav.experiments.paper import DemoParameters, PaperExperiment
    from sotnav.world import load_world

    params = DemoParameters()
    world = load_world(params.world)
    experiment = PaperExperiment(world, load_or_build_room_map(world, params.mapping_run), params)
    sensor = experiment.vision_sensor(0)
    plugin = inject_faults(sensor, standard_faults(8.0)["combined"], seed=0)
    sim = experiment.simulation(0, StackExecutor(experiment.walking_stack()), True, [plugin])
    result = sim.run()
    wrappers = _wrappers(plugin)
    assert wrappers["LostThenRelocalize"].relocalized == 1
    assert wrappers["Outliers"].injected >= 5
    assert result.failed_ticks == 0 and len(sensor.log.time_s) > 100
    # the outliers on map-based poses were gated out (those on VO poses by their status)
    assert len(used) > 50 and _outliers(used) == [] and result.gated_outliers >= 5
    assert result.reanchors == 0
    _assert_survived(result)


def test_zmp_margin_measure_is_not_fooled_by_rounding_noise(walk):
    """The balance invariant's measure: a 2e-16 rad correction used to break the final double
    support's convex hull (walking.geometry2d.convex_hull), reporting a -0.7 mm margin."""
    from sotnav.core.geometry import se2_from_se3
    from walking.correction import apply_correction, schedule_correction
    from walking.correction.working_references import WorkingReferences

    references = WorkingReferences.from_trajectory(walk)
    start = int(references.swing_end_index[0]) + 1
    left = se2_from_se3(references.left_ankle[start])
    noise = left @ se2_from_xyyaw(np.array([0.0, 0.0, 2.220446049250313e-16])) @ np.linalg.inv(left)
    apply_correction(references, schedule_correction(references, start), noise)
    clean = WorkingReferences.from_trajectory(walk).zmp_margins_m()
    assert np.allclose(references.zmp_margins_m(), clean, atol=1e-9)
