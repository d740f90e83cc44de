#!/usr/bin/env python3
"""Writes layouts/foxglove.json, the Foxglove layout for our bags and the live view
(`rcm bringup --foxglove`), with foxglove-sdk's layout types: the 3D panel (the robot from
/robot_description posed by /tf, the planner's markers: RCM and safety spheres, port normal,
start/goal tip spheres, planned tip path, table, torso), a plot of the RCM error against the
tolerance, and the trajectory status over time and as its last message.

    python scripts/foxglove_layout.py [--check]   # --check: exit 1 if the file is not up to date
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import foxglove.layouts as fl

LAYOUT = Path(__file__).resolve().parents[1] / "layouts" / "foxglove.json"
STATUS = "/iiwa/trajectory_status"
# TrajectoryStatus.state: IDLE, EXECUTING, SUCCEEDED, PREEMPTED, REJECTED, CANCELED, ABORTED
STATES = ("idle", "executing", "succeeded", "preempted", "rejected", "canceled", "aborted")
COLOURS = ("#888888", "#2f80ed", "#27ae60", "#f2994a", "#eb5757", "#f2c94c", "#9b51e0")


def three_d() -> fl.ThreeDeePanel:
    return fl.ThreeDeePanel(
        title="robot, port and plan",
        config=fl.ThreeDeeConfig(
            follow_tf="world",
            fixed_frame="world",
            camera_state=fl.ThreeDeeCameraState(
                distance=2.5,
                perspective=True,
                phi=60.0,
                theta_offset=-60.0,
                target=(0.6, 0.4, 0.3),
            ),
            topics={
                "/robot_description": fl.BaseRendererUrdfTopicSettings(
                    visible=True, control_mode="transforms"
                ),
                "/rcm_planner/markers": fl.BaseRendererRosMarkerTopicSettings(visible=True),
            },
            layers={"grid": fl.BaseRendererGridLayerSettings(layer_id="foxglove.Grid")},
        ),
    )


def rcm_plot() -> fl.PlotPanel:
    return fl.PlotPanel(
        title="RCM error against the tolerance [m]",
        config=fl.PlotConfig(
            paths=[
                fl.PlotSeries(value="/rcm_planner/rcm_error.data", label="RCM error"),
                fl.PlotSeries(
                    value="/rcm_planner/rcm_tolerance.data",
                    label="tolerance",
                    color="#eb5757",
                    line_style="dashed",
                ),
            ],
            min_y_value=0.0,
            show_legend=True,
            y_axis_label="m",
        ),
    )


def status() -> fl.SplitContainer:
    states = fl.StateTransitionsDiscreteCustomStates(
        states=[
            fl.StateTransitionsDiscreteCustomState(value=str(i), label=name, color=colour)
            for i, (name, colour) in enumerate(zip(STATES, COLOURS))
        ]
    )
    return fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(
                content=fl.StateTransitionsPanel(
                    title="trajectory status",
                    config=fl.StateTransitionsConfig(
                        paths=[
                            fl.StateTransitionsSeries(
                                value=f"{STATUS}.state", label="state", custom_states=states
                            )
                        ]
                    ),
                )
            ),
            fl.SplitItem(
                content=fl.RawMessagesPanel(
                    title="last status (goal, reason)",
                    config=fl.RawMessagesConfig(topic_path=STATUS),
                )
            ),
        ],
    )


def layout() -> dict:
    right = fl.SplitContainer(
        direction="column",
        items=[fl.SplitItem(proportion=1.2, content=rcm_plot()), fl.SplitItem(content=status())],
    )
    content = fl.SplitContainer(
        direction="row",
        items=[fl.SplitItem(proportion=1.6, content=three_d()), fl.SplitItem(content=right)],
    )
    return json.loads(fl.Layout(content=content).to_json())


def main(argv: list[str]) -> int:
    text = json.dumps(layout(), indent=2) + "\n"
    if "--check" in argv:
        current = LAYOUT.read_text() if LAYOUT.is_file() else ""
        if current != text:
            print(f"{LAYOUT} is not up to date: run python scripts/foxglove_layout.py")
            return 1
        return 0
    LAYOUT.parent.mkdir(exist_ok=True)
    LAYOUT.write_text(text)
    print(f"wrote {LAYOUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
