"""The metrics of ``sotnav demo`` (``metrics.json``) and their JSON schema.

``metrics_of`` turns the outcomes into a flat dictionary. Timing fields (``TIMING_FIELDS``) vary
between runs on the same seed; every other field is deterministic for a given seed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sotnav.core.sensors import EstimateStatus
from sotnav.experiments.map_builders import MAP_BUILDERS
from sotnav.experiments.mapping_run import MapError
from sotnav.experiments.paper import SeedOutcome
from sotnav.experiments.vision_sensor import VisionLog
from sotnav.experiments.walk import zmp_margins_m
from sotnav.experiments.walk_plan import PlannedWalk

#: Fields that depend on the machine's speed (excluded from the determinism check).
TIMING_FIELDS = (
    "localization_rate_hz",
    "localization_rate_wall_hz",
    "localization_compute_mean_s",
    "localization_compute_max_s",
    "localization_over_budget_frames",
    "control_tick_median_us",
    "control_tick_p99_us",
    "render_pairs_per_s",
    "localization_rectify_mean_s",
    "map_build_s",
    "map_cached",
    "wall_s",
    "physics_real_time_factor",
)

_NUMBER = {"type": "number"}
_NONNEG = {"type": "number", "minimum": 0}
_COUNT = {"type": "integer", "minimum": 0}
_NUMBER_LIST = {"type": "array", "items": _NONNEG}
_SWITCH = {"type": "object", "required": ["enabled"]}

#: JSON schema of the ``imaging`` block (see :class:`sotnav.world.imaging.ImagingParameters`).
IMAGING_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": [
        "effects",
        "sensor",
        "auto_exposure",
        "lighting",
        "lens",
        "calibration",
        "motion_blur",
        "mapping_seed",
        "calibration_draw",
        "image_size_px",
    ],
    "properties": {
        "effects": {
            "type": "array",
            "items": {
                "enum": [
                    "noise",
                    "auto_exposure",
                    "lighting",
                    "lens",
                    "calibration",
                    "motion_blur",
                ]
            },
        },
        "sensor": {
            "type": "object",
            "required": [
                "noise",
                "full_well_e",
                "read_noise_e",
                "white_signal_e_per_s",
                "exposure_s",
            ],
            "properties": {
                "noise": {"type": "boolean"},
                "full_well_e": {"type": "number", "exclusiveMinimum": 0},
                "read_noise_e": _NONNEG,
                "white_signal_e_per_s": {"type": "number", "exclusiveMinimum": 0},
                "exposure_s": {"type": "number", "exclusiveMinimum": 0},
            },
        },
        "auto_exposure": _SWITCH,
        "lighting": _SWITCH,
        "lens": {
            **_SWITCH,
            "properties": {
                "coefficients": {"type": "array", "items": _NUMBER, "minItems": 5, "maxItems": 5}
            },
        },
        "calibration": _SWITCH,
        "motion_blur": {
            **_SWITCH,
            "properties": {"subframes": {"type": "integer", "minimum": 1}},
        },
        "mapping_seed": _COUNT,
        "calibration_draw": {
            "type": "object",
            "required": ["focal_relative", "baseline_m"],
            "additionalProperties": _NUMBER,
        },
        "image_size_px": {"type": "array", "items": _COUNT, "minItems": 2, "maxItems": 2},
        "render_size_px": {"type": "array", "items": _COUNT, "minItems": 2, "maxItems": 2},
        "navigation_lighting": {
            "type": "object",
            "required": ["gain", "gamma"],
            "properties": {
                "gain": {"type": "number", "exclusiveMinimum": 0},
                "gamma": {"type": "number", "exclusiveMinimum": 0},
            },
        },
        "camera_gain_mean_db": {"type": ["number", "null"]},
        "camera_gain_max_db": {"type": ["number", "null"]},
    },
}

#: Translation error above which a map-based estimate is a large error [m] (3-D).
LARGE_ERROR_M = 0.10

#: JSON schema of ``metrics.json``.
METRICS_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "sotnav demo metrics",
    "type": "object",
    "required": [
        "final_error_m",
        "open_loop_final_error_m",
        "mocap_closed_loop_final_error_m",
        "localization_mean_error_m",
        "localization_max_error_m",
        "localization_rate_hz",
        "lost_frames",
        "control_tick_median_us",
        "zmp_margin_min_m",
        "steps",
        "distance_m",
        "ball_on_shelf",
        "seed",
        "map",
        "sim",
        "fell",
        "imaging",
    ],
    "properties": {
        "sim": {"enum": ["kinematic", "mujoco"]},
        "fell": {"type": "boolean"},
        "open_loop_fell": {"type": "boolean"},
        "mocap_fell": {"type": "boolean"},
        "zmp_margin_measured_min_m": {"type": ["number", "null"]},
        "open_loop_zmp_margin_measured_min_m": {"type": ["number", "null"]},
        "mocap_zmp_margin_measured_min_m": {"type": ["number", "null"]},
        "physics_real_time_factor": {"type": ["number", "null"], "minimum": 0},
        "final_error_m": _NONNEG,
        "open_loop_final_error_m": _NONNEG,
        "mocap_closed_loop_final_error_m": _NONNEG,
        "localization_mean_error_m": {"type": ["number", "null"], "minimum": 0},
        "localization_max_error_m": {"type": ["number", "null"], "minimum": 0},
        "localization_rate_hz": {"type": "number", "exclusiveMinimum": 0},
        "localization_rate_clock": {"enum": ["cpu", "wall"]},
        "localization_rate_wall_hz": {"type": "number", "exclusiveMinimum": 0},
        "localization_frames": _COUNT,
        "lost_frames": _COUNT,
        "vo_frames": _COUNT,
        "localization_trusted_frames": _COUNT,
        "localization_trusted_mean_error_m": {"type": ["number", "null"], "minimum": 0},
        "localization_confident_failures": _COUNT,
        "localization_compute_mean_s": _NONNEG,
        "localization_compute_max_s": _NONNEG,
        "localization_latency_budget_s": {"type": ["number", "null"], "minimum": 0},
        "localization_over_budget_frames": _COUNT,
        "localization_large_error_frames": _COUNT,
        "localization_rectify_mean_s": {"type": ["number", "null"], "minimum": 0},
        "corrections": _COUNT,
        "control_tick_median_us": {"type": "number", "exclusiveMinimum": 0},
        "control_tick_p99_us": {"type": "number", "exclusiveMinimum": 0},
        "zmp_margin_min_m": _NUMBER,
        "steps": {"type": "integer", "minimum": 1},
        "distance_m": {"type": "number", "exclusiveMinimum": 0},
        "ball_on_shelf": {"type": "boolean"},
        "open_loop_ball_on_shelf": {"type": "boolean"},
        "mocap_ball_on_shelf": {"type": "boolean"},
        "hand_reachable": {"type": "boolean"},
        "hand_error_m": _NONNEG,
        "ball_miss_m": _NONNEG,
        "open_loop_ball_miss_m": _NONNEG,
        "stack_failed_ticks": _COUNT,
        "render_pairs_per_s": _NONNEG,
        "seed": _COUNT,
        "wall_s": _NONNEG,
        "imaging": IMAGING_SCHEMA,
        "map": {
            "type": "object",
            "required": [
                "keyframe_position_mean_m",
                "keyframe_position_max_m",
                "point_depth_median_m",
                "num_points",
                "num_keyframes",
            ],
            "properties": {
                "keyframe_position_mean_m": _NONNEG,
                "keyframe_position_max_m": _NONNEG,
                "frame_position_mean_m": _NONNEG,
                "point_depth_median_m": _NONNEG,
                "point_depth_p90_m": _NONNEG,
                "num_points": _COUNT,
                "num_keyframes": _COUNT,
                "num_frames": _COUNT,
                "build_s": _NONNEG,
                "registration_scale": {"type": ["number", "null"], "exclusiveMinimum": 0},
                "builder": {"enum": sorted(MAP_BUILDERS)},
            },
        },
        "map_build_s": _NONNEG,
        "map_cached": {"type": "boolean"},
        "seeds": {
            "type": "object",
            "required": [
                "seeds",
                "final_error_m",
                "open_loop_final_error_m",
                "ball_on_shelf_count",
                "open_loop_ball_on_shelf_count",
            ],
            "properties": {
                "seeds": {"type": "array", "items": _COUNT},
                "final_error_m": _NUMBER_LIST,
                "open_loop_final_error_m": _NUMBER_LIST,
                "mocap_closed_loop_final_error_m": _NUMBER_LIST,
                "localization_mean_error_m": {
                    "type": "array",
                    "items": {"type": ["number", "null"], "minimum": 0},
                },
                "localization_confident_failures": {
                    "type": "array",
                    "items": {"type": ["integer", "null"], "minimum": 0},
                },
                "localization_max_error_m": {
                    "type": "array",
                    "items": {"type": ["number", "null"], "minimum": 0},
                },
                "localization_rate_hz": _NUMBER_LIST,
                "localization_large_error_frames": {"type": "array", "items": _COUNT},
                "ball_on_shelf_count": _COUNT,
                "open_loop_ball_on_shelf_count": _COUNT,
                "mocap_ball_on_shelf_count": _COUNT,
                "fell_count": _COUNT,
                "open_loop_fell_count": _COUNT,
                "mocap_fell_count": _COUNT,
                "zmp_margin_measured_min_m": {
                    "type": "array",
                    "items": {"type": ["number", "null"]},
                },
            },
        },
    },
}


def _map_block(error: MapError) -> dict[str, Any]:
    return {
        "keyframe_position_mean_m": error.keyframe_position_mean_m,
        "keyframe_position_max_m": error.keyframe_position_max_m,
        "frame_position_mean_m": error.frame_position_mean_m,
        "point_depth_median_m": error.point_depth_median_m,
        "point_depth_p90_m": error.point_depth_p90_m,
        "num_points": error.num_points,
        "num_keyframes": error.num_keyframes,
        "num_frames": error.num_frames,
        "build_s": error.build_s,
        "registration_scale": error.registration_scale,
        "builder": error.builder,
    }


def physics_metrics(outcome: SeedOutcome) -> dict[str, Any]:
    """The physics fields of one seed: falls, measured ZMP margins, real-time factor.

    On the kinematic plant the robot cannot fall and nothing is measured (margins None).
    """
    runs = outcome.runs
    plants = {name: run.plant for name, run in runs.items()}
    physics = all(plant is not None for plant in plants.values())
    prefix = {"vision": "", "open_loop": "open_loop_", "mocap": "mocap_"}
    out: dict[str, Any] = {"sim": "mujoco" if physics else "kinematic"}
    for name, plant in plants.items():
        out[f"{prefix[name]}fell"] = bool(plant is not None and plant.log.fell)
        out[f"{prefix[name]}zmp_margin_measured_min_m"] = (
            None if plant is None else plant.log.zmp_margin_min_m
        )
    out["physics_real_time_factor"] = (
        min(plant.real_time_factor for plant in plants.values()) if physics else None
    )
    return out


def seed_metrics(
    outcome: SeedOutcome,
    walk: PlannedWalk,
    latency_budget_s: float | None,
) -> dict[str, Any]:
    """Headline figures of one seed (vision closed loop, open loop and mocap)."""
    runs = outcome.runs
    vision = runs["vision"]
    log = outcome.vision
    usable = log.usable()
    errors = log.position_errors_xy_m()[usable]
    trusted_errors = log.position_errors_xy_m()[np.asarray(log.trusted, dtype=bool)]
    compute = np.asarray(log.compute_s)
    compute_cpu = np.asarray(log.compute_cpu_s)
    # the rate "on one core" is from CPU time when every frame has it (the in-process plugin),
    # else from the wall clock (e.g. estimates received from another process)
    cpu_clock = compute_cpu.size == compute.size and compute_cpu.size > 0
    rate_compute = compute_cpu if cpu_clock else compute
    render = np.asarray(log.render_s)
    statuses = log.status
    gains = np.asarray(log.gain_db)
    imaging = dict(outcome.imaging)
    imaging["camera_gain_mean_db"] = float(gains.mean()) if gains.size else None
    imaging["camera_gain_max_db"] = float(gains.max()) if gains.size else None
    ticks = np.concatenate([r.tick_s for r in runs.values() if r.tick_s.size])
    return {
        "final_error_m": vision.result.final_error_m,
        "open_loop_final_error_m": runs["open_loop"].result.final_error_m,
        "mocap_closed_loop_final_error_m": runs["mocap"].result.final_error_m,
        "localization_mean_error_m": float(errors.mean()) if errors.size else None,
        "localization_max_error_m": float(errors.max()) if errors.size else None,
        "localization_rate_hz": float(1.0 / max(rate_compute.mean(), 1e-9)),
        "localization_rate_clock": "cpu" if cpu_clock else "wall",
        "localization_rate_wall_hz": float(1.0 / max(compute.mean(), 1e-9)),
        "localization_frames": len(statuses),
        "lost_frames": int(sum(s is EstimateStatus.LOST for s in statuses)),
        "vo_frames": int(sum(s is EstimateStatus.VO for s in statuses)),
        "localization_trusted_frames": int(sum(log.trusted)),
        "localization_trusted_mean_error_m": (
            float(trusted_errors.mean()) if trusted_errors.size else None
        ),
        "localization_confident_failures": log.confident_failures(),
        "localization_compute_mean_s": float(compute.mean()),
        "localization_compute_max_s": float(compute.max()),
        "localization_latency_budget_s": latency_budget_s,
        "localization_over_budget_frames": outcome.over_budget,
        "localization_large_error_frames": large_error_frames(log),
        "localization_rectify_mean_s": (float(np.mean(log.rectify_s)) if log.rectify_s else None),
        "corrections": len(vision.result.corrections),
        "control_tick_median_us": float(np.median(ticks) * 1e6),
        "control_tick_p99_us": float(np.percentile(ticks, 99) * 1e6),
        "zmp_margin_min_m": float(zmp_margins_m(walk.trajectory).min()),
        "steps": walk.steps,
        "distance_m": float(walk.plan.path_length_m),
        "ball_on_shelf": vision.release.on_target,
        "open_loop_ball_on_shelf": runs["open_loop"].release.on_target,
        "mocap_ball_on_shelf": runs["mocap"].release.on_target,
        "hand_reachable": vision.placement.reachable,
        "hand_error_m": vision.placement.error_m,
        "ball_miss_m": vision.release.miss_m,
        "open_loop_ball_miss_m": runs["open_loop"].release.miss_m,
        "stack_failed_ticks": int(sum(r.result.failed_ticks for r in runs.values())),
        "render_pairs_per_s": float(1.0 / render.mean()),
        "seed": outcome.seed,
        **physics_metrics(outcome),
        "imaging": imaging,
    }


def large_error_frames(log: VisionLog) -> int:
    """Map-based frames (TRACKING or RELOCALIZED) whose 3-D camera translation error exceeds
    :data:`LARGE_ERROR_M` [-]: the estimates the localizer gave as map-based yet wrong."""
    map_based = (EstimateStatus.TRACKING, EstimateStatus.RELOCALIZED)
    count = 0
    for status, estimated, truth in zip(log.status, log.estimated, log.truth, strict=True):
        if status in map_based:
            count += int(np.linalg.norm(estimated[:3, 3] - truth[:3, 3]) > LARGE_ERROR_M)
    return count


def demo_metrics(
    outcomes: list[SeedOutcome],
    walk: PlannedWalk,
    map_error: MapError,
    map_cached: bool,
    latency_budget_s: float | None,
    wall_s: float,
) -> dict[str, Any]:
    """``metrics.json``: the first seed's figures, the map, and per-seed lists when K > 1."""
    per_seed = [seed_metrics(o, walk, latency_budget_s) for o in outcomes]
    return metrics_from_seeds(per_seed, map_error, map_cached, wall_s)


def metrics_from_seeds(
    per_seed: list[dict[str, Any]], map_error: MapError, map_cached: bool, wall_s: float
) -> dict[str, Any]:
    """``metrics.json`` from the :func:`seed_metrics` of each seed (the first gives the headline).

    Raises:
        ValueError: If ``per_seed`` is empty.
    """
    if not per_seed:
        raise ValueError("metrics_from_seeds needs the metrics of at least one seed")
    metrics = dict(per_seed[0])
    metrics["map"] = _map_block(map_error)
    metrics["map_build_s"] = map_error.build_s
    metrics["map_cached"] = map_cached
    metrics["wall_s"] = wall_s
    if len(per_seed) > 1:
        metrics["seeds"] = {
            "seeds": [m["seed"] for m in per_seed],
            "final_error_m": [m["final_error_m"] for m in per_seed],
            "open_loop_final_error_m": [m["open_loop_final_error_m"] for m in per_seed],
            "mocap_closed_loop_final_error_m": [
                m["mocap_closed_loop_final_error_m"] for m in per_seed
            ],
            "localization_mean_error_m": [m["localization_mean_error_m"] for m in per_seed],
            "localization_confident_failures": [
                m.get("localization_confident_failures") for m in per_seed
            ],
            "localization_max_error_m": [m["localization_max_error_m"] for m in per_seed],
            "localization_rate_hz": [m["localization_rate_hz"] for m in per_seed],
            "localization_large_error_frames": [
                m["localization_large_error_frames"] for m in per_seed
            ],
            "ball_on_shelf_count": sum(m["ball_on_shelf"] for m in per_seed),
            "open_loop_ball_on_shelf_count": sum(m["open_loop_ball_on_shelf"] for m in per_seed),
            "mocap_ball_on_shelf_count": sum(m["mocap_ball_on_shelf"] for m in per_seed),
            # a record without the physics fields is a kinematic run's: no fall, no margin
            "fell_count": sum(bool(m.get("fell")) for m in per_seed),
            "open_loop_fell_count": sum(bool(m.get("open_loop_fell")) for m in per_seed),
            "mocap_fell_count": sum(bool(m.get("mocap_fell")) for m in per_seed),
            "zmp_margin_measured_min_m": [m.get("zmp_margin_measured_min_m") for m in per_seed],
        }
    return metrics
