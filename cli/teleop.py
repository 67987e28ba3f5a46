"""``telekit teleop``: the full teleoperation loop in simulation (``--sim``)."""

from __future__ import annotations

import json
from pathlib import Path

import click
from rich.console import Console

from telekit.errors import UserError

__all__ = ["COMMANDS"]


def _condition(no_collision: bool, no_assist: bool, autonomous: bool) -> str:
    from telekit.eval.trial import CONDITIONS

    wanted = (not no_collision, not no_assist, autonomous)
    for name, flags in CONDITIONS.items():
        if flags == wanted:
            return name
    raise UserError("--autonomous needs the collision costs and the grasp frame: drop "
                    "--no-collision / --no-assist")


def _operator_source(spec: str, depth_constant: float | None):
    """``camera`` / ``recording:DIR`` / a live source name → a frames callable."""
    from telekit.operator.sources import SourceOptions, open_source

    source = spec.split(":", 1)[1] if spec.startswith("recording:") else spec
    if spec == "camera":
        source = "realsense"
    frames = open_source(source, SourceOptions(depth_constant_m=depth_constant))
    finished = {"done": False}

    def next_frame(_now_s: float):
        if finished["done"]:
            return None
        try:
            return next(frames)
        except StopIteration:
            finished["done"] = True
            return None

    return next_frame


@click.command("teleop")
@click.option("--sim", "use_sim", is_flag=True, required=True,
              help="Run against the PyBullet testbed (the Spot backend is `telekit spot`).")
@click.option("--task", type=click.Choice(["valve", "pick"]), default="valve", show_default=True,
              help="valve: grasp the wheel and turn it ≥ 90°; pick: move the drill to the zone.")
@click.option("--operator", "operator_spec", default="virtual", show_default=True,
              help="virtual (the modelled person), camera (a RealSense in front of you), "
                   "recording:DIR (an operator RGB-D recording), or any `telekit track` SOURCE.")
@click.option("--prompt", default=None, help="Free-text target (default: the task's, e.g. "
                                             "'wheel valve').")
@click.option("--no-collision", is_flag=True, help="Ablation: no self/environment collision "
                                                   "costs in the controller.")
@click.option("--no-assist", is_flag=True, help="Ablation: no potential-field assistance.")
@click.option("--autonomous", is_flag=True,
              help="The operator hands the grasp to the autonomous mode (two fingers, fist).")
@click.option("--map", "map_source", type=click.Choice(["live", "truth"]), default="live",
              show_default=True, help="live: TSDF/ESDF from the robot cameras; truth: the "
                                      "scene's exact distance field.")
@click.option("--duration", "duration_s", type=click.FloatRange(min=0.1), default=60.0,
              show_default=True, help="Session length in seconds of simulated time.")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seeds scene jitter, the operator's errors and all noise.")
@click.option("--depth-constant", type=float, default=None,
              help="Metres: constant depth for an RGB-only operator camera (debugging).")
@click.option("--gui", is_flag=True, help="Open the PyBullet window (needs a display).")
@click.option("--record", "record_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Folder for the session files (cycles.csv, events.json, "
                                 "summary.json, maps/, cameras/).")
@click.option("--json", "as_json", is_flag=True, help="Print the session summary as JSON.")
def teleop(use_sim: bool, task: str, operator_spec: str, prompt: str | None, no_collision: bool,
           no_assist: bool, autonomous: bool, map_source: str, duration_s: float, seed: int,
           depth_constant: float | None, gui: bool, record_dir: Path | None,
           as_json: bool) -> None:
    """Teleoperate the simulated arm: operator → grounding → map → potential field → MPPI.

    The summary reports success or the failure cause (contact, missed_grasp, timeout), the
    contacts, the simulated and wall durations, the tool's minimum clearance to structure (m),
    the grasp-frame error (m) and the controller's solve time (ms).
    """
    import torch

    from telekit.eval.trial import TrialSpec, run_trial
    from telekit.session_record import SessionRecorder

    torch.set_num_threads(1)
    condition = _condition(no_collision, no_assist, autonomous)
    recorder = SessionRecorder(record_dir) if record_dir is not None else None
    frames = None if operator_spec == "virtual" else _operator_source(operator_spec,
                                                                      depth_constant)
    spec = TrialSpec(task=task, condition=condition, seed=seed, duration_s=duration_s,
                     map_source=map_source)
    result = run_trial(spec, operator_frames=frames, real_time=frames is not None,
                       prompt=prompt, gui=gui,
                       on_perception=None if recorder is None else recorder.on_perception)
    summary = result.summary()
    if recorder is not None:
        recorder.finish(result.log, summary)
    if as_json:
        click.echo(json.dumps(summary))
        return
    console = Console()
    verdict = "[green]success[/]" if result.success else f"[red]{result.outcome}[/]"
    console.print(f"{task} / {condition} (seed {seed}): {verdict} — {result.detail}")
    console.print(f"  simulated {result.sim_time_s:.1f} s in {result.wall_time_s:.1f} s wall; "
                  f"controller {result.solve_ms_median:.1f} ms median, "
                  f"{result.solve_ms_p95:.1f} ms p95")
    if result.grasp_error_m is not None:
        console.print(f"  grasp frame error {result.grasp_error_m * 100:.1f} cm")
    if result.min_clearance_m is not None:
        console.print(f"  minimum tool clearance to structure {result.min_clearance_m:.3f} m")
    for stamp, text in result.events:
        console.print(f"  {stamp:6.2f} s  {text}")


COMMANDS = [("", teleop)]
