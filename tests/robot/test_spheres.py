"""The collision spheres cover every collision primitive of their link."""

import numpy as np

from telekit.geometry.primitives import Primitive
from telekit.robot.model import load_robot_model, urdf_collision_shapes


def test_spheres_cover_link_collision_geometry(rng):
    model = load_robot_model()
    spheres = model.spheres
    shapes = urdf_collision_shapes(model.urdf_path)
    assert set(spheres.links) == set(shapes) - {"body"}
    for link in spheres.links:
        mask = np.array([name == link for name in spheres.link_names])
        centres, radii = spheres.centers_link_m[mask], spheres.radii_m[mask]
        for kind, size, link_T_shape in shapes[link]:
            surface = Primitive(kind, size, link_T_shape).sample_surface(300, rng)
            gap = np.min(np.linalg.norm(surface[:, None] - centres[None], axis=-1) - radii, axis=1)
            assert gap.max() <= 1e-3, f"{link} {kind}: surface point {gap.max() * 1000:.1f} mm out"


def test_sphere_description_is_consistent():
    spheres = load_robot_model().spheres
    assert spheres.buffer_m >= 0
    assert np.all(spheres.radii_m > 0)
    pairs = spheres.self_collision_pairs()
    names = np.array(spheres.link_names)
    assert np.all(names[pairs[:, 0]] != names[pairs[:, 1]])
    assert ("arm_link_el0", "arm_link_el1") in spheres.ignore_pairs
    checked = {(names[i], names[j]) for i, j in pairs}
    assert ("arm_link_sh0", "arm_link_wr1") in checked
