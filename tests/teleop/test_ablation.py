"""Ablation bookkeeping (Wilson intervals, seeds, JSON shape) and a reduced run end to end."""

import json

import pytest
from click.testing import CliRunner
from telekit.cli.main import cli

from telekit.errors import UserError
from telekit.eval.ablation import (
    AblationPlan,
    aggregate,
    plan_trials,
    run_ablation,
    wilson_interval,
)


def test_wilson_interval_known_values():
    assert wilson_interval(5, 5) == pytest.approx((0.5655, 1.0), abs=1e-3)
    assert wilson_interval(0, 5) == pytest.approx((0.0, 0.4345), abs=1e-3)
    assert wilson_interval(48, 50) == pytest.approx((0.8654, 0.9889), abs=1e-3)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_trials_are_paired_and_seeded():
    specs = plan_trials(AblationPlan(trials=3, tasks=("valve",), conditions=("teleop", "full"),
                                     seed=10))
    assert [(s.condition, s.seed) for s in specs] == [
        ("teleop", 10), ("teleop", 11), ("teleop", 12), ("full", 10), ("full", 11), ("full", 12)]
    with pytest.raises(UserError, match="--conditions"):
        plan_trials(AblationPlan(conditions=("teleop+magic",)))


def test_the_pf_reading_reaches_every_trial_and_the_summary():
    plan = AblationPlan(trials=2, tasks=("valve", "pick"), conditions=("full",),
                        pf="accumulated")
    assert {s.pf for s in plan_trials(plan)} == {"accumulated"}
    assert aggregate(plan, [])["pf"] == "accumulated"
    assert AblationPlan().pf == "static"  # the default is Eq. (pf) as written


def test_aggregate_counts_successes_and_causes():
    plan = AblationPlan(trials=2, tasks=("valve",), conditions=("full",))
    results = [{"task": "valve", "condition": "full", "success": True, "outcome": "success",
                "sim_time_s": 10.0, "wall_time_s": 5.0},
               {"task": "valve", "condition": "full", "success": False, "outcome": "contact",
                "sim_time_s": 4.0, "wall_time_s": 2.0}]
    cell = aggregate(plan, results)["conditions"]["full"]["valve"]
    assert cell["successes"] == 1 and cell["trials"] == 2
    assert cell["failures"] == {"contact": 1, "missed_grasp": 0, "timeout": 0}
    assert cell["ci95"] == [round(v, 3) for v in wilson_interval(1, 2)]


@pytest.mark.sim
def test_reduced_ablation_runs_in_worker_processes(tmp_path):
    result = CliRunner().invoke(cli, [
        "eval", "ablation", "--trials", "1", "--tasks", "valve", "--conditions", "teleop,full",
        "--duration", "2", "--map", "truth", "--workers", "2", "--json", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    for condition in ("teleop", "full"):
        cell = summary["conditions"][condition]["valve"]
        assert cell["trials"] == 1 and set(cell["failures"]) == {"contact", "missed_grasp",
                                                                 "timeout"}
    assert summary["seed"] == 0
    assert (tmp_path / "ablation.png").is_file() and (tmp_path / "trials.json").is_file()


@pytest.mark.sim
def test_ablation_on_a_local_ray_instance_matches_the_local_run():
    ray = pytest.importorskip("ray")  # the dev install has it (`telekit[cluster]` for users)
    plan = AblationPlan(trials=1, tasks=("valve",), conditions=("full",), duration_s=2.0,
                        map_source="truth")
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        on_ray = run_ablation(plan, ray_address="auto")
    finally:
        ray.shutdown()
    local = run_ablation(plan, workers=1)
    keys = ("task", "condition", "seed", "outcome", "sim_time_s", "grasp_error_m",
            "min_clearance_m")
    assert [{k: r[k] for k in keys} for r in on_ray] == [{k: r[k] for k in keys} for r in local]


def test_ray_without_a_cluster_is_a_clear_error():
    pytest.importorskip("ray")
    result = CliRunner().invoke(cli, ["eval", "ablation", "--trials", "1", "--tasks", "valve",
                                      "--ray", "auto"])
    assert result.exit_code == 1
    assert "--ray auto: no Ray cluster to join" in result.output
