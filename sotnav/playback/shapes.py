"""Turn pinocchio visual geometries into meshcat objects placed in their parent-joint frame."""

from __future__ import annotations

import os
from dataclasses import dataclass

import coal
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from sotnav.playback.errors import UnsupportedGeometryError

#: Mesh file extensions meshcat can load, and the loader of each.
MESH_LOADERS = {
    ".stl": mg.StlMeshGeometry.from_file,
    ".dae": mg.DaeMeshGeometry.from_file,
    ".obj": mg.ObjMeshGeometry.from_file,
}

#: Rotation taking three.js cylinders (axis y) to coal cylinders and cones (axis z).
Y_AXIS_TO_Z_AXIS = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)

SUPPORTED = "Box, Sphere, Ellipsoid, Cylinder, Cone, Capsule, or a .stl/.dae/.obj mesh file"


@dataclass(frozen=True)
class VisualPart:
    """One meshcat object of a visual geometry.

    Attributes:
        name: Name of the part, unique within its geometry and free of '/'.
        obj: The meshcat object (geometry + material).
        transform_part_to_joint: (4, 4) placement of the part in its parent-joint frame [m]; may
            hold a scale (mesh files).
    """

    name: str
    obj: mg.Object
    transform_part_to_joint: np.ndarray


def _material(geometry: pin.GeometryObject) -> mg.MeshLambertMaterial:
    rgba = np.clip(np.asarray(geometry.meshColor, dtype=float), 0.0, 1.0)
    rgb = np.round(rgba[:3] * 255.0).astype(int)
    color = int(rgb[0]) << 16 | int(rgb[1]) << 8 | int(rgb[2])
    return mg.MeshLambertMaterial(color=color, opacity=float(rgba[3]))


def _mesh_file_part(geometry: pin.GeometryObject, placement: np.ndarray) -> list[VisualPart]:
    path = geometry.meshPath
    extension = os.path.splitext(path)[1].lower()
    if extension not in MESH_LOADERS:
        raise UnsupportedGeometryError(
            f"visual geometry {geometry.name!r} uses mesh {path!r}; meshcat loads only "
            f"{', '.join(sorted(MESH_LOADERS))} files"
        )
    if not os.path.isfile(path):
        raise UnsupportedGeometryError(
            f"visual geometry {geometry.name!r}: mesh file {path!r} does not exist; check the "
            "package directories given when the model was loaded"
        )
    scale = np.diag([*np.asarray(geometry.meshScale, dtype=float), 1.0])
    mesh = mg.Mesh(MESH_LOADERS[extension](path), _material(geometry))
    return [VisualPart("mesh", mesh, placement @ scale)]


def _translation_z(offset_m: float) -> np.ndarray:
    transform = np.eye(4)
    transform[2, 3] = offset_m
    return transform


def visual_parts(geometry: pin.GeometryObject) -> list[VisualPart]:
    """Meshcat objects drawing one pinocchio geometry, placed in its parent-joint frame.

    Args:
        geometry: A geometry object of a pinocchio GeometryModel.

    Returns:
        The parts (one, or three for a capsule).

    Raises:
        UnsupportedGeometryError: For a shape type or mesh format meshcat cannot draw.
    """
    placement = geometry.placement.homogeneous
    shape = geometry.geometry
    material = _material(geometry)
    if geometry.meshPath and not isinstance(
        shape, coal.Box | coal.Sphere | coal.Ellipsoid | coal.Cylinder | coal.Cone | coal.Capsule
    ):
        return _mesh_file_part(geometry, placement)
    if isinstance(shape, coal.Box):
        return [VisualPart("box", mg.Mesh(mg.Box(2.0 * shape.halfSide), material), placement)]
    if isinstance(shape, coal.Sphere):
        return [VisualPart("sphere", mg.Mesh(mg.Sphere(shape.radius), material), placement)]
    if isinstance(shape, coal.Ellipsoid):
        ellipsoid = mg.Mesh(mg.Ellipsoid(np.asarray(shape.radii)), material)
        return [VisualPart("ellipsoid", ellipsoid, placement)]
    if isinstance(shape, coal.Cylinder):
        cylinder = mg.Mesh(mg.Cylinder(2.0 * shape.halfLength, shape.radius), material)
        return [VisualPart("cylinder", cylinder, placement @ Y_AXIS_TO_Z_AXIS)]
    if isinstance(shape, coal.Cone):
        cone = mg.Cylinder(2.0 * shape.halfLength, radiusTop=0.0, radiusBottom=shape.radius)
        return [VisualPart("cone", mg.Mesh(cone, material), placement @ Y_AXIS_TO_Z_AXIS)]
    if isinstance(shape, coal.Capsule):
        body = mg.Mesh(mg.Cylinder(2.0 * shape.halfLength, shape.radius), material)
        cap = mg.Sphere(shape.radius)
        return [
            VisualPart("body", body, placement @ Y_AXIS_TO_Z_AXIS),
            VisualPart(
                "cap_top", mg.Mesh(cap, material), placement @ _translation_z(shape.halfLength)
            ),
            VisualPart(
                "cap_bottom", mg.Mesh(cap, material), placement @ _translation_z(-shape.halfLength)
            ),
        ]
    raise UnsupportedGeometryError(
        f"visual geometry {geometry.name!r} has shape {type(shape).__name__}, which the meshcat "
        f"export cannot draw; supported: {SUPPORTED}"
    )
