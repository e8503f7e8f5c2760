"""The mapping run: the robot walks the room with its cameras on, and the prior map is built.

The robot walks the experiment's corridor (start -> goal, planned with the world's obstacles)
through the full walking stack, without drift, so its odom frame is the world and the walk's
kinematics give the true camera pose of every stereo pair. Pairs are captured every
``frame_step_ticks`` control ticks (the ideal renderer's pairs, or with realistic imaging those
of the simulated cameras: the mapping run's own lighting and noise, motion blur along the
camera's velocity from consecutive configurations, rectified with the calibration the localizer
believes; see :mod:`sotnav.experiments.head_imaging`). The map builder
(:mod:`sotnav.experiments.map_builders`) turns them into the map in the world frame: from the
known poses of its keyframes (the default) or by SLAM registered onto the walk (the paper's).
The map's error against the truth is measured afterwards (keyframe camera positions, and map
points against the rendered depth).

Maps are cached under ``$SOTNAV_CACHE/maps`` (default ``~/.cache/sotnav/maps``), keyed by a
hash of the world file contents, of the mapping parameters (the builder's kind included) and of
the source code that builds the map (the localization package, the renderer and the walking
stack), so a map built by older code is never reused.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from localization.errors import LocalizationError
from localization.map_io import load_map, map_to_bytes
from localization.presets import indoor_slam_params
from localization.prior_map import PriorMap
from robots import load_robot
from sotnav.core.fileio import check_writable, write_atomically
from sotnav.core.validation import check_fields
from sotnav.experiments.errors import ExperimentParameterError
from sotnav.experiments.head_cameras import HeadCameras
from sotnav.experiments.head_imaging import HeadImaging
from sotnav.experiments.map_builders import KnownPoseMapping, MapBuilder, builder_name
from sotnav.experiments.walk_plan import PaperWalkParameters, plan_paper_walk
from sotnav.world import World, WorldRenderer, points_in_camera, project_points, visible
from sotnav.world.imaging import ImagingParameters
from walking.whole_body.walking_stack import WalkingStack

CACHE_FORMAT = 2  # bump when the cached content or its meaning changes
logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class MappingRunParameters:
    """Settings of the mapping run.

    Attributes:
        walk: The walk (planning and gaze) of the mapping run.
        frame_step_ticks: Control ticks between two SLAM frames [-] (24 ticks = 0.12 s).
        max_features: Corners per image of the SLAM front end [-].
        keyframe_translation_m: Camera motion that makes a keyframe [m].
        local_keyframes: Keyframes of the tracked local map and adjustment window [-].
        depth_check_keyframes: Keyframes whose rendered depth checks the map points [-].
        robot: The robot that walks (``robots.load_robot``), with its head stereo rig
            (:class:`HeadCameras`).
        imaging: How the head cameras' images are made (the mapping run's draw).
        builder: How the pairs become the map (:mod:`sotnav.experiments.map_builders`).
    """

    walk: PaperWalkParameters = field(default_factory=PaperWalkParameters)
    frame_step_ticks: int = 24
    max_features: int = 800
    keyframe_translation_m: float = 0.15
    local_keyframes: int = 3
    depth_check_keyframes: int = 8
    robot: str = "hrp2"
    imaging: ImagingParameters = field(default_factory=ImagingParameters)
    builder: MapBuilder = field(default_factory=KnownPoseMapping)

    def __post_init__(self) -> None:
        builder_name(self.builder)
        if not isinstance(self.robot, str) or not self.robot:
            raise ExperimentParameterError(
                f"MappingRunParameters.robot={self.robot!r} must be a robot name (e.g. 'hrp2')"
            )
        if not isinstance(self.walk, PaperWalkParameters):
            raise ExperimentParameterError(
                f"MappingRunParameters.walk must be a PaperWalkParameters, got "
                f"{type(self.walk).__name__}"
            )
        if not isinstance(self.imaging, ImagingParameters):
            raise ExperimentParameterError(
                f"MappingRunParameters.imaging must be an ImagingParameters, got "
                f"{type(self.imaging).__name__}"
            )
        same = {"integer": True, "error": ExperimentParameterError}
        check_fields(
            self, ("frame_step_ticks", "local_keyframes", "depth_check_keyframes"), low=1, **same
        )
        check_fields(self, ("max_features",), low=50, **same)
        check_fields(
            self,
            ("keyframe_translation_m",),
            low=0.0,
            low_open=True,
            unit="m",
            error=ExperimentParameterError,
        )


@dataclass(frozen=True)
class MapError:
    """The map against the truth (all in metres).

    Attributes:
        keyframe_position_mean_m: Mean keyframe camera position error [m].
        keyframe_position_max_m: Largest keyframe camera position error [m].
        frame_position_mean_m: Mean position error over every frame the builder used [m].
        point_depth_median_m: Median |map point depth − rendered depth| in checked keyframes [m].
        point_depth_p90_m: 90th percentile of the same [m].
        num_points: Map points [-].
        num_keyframes: Keyframes [-].
        num_frames: Frames the builder used [-].
        build_s: Wall time of the mapping run (walk, rendering and map building) [s].
        registration_scale: Scale of the similarity that registered a SLAM map onto the
            mapping walk [-] (1: SLAM got the scale right; see
            :mod:`sotnav.experiments.map_registration`); None for a map built at known poses.
        builder: The map builder's name (``map_builders.MAP_BUILDERS``).
    """

    keyframe_position_mean_m: float
    keyframe_position_max_m: float
    frame_position_mean_m: float
    point_depth_median_m: float
    point_depth_p90_m: float
    num_points: int
    num_keyframes: int
    num_frames: int
    build_s: float
    registration_scale: float | None
    builder: str


@dataclass(frozen=True)
class RoomMap:
    """A prior map of a room with its error report.

    Attributes:
        prior_map: The map.
        error: Its error against the truth.
        cached: Whether it was read from the cache.
        path: The cache file.
    """

    prior_map: PriorMap
    error: MapError
    cached: bool
    path: Path


def cache_directory() -> Path:
    """``$SOTNAV_CACHE/maps``, or ``~/.cache/sotnav/maps``."""
    root = os.environ.get("SOTNAV_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "sotnav"
    return base / "maps"


def check_cache_directory(directory: Path, from_environment: bool) -> None:
    """Create the cache folder and really create (then remove) a file in it, before a build.

    A map build takes minutes: an unwritable cache must fail before it, not after. ``os.access``
    is not enough (it says yes for root on ``/proc`` or ``/sys``).

    Args:
        directory: The cache folder.
        from_environment: Whether it comes from ``$SOTNAV_CACHE`` (or its default), to name in
            the message.

    Raises:
        ExperimentParameterError: Naming the folder, where it comes from, and how to fix it.
    """
    try:
        directory.mkdir(parents=True, exist_ok=True)
        check_writable(directory / ".sotnav-write-check")
    except OSError as problem:
        reason = os.strerror(problem.errno) if problem.errno else str(problem)
        if not from_environment:
            where, fix = "cache_dir", "pass a writable cache_dir"
        elif os.environ.get("SOTNAV_CACHE"):
            where = f"SOTNAV_CACHE={os.environ['SOTNAV_CACHE']}, plus /maps"
            fix = "set SOTNAV_CACHE to a writable folder"
        else:
            where = "the default, SOTNAV_CACHE is not set"
            fix = "set SOTNAV_CACHE to a writable folder"
        raise ExperimentParameterError(
            f"map cache folder {directory} ({where}) cannot be written ({reason}); {fix}"
        ) from None


def map_cache_key(world: World, params: MappingRunParameters) -> str:
    """Hash (hex, 24 characters) of the world file, the mapping parameters and the map code.

    Raises:
        ExperimentParameterError: If the world was not loaded from a file (nothing to hash).
    """
    if world.source_path is None:
        raise ExperimentParameterError(
            f"world {world.name!r} has no source file; load it with sotnav.world.load_world"
        )
    digest = hashlib.sha256()
    digest.update(f"sotnav-map-cache/{CACHE_FORMAT}\n".encode())
    digest.update(Path(world.source_path).read_bytes())
    digest.update(json.dumps(asdict(params), sort_keys=True, default=str).encode())
    digest.update(builder_name(params.builder).encode())
    for source in _map_builder_sources():
        digest.update(source.read_bytes())
    return digest.hexdigest()[:24]


def _map_builder_sources() -> list[Path]:
    """The source files whose code decides the map's content (sorted, for a stable hash)."""
    import localization
    import sotnav.world
    import walking.parameters
    import walking.pattern.generator
    import walking.whole_body.walking_stack
    from sotnav.experiments import head_cameras, head_imaging, map_builders, map_registration

    files = [*Path(localization.__file__).parent.glob("*.py")]
    files += [*Path(sotnav.world.__file__).parent.rglob("*.py"), Path(__file__)]
    files += [Path(head_imaging.__file__), Path(head_cameras.__file__)]
    files += [Path(map_registration.__file__), Path(map_builders.__file__)]
    files += [*Path(walking.parameters.__file__).parent.glob("*.py")]
    files += [
        Path(walking.whole_body.walking_stack.__file__),
        Path(walking.pattern.generator.__file__),
    ]
    return sorted(files)


def _positions_error(estimated: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.linalg.norm(estimated[:, :3, 3] - truth[:, :3, 3], axis=1)


def _point_depth_errors(
    prior_map: PriorMap, true_poses: np.ndarray, renderer: WorldRenderer, count: int
) -> np.ndarray:
    """|depth of each observed map point in the TRUE keyframe camera − rendered depth| [m]."""
    errors = []
    picks = np.unique(np.linspace(0, prior_map.num_keyframes - 1, count).round().astype(int))
    cam = renderer.camera
    for k in picks:
        rows = slice(prior_map.keyframe_offsets[k], prior_map.keyframe_offsets[k + 1])
        points = prior_map.points_world[prior_map.observation_point[rows]]
        pose = true_poses[k]
        seen = visible(cam, points, pose)
        if not np.any(seen):
            continue
        depth_image = renderer.render(pose, with_depth=True).depth_m
        uv = project_points(cam, points[seen], pose)
        z = points_in_camera(points[seen], pose)[:, 2]
        cols = np.clip(np.rint(uv[:, 0]).astype(int), 0, cam.width - 1)
        rows_px = np.clip(np.rint(uv[:, 1]).astype(int), 0, cam.height - 1)
        rendered = depth_image[rows_px, cols]
        finite = np.isfinite(rendered)
        errors.append(np.abs(z[finite] - rendered[finite]))
    return np.concatenate(errors) if errors else np.zeros(0)


def _camera_twist(cameras: HeadCameras, q: np.ndarray, tick: int, dt_s: float) -> np.ndarray:
    """(6,) body twist of the left camera over control tick ``tick`` [m/s, rad/s] (zero at 0)."""
    if tick == 0:
        return np.zeros(6)
    before = pin.SE3(cameras.left_transform(q[tick - 1]))
    after = pin.SE3(cameras.left_transform(q[tick]))
    return pin.log6(before.actInv(after)).vector / dt_s


def build_room_map(
    world: World,
    params: MappingRunParameters,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[PriorMap, MapError]:
    """Walk the mapping run, render the stereo pairs and build the map (no cache).

    Args:
        world: The room.
        params: Mapping-run settings.
        progress: Called with (frames done, frames total).

    Raises:
        SlamError: If SLAM loses track (too little texture along the path).
        MapError: If no point could be triangulated.
    """
    import time

    start = time.perf_counter()
    robot = load_robot(params.robot)
    cameras = HeadCameras(robot)
    walk = plan_paper_walk(world, params.walk, robot)
    stack = WalkingStack(robot, gaze_point_world=np.asarray(params.walk.gaze_point_world))
    log = stack.track(walk.trajectory)
    ticks = np.arange(0, len(log.q), params.frame_step_ticks)
    poses = np.array([cameras.transforms(log.q[k]) for k in ticks])  # (F, 2, 4, 4)
    renderer = WorldRenderer(world, cameras.camera)
    imaging = HeadImaging(world, cameras, params.imaging)
    camera = imaging.mapping_camera()

    def capture(index: int) -> tuple[np.ndarray, np.ndarray]:
        left, right = poses[index]
        if camera is None:
            view = renderer.render_stereo(left, right)
            left_image, right_image = view.left.image, view.right.image
        else:
            twist = _camera_twist(cameras, log.q, ticks[index], walk.trajectory.dt_s)
            pair = camera.capture(left, twist)
            left_image, right_image = pair.left, pair.right
        if imaging.rectifier is not None:
            left_image, right_image = imaging.rectifier.rectify(left_image, right_image)
        return left_image, right_image

    slam_params = indoor_slam_params(
        params.max_features, params.keyframe_translation_m, params.local_keyframes
    )
    true_left = poses[:, 0]
    frames = params.builder.frames(true_left, slam_params)
    done = [0]

    def on_frame(_frame_id: int) -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], len(frames))

    built = params.builder.build(true_left, frames, capture, imaging.stereo, slam_params, on_frame)
    prior_map = built.prior_map
    keyframe_error = _positions_error(prior_map.keyframe_poses, true_left[prior_map.keyframe_ids])
    frame_error = _positions_error(built.frame_poses, true_left[built.frame_ids])
    depth_error = _point_depth_errors(
        prior_map, true_left[prior_map.keyframe_ids], renderer, params.depth_check_keyframes
    )
    if depth_error.size == 0:
        depth_error = np.array([np.inf])
    error = MapError(
        keyframe_position_mean_m=float(keyframe_error.mean()),
        keyframe_position_max_m=float(keyframe_error.max()),
        frame_position_mean_m=float(frame_error.mean()),
        point_depth_median_m=float(np.median(depth_error)),
        point_depth_p90_m=float(np.percentile(depth_error, 90)),
        num_points=int(prior_map.num_points),
        num_keyframes=int(prior_map.num_keyframes),
        num_frames=len(built.frame_ids),
        build_s=time.perf_counter() - start,
        registration_scale=built.registration_scale,
        builder=builder_name(params.builder),
    )
    return prior_map, error


def load_or_build_room_map(
    world: World,
    params: MappingRunParameters,
    cache_dir: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    log: Callable[[str], None] = logger.warning,
) -> RoomMap:
    """The cached map of ``world`` for ``params``, built (and cached) when missing or corrupt.

    The map and its error report are stored side by side (``<key>.map``, ``<key>.json``), each
    written atomically; the report is written last, so a map without report is rebuilt.
    """
    directory = cache_dir or cache_directory()
    key = map_cache_key(world, params)
    map_path = directory / f"{world.name}-{key}.map"
    report_path = map_path.with_suffix(".json")
    if map_path.exists() and report_path.exists():
        try:
            prior_map = load_map(map_path)
            error = MapError(**json.loads(report_path.read_text(encoding="utf-8")))
            return RoomMap(prior_map, error, True, map_path)
        except (LocalizationError, ValueError, TypeError, OSError) as problem:
            log(f"map cache entry {map_path} is unreadable ({problem}); rebuilding it")
    check_cache_directory(directory, cache_dir is None)
    prior_map, error = build_room_map(world, params, progress)
    payload = map_to_bytes(prior_map)
    write_atomically(map_path, lambda stream: stream.write(payload))
    report = json.dumps(asdict(error), indent=2).encode()
    write_atomically(report_path, lambda stream: stream.write(report))
    return RoomMap(prior_map, error, False, map_path)
