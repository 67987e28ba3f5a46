"""The controller YAML: shipped defaults load, unknown keys are named."""

from __future__ import annotations

import pytest

from telekit.control.config import ControllerConfig, load_controller_config
from telekit.errors import UserError


def test_shipped_yaml_equals_paper_defaults():
    config = load_controller_config()
    assert config.mppi.particles == 400 and config.mppi.horizon == 24
    assert config.mppi.dt_s == 0.02
    assert config.assist.activation_radius_m == 0.4 and config.assist.k_att == 0.2
    assert config == ControllerConfig()


def test_unknown_key_is_named(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("costs:\n  world_collision:\n    wieght: 3\n")
    with pytest.raises(UserError, match="costs.world_collision.*'wieght'"):
        load_controller_config(path)


def test_wrong_type_is_named():
    with pytest.raises(UserError, match="mppi.particles"):
        ControllerConfig.from_dict({"mppi": {"particles": "many"}})


@pytest.mark.parametrize("name, extra", [("control_pf_mouth.yaml", set()),
                                         ("control_pf_ray.yaml", {"grasp_inset_m"})])
def test_the_pf_configs_change_only_the_accumulated_fields_attractor(name, extra):
    import dataclasses

    from telekit.control.config import DEFAULT_CONFIG_PATH

    variant = load_controller_config(DEFAULT_CONFIG_PATH.parent / name)
    shipped = load_controller_config()
    keys = {"grasp_point_tool_m", "funnel_standoff_m", "funnel_slope", "max_draw_speed_m_s",
            "max_roll_error_rad"} | extra
    assert {k for k, v in dataclasses.asdict(variant.assist).items()
            if v != getattr(shipped.assist, k)} == keys
    assert dataclasses.replace(variant, assist=shipped.assist) == shipped


def test_the_hold_config_is_the_ray_config_with_the_closed_claw_activation():
    import dataclasses

    from telekit.control.config import DEFAULT_CONFIG_PATH

    hold = load_controller_config(DEFAULT_CONFIG_PATH.parent / "control_pf_ray_hold.yaml")
    ray = load_controller_config(DEFAULT_CONFIG_PATH.parent / "control_pf_ray.yaml")
    assert hold.costs.world_collision.approach_when_closed
    assert not ray.costs.world_collision.approach_when_closed
    world = dataclasses.replace(hold.costs.world_collision, approach_when_closed=False)
    assert dataclasses.replace(hold, costs=dataclasses.replace(hold.costs,
                                                               world_collision=world)) == ray
