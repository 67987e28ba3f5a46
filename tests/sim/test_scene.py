"""Scene YAML: roles and descriptions, validation errors that name the field, seeded jitter."""

import numpy as np
import pytest

from telekit.errors import UserError
from telekit.sim.scene import load_scene, scene_names


def test_scenes_are_data_with_roles_and_descriptions():
    assert {"valve", "pick"} <= set(scene_names())
    valve = load_scene("valve")
    roles = {o.name: o.role for o in valve.objects}
    assert roles["wheel_valve"] == "target"
    assert roles["cone_left"] == roles["cone_right"] == "obstacle"
    assert {"piping", "panel", "pressure_gauge"} <= set(roles)
    assert all(o.description for o in valve.objects)
    pick = load_scene("pick")
    assert pick.object("drill").role == "target" and pick.object("drill").mass_kg > 1.0
    assert pick.zones["place"].contains(np.array([0.85, -0.35, 0.57]))


def test_jitter_is_seeded():
    pick = load_scene("pick")
    a, b, c = pick.jittered(7), pick.jittered(7), pick.jittered(8)
    assert a.object("drill").position_m == b.object("drill").position_m
    assert a.object("drill").position_m != c.object("drill").position_m
    assert a.object("pick_box").position_m == pick.object("pick_box").position_m
    offset = np.subtract(a.object("drill").position_m, pick.object("drill").position_m)
    assert np.all(np.abs(offset) <= pick.jitter_position_m + 1e-12)


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("role: target", "role: treasure"), "role"),
    (lambda t: t.replace("kind: cone", "kind: pyramid"), "kind"),
    (lambda t: t.replace("size: [6.0, 6.0, 0.02]", "size: [6.0, 6.0]"), "size"),
    (lambda t: t.replace("    role: structure\n", "    role: structure\n    colour: red\n", 1),
     "unknown field"),
    (lambda t: t.replace("urdf: objects/wheel_valve.urdf", "urdf: objects/missing.urdf"),
     "not found"),
])
def test_bad_scene_files_name_the_field(tmp_path, edit, message):
    source = load_scene("valve").source
    bad = tmp_path / "bad.yaml"
    (tmp_path / "objects").symlink_to(source.parent / "objects")
    bad.write_text(edit(source.read_text()))
    with pytest.raises(UserError, match=message) as error:
        load_scene(str(bad))
    assert "bad.yaml" in str(error.value)


def test_unknown_scene_lists_valid_names():
    with pytest.raises(UserError, match="valid: .*pick.*valve"):
        load_scene("refinery")


def test_shape_masses_are_kept_and_the_rest_is_split_by_volume():
    import pybullet as pb

    from telekit.sim.sim_robot import SimRobot

    spec = load_scene("pick").object("drill")
    battery = [i for i, s in enumerate(spec.shapes) if s.mass_kg is not None]
    assert battery and spec.shapes[battery[0]].mass_kg == 0.6
    with SimRobot("pick") as robot:
        body = robot.scene_body("drill").body_id
        masses = [pb.getDynamicsInfo(body, link, physicsClientId=robot.client)[0]
                  for link in range(-1, len(spec.shapes) - 1)]
    assert sum(masses) == pytest.approx(spec.mass_kg)
    assert masses[battery[0]] == pytest.approx(0.6)


def test_shape_masses_above_the_object_mass_are_refused(tmp_path):
    source = load_scene("pick").source
    bad = tmp_path / "bad.yaml"
    bad.write_text(source.read_text().replace("mass_kg: 0.6}", "mass_kg: 2.6}"))
    with pytest.raises(UserError, match=r"drill\)\.shapes: the shapes' mass_kg add up to 2.6 kg"):
        load_scene(str(bad))
