#!/usr/bin/env python3
"""Writes assets/foxglove/locoman-layout.json, the Foxglove layout for LocoMan runs (import it
in Foxglove: Layouts → Import from file), with PyPI's `foxglove-sdk` layout classes, so the file
follows Foxglove's own layout format:

* a 3D panel that follows the robot's base (`/tf`, the robot's shapes on `/robot`, the scene's
  objects on `/scene`),
* plots of the grippers' tracking error, the measured foot forces and the commanded against the
  estimated forward speed,
* the commander's mode and the command source as state transitions,
* the run's `/log` events.

    python3 -m pip install foxglove-sdk && python3 tools/foxglove/make_layout.py
"""
import json
import pathlib

from foxglove.layouts import (
    Layout, LogConfig, LogPanel, PlotConfig, PlotPanel, PlotSeries, SplitContainer, SplitItem,
    StateTransitionsConfig, StateTransitionsPanel, StateTransitionsSeries, ThreeDeeConfig,
    ThreeDeePanel,
)


def plot(title, series):
    return PlotPanel(
        title=title,
        config=PlotConfig(
            paths=[PlotSeries(value=v, label=l, enabled=True) for v, l in series],
            show_legend=True,
            legend_display="top",
            is_synced=True,
        ),
    )


three_d = ThreeDeePanel(
    title="LocoMan",
    config=ThreeDeeConfig(follow_tf="base", fixed_frame="world", follow_mode="follow-position"),
)
gripper = plot("gripper error (mm)", [
    ("/locoman/controller.gripper_error_mm[0]", "right"),
    ("/locoman/controller.gripper_error_mm[1]", "left"),
])
feet = plot("foot forces (N)", [
    (f"/locoman/sensors.foot_force[{k}]", leg) for k, leg in enumerate(["FR", "FL", "RR", "RL"])
])
speed = plot("forward speed (m/s)", [
    ("/locoman/controller.velocity_command[0]", "commanded"),
    ("/locoman/base.estimate.linear_velocity_b[0]", "estimated"),
    ("/locoman/base.truth.linear_velocity_b[0]", "true (sim)"),
])
modes = StateTransitionsPanel(
    title="mode",
    config=StateTransitionsConfig(
        paths=[
            StateTransitionsSeries(value="/locoman/controller.mode", label="mode"),
            StateTransitionsSeries(value="/locoman/controller.source", label="command"),
        ],
        is_synced=True,
    ),
)
log = LogPanel(title="events", config=LogConfig())

layout = Layout(
    content=SplitContainer(
        direction="row",
        items=[
            SplitItem(proportion=0.5, content=SplitContainer(
                direction="column",
                items=[SplitItem(proportion=0.75, content=three_d), SplitItem(proportion=0.25, content=log)],
            )),
            SplitItem(proportion=0.5, content=SplitContainer(
                direction="column",
                items=[
                    SplitItem(proportion=0.25, content=gripper),
                    SplitItem(proportion=0.25, content=feet),
                    SplitItem(proportion=0.25, content=speed),
                    SplitItem(proportion=0.25, content=modes),
                ],
            )),
        ],
    )
)
out = pathlib.Path(__file__).resolve().parents[2] / "assets/foxglove/locoman-layout.json"
text = layout.to_json()
out.write_text(json.dumps(json.loads(text), indent=2) + "\n")
print(f"wrote {out}")
