"""The tuning procedure of the KITTI preset's integrity monitor, on frames 0–24 only.

Only the first half of the clip is seen (the cases of :func:`_kitti_cases.tuning_cases`: the odd
frames 1–23 localized in a map of the even frames 0–24, and frames 2, 6, ..., 22 in a map of
every 4th frame, at full resolution and 320 px); ``bench/localization_robustness.py`` scores on
cases whose frames 25–50 this procedure never saw. Those frames are the repository's subset
(``tests/data/kitti_odometry_06_f000-024``), so the procedure runs from a fresh clone.

The localizer runs with the checks off (covariance uncalibrated, every threshold open); on the
frames localized within the alert limit (0.10 m: the failures are the checks' business, not the
calibration's):

1. the covariance model ``k · Σ_LM + diag(s_p², s_p², s_p², s_r², s_r², s_r²)`` maximizes the
   Gaussian likelihood of the 6-DoF local-frame errors (grid search over k, s_p, s_r);
2. the constant-velocity prediction's noise ``Q(d) = diag((a_p + κ_p d²)², (a_r + κ_r d²)²)``
   (d the extrapolated motion) maximizes the likelihood of the innovations ``log(x̂⁻¹ x̂_pred)``
   (their position and heading, as the prior check tests them) with
   ``S = Σ + 4 Σ_last + Σ_prev + Q(d)``;
3. the coverage and depth thresholds are the smallest values seen, less a margin
   (``CELL_MARGIN`` cells, a factor ``DEPTH_MARGIN``), and the fewest inliers of a trusted
   estimate is ``INLIER_MARGIN`` of the fewest seen, per resolution;
4. the separation threshold is the largest value seen times ``SEPARATION_MARGIN`` (the presets
   keep that test off: it caught nothing the other checks did not, at five times their cost;
   see ``localization.presets``).

It prints the values ``localization.presets`` holds (``KITTI_INTEGRITY``).

With ``--indoor``, the same procedure tunes the indoor preset's monitor (``INDOOR_INTEGRITY``)
on the vision runs of the demo's tuning seeds (``INDOOR_TUNING_SEEDS``: 100 and 101, through the
full IK, the map of the demo's mapping run), never on seeds 0-19, the ones ``sotnav demo --seeds
20`` and ``bench/demo_seeds.py`` report. There
the motion prior is the vision plugin's predicted pose (its last estimate's world_M_odom times
the odometry camera pose): step 2 fits its noise per frame, ``S = Σ + Σ_last + n Q_pred``.

Run: ``.venv/bin/python bench/tune_localization.py [--data DIR | --indoor]`` (DIR: a KITTI
folder with frames 0–24 and poses.txt).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
from pathlib import Path

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

# bench/ holds a script named like the package: the package must come first, bench/ last
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent))
sys.path.append(str(_HERE))
sys.path.append(str(_HERE.parent / "tests"))  # tests/data_paths.py: where the KITTI data is

from _kitti_cases import ALERT_LIMIT_M, ImageSource, MapCache, run_case, tuning_cases  # noqa: E402
from data_paths import kitti_subset  # noqa: E402

from localization.integrity import (  # noqa: E402
    CovarianceModel,
    IntegrityParameters,
    pose_difference,
)
from localization.kitti import KittiSequence  # noqa: E402
from localization.pose import PoseParameters  # noqa: E402
from localization.presets import kitti_params  # noqa: E402

CELL_MARGIN = 2  # cells below the fewest seen [-]
DEPTH_MARGIN = 1.2  # factor below the smallest depth ratio seen [-]
SEPARATION_MARGIN = 2.0  # factor above the largest separation statistic seen [-]
INLIER_MARGIN = 0.5  # fraction of the fewest inliers seen [-]
SCALES = np.geomspace(0.25, 64.0, 41)
POSITION_FLOORS_M = np.linspace(0.0, 0.04, 41)
ROTATION_FLOORS_RAD = np.radians(np.linspace(0.0, 0.5, 26))
MOTION_SIGMAS_M = np.linspace(0.0, 0.04, 41)
MOTION_GROWTHS_PER_M = np.linspace(0.0, 0.02, 41)  # [m / m²]
MOTION_SIGMAS_RAD = np.radians(np.linspace(0.0, 0.5, 26))
MOTION_GROWTHS_RAD = np.radians(np.linspace(0.0, 0.05, 26))  # [rad / m²]

#: Every check open: what the procedure measures (the covariance uncalibrated).
OPEN = IntegrityParameters(
    max_position_sigma_m=1e9,
    max_heading_sigma_rad=1e9,
    prior_chi2=math.inf,
    jump_horizon_frames=0,
    separation_chi2=1e12,
    separation_min_inliers=12,
)


def local_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(6,) error of an estimate in its local frame: ``log(x̂⁻¹ x)`` to first order."""
    return pose_difference(estimate, truth)


def gaussian_nll(errors: np.ndarray, covariances: np.ndarray) -> float:
    """Σ log det C + eᵀ C⁻¹ e over (N, n) errors and (N, n, n) covariances."""
    sign, logdet = np.linalg.slogdet(covariances)
    if np.any(sign <= 0):
        return math.inf
    solved = np.linalg.solve(covariances, errors[..., None])[..., 0]
    return float(logdet.sum() + np.einsum("ni,ni->", errors, solved))


def fit_covariance(
    errors: np.ndarray, raw: np.ndarray, projections: np.ndarray | None = None
) -> CovarianceModel:
    """Maximum-likelihood (scale, position floor, rotation floor) on a grid, of (N, 6) errors
    and (N, 6, 6) covariances, or of their projections on (N, n, 6) estimated directions."""
    best = (math.inf, None)
    eye_p = np.diag([1.0, 1, 1, 0, 0, 0])
    eye_r = np.diag([0.0, 0, 0, 1, 1, 1])
    if projections is not None:
        errors = np.einsum("nij,nj->ni", projections, errors)
        project = lambda c: np.einsum("nij,njk,nlk->nil", projections, c, projections)  # noqa: E731
        raw, eye_p, eye_r = (
            project(raw),
            project(np.broadcast_to(eye_p, raw.shape)),
            project(np.broadcast_to(eye_r, raw.shape)),
        )
    for scale in SCALES:
        for floor_p in POSITION_FLOORS_M:
            for floor_r in ROTATION_FLOORS_RAD:
                covariances = scale * raw + floor_p**2 * eye_p + floor_r**2 * eye_r
                nll = gaussian_nll(errors, covariances)
                if nll < best[0]:
                    best = (nll, (scale, floor_p, floor_r))
    scale, floor_p, floor_r = best[1]
    return CovarianceModel(float(scale), float(floor_p), float(floor_r))


def planar_projections(samples: list[dict], up: np.ndarray) -> np.ndarray:
    """(N, 3, 6) the 3-DoF mode's estimated directions (planar x, y and yaw) in each estimate's
    local frame: the fixed ones (z, roll, pitch, from the robot's kinematics) are not the
    refinement's."""
    from localization.lm_kernels import planar_mapping
    from localization.pose_refinement import plane_basis

    basis = np.ascontiguousarray(plane_basis(up))
    return np.array(
        [
            planar_mapping(np.ascontiguousarray(s["result"].transform_camera_to_world), up, basis).T
            for s in samples
        ]
    )


def fit_motion(
    innovations: np.ndarray, base: np.ndarray, distances: np.ndarray, up_camera: np.ndarray
) -> tuple[float, float, float, float]:
    """Maximum-likelihood (a_p [m], κ_p [m/m²], a_r [rad], κ_r [rad/m²]) of the
    constant-velocity prediction's noise: the position block and the heading (the rotation
    about the (N, 3) camera-frame up axes), each on its own grid."""
    heading = np.einsum("ni,ni->n", innovations[:, 3:], up_camera)[:, None]
    heading_base = np.einsum("ni,nij,nj->n", up_camera, base[:, 3:, 3:], up_camera)
    fitted = []
    for values, block_base, floors, growths in (
        (innovations[:, :3], base[:, :3, :3], MOTION_SIGMAS_M, MOTION_GROWTHS_PER_M),
        (heading, heading_base[:, None, None], MOTION_SIGMAS_RAD, MOTION_GROWTHS_RAD),
    ):
        dim = values.shape[1]
        best = (math.inf, (0.0, 0.0))
        for floor in floors:
            for growth in growths:
                sigma = floor + growth * distances**2
                covariances = block_base + sigma[:, None, None] ** 2 * np.eye(dim)
                nll = gaussian_nll(values, covariances)
                if nll < best[0]:
                    best = (nll, (float(floor), float(growth)))
        fitted += best[1]
    return tuple(fitted)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, default=None, help="KITTI folder (frames 0-24)")
    parser.add_argument("--indoor", action="store_true", help="tune the indoor preset instead")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    if args.indoor:
        if args.data is not None:
            parser.error("--data applies to KITTI only; drop it with --indoor")
        tune_indoor()
        return
    data = args.data or kitti_subset()
    sequence = KittiSequence.open(data)
    images = ImageSource(sequence)
    maps = MapCache(images)
    full = sequence.stereo.width
    rows = []  # (error6, raw covariance, innovation, (raw Σ_last, raw Σ_prev), distance, outcome)
    for case in tuning_cases(full):
        params = kitti_params(images.rig(case.images_width_px).width / full)[1]
        params = dataclasses.replace(params, integrity=OPEN)
        previous: list = []
        for outcome in run_case(case, images, maps, params, with_orb=False):
            result = outcome.result
            if not result.usable:
                previous = []
                continue
            truth = images.truth(case, outcome.frame)
            innovation = base = step = None
            if len(previous) == 2 and result.status.name != "VO":
                older, last = previous
                predicted = last.transform_camera_to_world @ (
                    np.linalg.inv(older.transform_camera_to_world) @ last.transform_camera_to_world
                )
                innovation = pose_difference(result.transform_camera_to_world, predicted)
                base = (last.covariance, older.covariance)
                step = np.linalg.norm(
                    last.transform_camera_to_world[:3, 3] - older.transform_camera_to_world[:3, 3]
                )
                if os.environ.get("TUNE_VERBOSE"):
                    print(
                        f"  {case.name} {outcome.frame}: step {step:.2f} m, innovation "
                        f"{100 * np.linalg.norm(innovation[:3]):.2f} cm "
                        f"{np.degrees(np.linalg.norm(innovation[3:])):.3f} deg, err "
                        f"{100 * outcome.error_m:.2f} cm"
                    )
            if result.status.name != "VO":
                rows.append(
                    (
                        local_error(result.transform_camera_to_world, truth),
                        result.covariance,
                        innovation,
                        base,
                        step,
                        outcome,
                        case.images_width_px,
                    )
                )
            previous = [*previous[-1:], result]
        print(f"{case.name}: {len(case.frames)} frames localized")
    good = [row for row in rows if row[5].error_m <= ALERT_LIMIT_M]
    print(f"{len(rows)} map-based estimates, {len(good)} within {ALERT_LIMIT_M:g} m (the fit's)")
    errors = np.array([row[0] for row in good])
    raw = np.array([row[1] for row in good])
    model = fit_covariance(errors, raw)
    calibrated = np.array([model.apply(c) for c in raw])
    nees = np.einsum(
        "ni,ni->n",
        errors[:, :3],
        np.linalg.solve(calibrated[:, :3, :3], errors[:, :3, None])[..., 0],
    )
    print(
        f"covariance: scale {model.scale:.3g}, position floor {100 * model.position_floor_m:.2f} "
        f"cm, rotation floor {math.degrees(model.rotation_floor_rad):.3f} deg; position NEES on "
        f"the fit's frames: mean {nees.mean():.2f} (3 ideal), within 3 sigma "
        f"{np.mean(nees <= 14.16):.0%}"
    )
    with_prior = [row for row in good if row[2] is not None]
    innovations = np.array([row[2] for row in with_prior])
    bases = np.array(
        [
            model.apply(row[1]) + 4 * model.apply(row[3][0]) + model.apply(row[3][1])
            for row in with_prior
        ]
    )
    distances = np.array([row[4] for row in with_prior])
    up = np.asarray(kitti_params(1.0)[1].pose.up_axis_world)
    up_camera = np.array(
        [row[5].result.transform_camera_to_world[:3, :3].T @ up for row in with_prior]
    )
    motion = fit_motion(innovations, bases, distances, up_camera)
    print(
        f"constant-velocity noise ({len(with_prior)} innovations): 1 sigma {100 * motion[0]:.2f} "
        f"cm + {100 * motion[1]:.3f} cm/m² d², {math.degrees(motion[2]):.3f} deg + "
        f"{math.degrees(motion[3]):.4f} deg/m² d²"
    )
    for label, width in (("full", full), ("320", 320)):
        counts = [row[5].result.num_inliers for row in good if row[6] == width]
        print(
            f"inliers at {label} resolution: fewest {min(counts)}, so min_inliers "
            f"{int(INLIER_MARGIN * min(counts))}"
        )
    cells = min(row[5].result.integrity.occupied_cells for row in good)
    depth = min(row[5].result.integrity.depth_ratio for row in good)
    separation = max(
        row[5].result.integrity.separation_chi2
        for row in good
        if math.isfinite(row[5].result.integrity.separation_chi2)
    )
    print(
        f"geometry: fewest cells {cells}, smallest depth ratio {depth:.2f}; separation: largest "
        f"chi2 {separation / model.scale:.1f} (calibrated)"
    )
    print(
        "KITTI_INTEGRITY = IntegrityParameters("
        f"covariance=CovarianceModel({model.scale:.3g}, {model.position_floor_m:.4f}, "
        f"{model.rotation_floor_rad:.5f}), min_occupied_cells={max(cells - CELL_MARGIN, 0)}, "
        f"min_depth_ratio={max(depth / DEPTH_MARGIN, 1.0):.2f}, "
        f"motion_sigma_m={motion[0]:.4f}, motion_sigma_per_m2={motion[1]:.5f}, "
        f"motion_sigma_rad={motion[2]:.5f}, motion_sigma_rad_per_m2={motion[3]:.6f}, "
        f"separation_chi2={SEPARATION_MARGIN * separation / model.scale:.1f})"
    )


INDOOR_TUNING_SEEDS = (100, 101)
PREDICTION_SIGMAS_M = np.linspace(0.0, 0.03, 61)
PREDICTION_SIGMAS_RAD = np.radians(np.linspace(0.0, 1.0, 51))


def indoor_samples(seeds: tuple[int, ...]) -> tuple[list[dict], PoseParameters]:
    """Per-frame samples of the demo's vision run on ``seeds``, the monitor open, and the
    demo localizer's pose parameters."""
    from localization.localizer import StereoLocalizer
    from sotnav.experiments.mapping_run import load_or_build_room_map
    from sotnav.experiments.paper import DemoParameters, PaperExperiment
    from sotnav.world import load_world
    from walking.control.executors import StackExecutor

    params = DemoParameters()
    world = load_world(params.world)
    room_map = load_or_build_room_map(world, params.mapping_run)
    experiment = PaperExperiment(world, room_map, params)
    experiment.localizer_params = dataclasses.replace(experiment.localizer_params, integrity=OPEN)
    samples: list[dict] = []
    for seed in seeds:
        sensor = experiment.vision_sensor(seed)
        localizer: StereoLocalizer = sensor._inner.localizer
        inner = localizer.localize
        calls: list[dict] = []

        def localize(left, right, predicted_pose=None, inner=inner, calls=calls):
            result = inner(left, right, predicted_pose)
            last = next((c for c in reversed(calls) if c["result"].usable), None)
            since = next(
                (i for i, c in enumerate(reversed(calls), 1) if c["result"].usable), len(calls) + 1
            )
            calls.append(
                {
                    "result": result,
                    "prediction": predicted_pose,
                    "last_covariance": None if last is None else last["result"].covariance,
                    "frames": since,
                }
            )
            return result

        localizer.localize = localize
        executor = StackExecutor(experiment.walking_stack())
        experiment.simulation(seed, executor, True, [sensor]).run()
        for call, truth in zip(calls, sensor.log.truth, strict=True):
            if call["result"].usable and call["result"].status.name != "VO":
                samples.append(dict(call, truth=truth))
        print(f"seed {seed}: {len(calls)} frames localized")
    return samples, experiment.localizer_params.pose


def fit_prediction(
    innovations: np.ndarray, base: np.ndarray, frames: np.ndarray, up_camera: np.ndarray
) -> tuple[float, float]:
    """Maximum-likelihood (σ_p [m], σ_r [rad]) per frame of a caller's prediction: position
    block and heading, each on its own grid."""
    heading = np.einsum("ni,ni->n", innovations[:, 3:], up_camera)[:, None]
    heading_base = np.einsum("ni,nij,nj->n", up_camera, base[:, 3:, 3:], up_camera)
    fitted = []
    for values, block_base, sigmas in (
        (innovations[:, :3], base[:, :3, :3], PREDICTION_SIGMAS_M),
        (heading, heading_base[:, None, None], PREDICTION_SIGMAS_RAD),
    ):
        dim = values.shape[1]
        best = (math.inf, 0.0)
        for sigma in sigmas:
            covariances = block_base + (sigma**2 * frames)[:, None, None] * np.eye(dim)
            nll = gaussian_nll(values, covariances)
            if nll < best[0]:
                best = (nll, float(sigma))
        fitted.append(best[1])
    return fitted[0], fitted[1]


def tune_indoor() -> None:
    """The procedure on the demo's tuning seeds (see the module docstring)."""
    samples, pose_params = indoor_samples(INDOOR_TUNING_SEEDS)
    errors = np.array(
        [local_error(s["result"].transform_camera_to_world, s["truth"]) for s in samples]
    )
    distance = np.linalg.norm(errors[:, :3], axis=1)
    good = [s for s, d in zip(samples, distance, strict=True) if d <= ALERT_LIMIT_M]
    print(f"{len(samples)} map-based estimates, {len(good)} within {ALERT_LIMIT_M:g} m (the fit's)")
    errors = np.array(
        [local_error(s["result"].transform_camera_to_world, s["truth"]) for s in good]
    )
    raw = np.array([s["result"].covariance for s in good])
    up = np.asarray(pose_params.up_axis_world, dtype=float)
    projections = planar_projections(good, up) if pose_params.mode == "3dof" else None
    model = fit_covariance(errors, raw, projections)
    calibrated = np.array([model.apply(c) for c in raw])
    if projections is None:
        projections = np.broadcast_to(np.eye(6)[:3], (len(good), 3, 6))
    planar = np.einsum("nij,nj->ni", projections, errors)
    planar_cov = np.einsum("nij,njk,nlk->nil", projections, calibrated, projections)
    nees = np.einsum("ni,ni->n", planar, np.linalg.solve(planar_cov, planar[..., None])[..., 0])
    print(
        f"covariance: scale {model.scale:.3g}, position floor {100 * model.position_floor_m:.2f} "
        f"cm, rotation floor {math.degrees(model.rotation_floor_rad):.3f} deg; NEES of the "
        f"estimated directions ({pose_params.mode}: x, y, yaw in 3dof) on the fit's frames: "
        f"mean {nees.mean():.2f} (3 ideal), within 3 sigma {np.mean(nees <= 14.16):.0%}"
    )
    with_prior = [
        s for s in good if s["prediction"] is not None and s["last_covariance"] is not None
    ]
    innovations = np.array(
        [
            pose_difference(s["result"].transform_camera_to_world, s["prediction"])
            for s in with_prior
        ]
    )
    bases = np.array(
        [
            model.apply(s["result"].covariance) + model.apply(s["last_covariance"])
            for s in with_prior
        ]
    )
    frames = np.array([s["frames"] for s in with_prior], dtype=float)
    up_camera = np.array([s["result"].transform_camera_to_world[:3, :3].T @ up for s in with_prior])
    sigma_m, sigma_rad = fit_prediction(innovations, bases, frames, up_camera)
    print(
        f"prediction noise ({len(with_prior)} innovations): {100 * sigma_m:.2f} cm, "
        f"{math.degrees(sigma_rad):.3f} deg per frame"
    )
    fewest = min(s["result"].num_inliers for s in good)
    print(f"inliers: fewest {fewest}, so min_inliers {int(INLIER_MARGIN * fewest)}")
    cells = min(s["result"].integrity.occupied_cells for s in good)
    depth = min(s["result"].integrity.depth_ratio for s in good)
    separations = [
        s["result"].integrity.separation_chi2
        for s in good
        if math.isfinite(s["result"].integrity.separation_chi2)
    ]
    separation = max(separations) / model.scale if separations else math.inf
    print(
        f"geometry: fewest cells {cells}, smallest depth ratio {depth:.2f}; separation: "
        f"largest chi2 {separation:.1f} (calibrated)"
    )
    print(
        "INDOOR_INTEGRITY = IntegrityParameters("
        f"covariance=CovarianceModel({model.scale:.3g}, {model.position_floor_m:.4f}, "
        f"{model.rotation_floor_rad:.5f}), min_occupied_cells={max(cells - CELL_MARGIN, 0)}, "
        f"min_depth_ratio={max(depth / DEPTH_MARGIN, 1.0):.2f}, "
        f"prediction_sigma_m={sigma_m:.4f}, prediction_sigma_rad={sigma_rad:.5f}, "
        f"separation_chi2={SEPARATION_MARGIN * separation:.1f})"
    )


if __name__ == "__main__":
    main()
