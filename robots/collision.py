"""Self-collision pairs and checks on a pinocchio collision model."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def nearest_geometric_ancestor(model: pin.Model, joint_ids_with_geometry: set[int]) -> np.ndarray:
    """For every joint, return the closest strict ancestor that carries collision geometry.

    Args:
        model: Kinematic model.
        joint_ids_with_geometry: Joints that have at least one collision object.

    Returns:
        (njoints,) int array; entry 0 (universe) and joints without such an ancestor map to 0.
    """
    ancestor = np.zeros(model.njoints, dtype=int)
    for joint in range(1, model.njoints):
        parent = model.parents[joint]
        while parent != 0 and parent not in joint_ids_with_geometry:
            parent = model.parents[parent]
        ancestor[joint] = parent
    return ancestor


def add_non_adjacent_pairs(model: pin.Model, collision_model: pin.GeometryModel) -> int:
    """Replace the collision pairs by all pairs of geometries on non-adjacent bodies.

    Two bodies are adjacent when they are the same joint or when one is the closest ancestor
    of the other that carries collision geometry (intermediate bodies without geometry, such as
    the small links between coincident hip axes, are skipped). Adjacent shapes touch at their
    joint by construction, so checking them would report permanent false collisions.

    Args:
        model: Kinematic model the geometry is attached to.
        collision_model: Collision geometry; its pairs are overwritten.

    Returns:
        The number of collision pairs added.
    """
    collision_model.removeAllCollisionPairs()
    objects = collision_model.geometryObjects
    joints = np.array([obj.parentJoint for obj in objects], dtype=int)
    ancestor = nearest_geometric_ancestor(model, set(joints.tolist()))
    count = 0
    for i in range(len(objects)):
        for j in range(i + 1, len(objects)):
            a, b = int(joints[i]), int(joints[j])
            if a == b or ancestor[a] == b or ancestor[b] == a:
                continue
            collision_model.addCollisionPair(pin.CollisionPair(i, j))
            count += 1
    return count


def colliding_pairs(
    model: pin.Model, collision_model: pin.GeometryModel, q: np.ndarray
) -> list[tuple[str, str]]:
    """Return the names of the geometry pairs in collision at configuration ``q``.

    Args:
        model: Kinematic model.
        collision_model: Collision geometry with its collision pairs.
        q: (nq,) configuration.

    Returns:
        (first, second) geometry names of every colliding pair; empty when collision-free.
    """
    data = model.createData()
    geometry_data = collision_model.createData()
    pin.computeCollisions(model, data, collision_model, geometry_data, np.asarray(q), False)
    names = [obj.name for obj in collision_model.geometryObjects]
    result = []
    for index, pair in enumerate(collision_model.collisionPairs):
        if geometry_data.collisionResults[index].isCollision():
            result.append((names[pair.first], names[pair.second]))
    return result
