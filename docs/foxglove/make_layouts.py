#!/usr/bin/env python3
"""Generates the two episode layouts from one panel list:

- toddler_episode.layout.json: Foxglove's current layout format, built with the
  official `foxglove-sdk` layout builders (`{"version": 1, "content": ...}`).
- toddler_episode.lichtblick.layout.json: the older exported format
  (`configById` + mosaic `layout`) that Lichtblick reads. Its /robot_description
  topic entry is hidden by default, so the layout turns it on explicitly.

Run with the validators' venv (tests/bags/setup.sh installs foxglove-sdk):
    tests/bags/.venv/bin/python docs/foxglove/make_layouts.py [OUT_DIR]
tests/bags/selftest.sh regenerates both into a temp dir and requires them to
equal the committed files.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

FIXED_FRAME = "world"
FOLLOW_FRAME = "base_link"
# nao_sim's world -> ground on /tf_static: the grid lies on the (tilted) ground.
GRID_FRAME = "ground"

# (panel id, title, [(message path, label)]): every plot of the layout.
PLOTS: list[tuple[str, str, list[tuple[str, str]]]] = [
    (
        "reward",
        "Reward terms (Eq. 30)",
        [("/reward.r_height", "r_height"), ("/reward.r_acc", "r_acc"), ("/reward.r_distance", "r_distance"), ("/reward.r", "r")],
    ),
    (
        "foot",
        "Foot pressure (N)",
        [("/foot_pressure.left_total", "left"), ("/foot_pressure.right_total", "right")],
    ),
    (
        "ar",
        "AR / GAR",
        [("/policy.ar", "AR (policy)"), ("/policy.gar", "GAR"), ("/episode_summary.ar", "AR (summary)")],
    ),
    # The actor's θ; the critic's θ9 grows to ~1e5 and would flatten them.
    ("theta", "θ (actor)", [(f"/policy.theta[{i}]", n) for i, n in enumerate(["θ1", "θ2", "θ3", "θ4", "θ5", "θ6", "θp1", "θp2"])]),
    ("critic", "θ9 (critic, terminal basis)", [("/policy.theta[8]", "θ9")]),
    ("distance", "Distance walked along the slope (m)", [("/ground_truth.distance", "distance")]),
    ("cpg_z", "CPG outputs z", [(f"/cpg_state.z[{i}]", n) for i, n in enumerate(["L flexor", "L extensor", "R flexor", "R extensor"])]),
    (
        "cpg_offsets",
        "Joint offsets (rad)",
        [
            (f"/cpg_state.offsets[{i}]", f"{side} {j}")
            for i, (side, j) in enumerate((s, j) for s in "LR" for j in ["hip pitch", "knee", "ankle pitch", "hip roll", "ankle roll"])
        ],
    ),
]
# The plots, two per row: (left, right) panel ids.
ROWS = [("reward", "foot"), ("ar", "theta"), ("critic", "distance"), ("cpg_z", "cpg_offsets")]
COLORS = ["#4e98e2", "#f5774d", "#61cbff", "#b5cc37", "#c17ef2", "#f7df71", "#5cd6a9", "#e36b9b", "#a0a0a0", "#ffa600"]


def foxglove_layout() -> str:
    import foxglove.layouts as L

    three = L.ThreeDeePanel(
        title="NAO (URDF from /robot_description, animated by /tf)",
        config=L.ThreeDeeConfig(
            fixed_frame=FIXED_FRAME,
            follow_tf=FOLLOW_FRAME,
            follow_mode="follow-position",
            topics={"/robot_description": L.BaseRendererUrdfTopicSettings(visible=True, control_mode="transforms", display_mode="visual")},
            layers={
                "grid": L.BaseRendererGridLayerSettings(
                    visible=True, layer_id="foxglove.Grid", frame_id=GRID_FRAME, size=4, divisions=40, line_width=1, color="#248eff80"
                )
            },
            camera_state=L.ThreeDeeCameraState(distance=1.6, perspective=True, phi=65, theta_offset=45, target_offset=(0, 0, 0)),
        ),
    )

    def plot(pid: str):
        _, title, series = next(p for p in PLOTS if p[0] == pid)
        return L.PlotPanel(
            title=title,
            config=L.PlotConfig(
                paths=[
                    L.PlotSeries(value=v, label=lab, enabled=True, color=COLORS[i % len(COLORS)], timestamp_method="receiveTime")
                    for i, (v, lab) in enumerate(series)
                ],
                show_legend=True,
                legend_display="floating",
                show_x_axis_labels=True,
                show_y_axis_labels=True,
                is_synced=True,
                x_axis_val="timestamp",
            ),
        )

    rows = [L.SplitItem(content=L.SplitContainer(direction="row", items=[L.SplitItem(content=plot(a)), L.SplitItem(content=plot(b))])) for a, b in ROWS]
    layout = L.Layout(
        content=L.SplitContainer(
            direction="row",
            items=[L.SplitItem(proportion=0.9, content=three), L.SplitItem(proportion=1.1, content=L.SplitContainer(direction="column", items=rows))],
        )
    )
    return json.dumps(json.loads(layout.to_json()), indent=2, ensure_ascii=False) + "\n"


def lichtblick_layout() -> str:
    config: dict[str, dict] = {
        "3D!toddler": {
            "foxglovePanelTitle": "NAO (URDF from /robot_description, animated by /tf)",
            "cameraState": {
                "distance": 1.6,
                "perspective": True,
                "phi": 65,
                "thetaOffset": 45,
                "target": [0, 0, 0],
                "targetOffset": [0, 0, 0],
                "targetOrientation": [0, 0, 0, 1],
                "fovy": 45,
                "near": 0.01,
                "far": 5000,
            },
            # Lichtblick derives the fixed frame as the root of the TF tree
            # (`world` in toddler bags); it renders in and follows base_link.
            "followMode": "follow-position",
            "followTf": FOLLOW_FRAME,
            "scene": {},
            "transforms": {},
            # Hidden by default in Lichtblick (Urdfs.ts DEFAULT_SETTINGS.visible = false).
            "topics": {"/robot_description": {"visible": True, "displayMode": "visual"}},
            "layers": {
                "grid": {
                    "visible": True,
                    "frameLocked": True,
                    "label": "Grid",
                    "instanceId": "grid",
                    "layerId": "foxglove.Grid",
                    "frameId": GRID_FRAME,
                    "size": 4,
                    "divisions": 40,
                    "lineWidth": 1,
                    "color": "#248eff80",
                    "position": [0, 0, 0],
                    "rotation": [0, 0, 0],
                    "order": 1,
                }
            },
            "publish": {
                "type": "point",
                "poseTopic": "/move_base_simple/goal",
                "pointTopic": "/clicked_point",
                "poseEstimateTopic": "/initialpose",
                "poseEstimateXDeviation": 0.5,
                "poseEstimateYDeviation": 0.5,
                "poseEstimateThetaDeviation": 0.26179939,
            },
            "imageMode": {},
        }
    }
    for pid, title, series in PLOTS:
        config[f"Plot!{pid}"] = {
            "foxglovePanelTitle": title,
            "paths": [
                {"value": v, "label": lab, "enabled": True, "color": COLORS[i % len(COLORS)], "timestampMethod": "receiveTime"}
                for i, (v, lab) in enumerate(series)
            ],
            "showXAxisLabels": True,
            "showYAxisLabels": True,
            "showLegend": True,
            "legendDisplay": "floating",
            "showPlotValuesInLegend": False,
            "isSynced": True,
            "xAxisVal": "timestamp",
            "sidebarDimension": 240,
        }
    rows = [{"first": f"Plot!{a}", "second": f"Plot!{b}", "direction": "row", "splitPercentage": 50} for a, b in ROWS]

    def column(items: list) -> dict:
        """Equal-height rows as nested two-way splits (the mosaic's form)."""
        if len(items) == 1:
            return items[0]
        return {"first": items[0], "second": column(items[1:]), "direction": "column", "splitPercentage": round(100 / len(items), 1)}

    plots = column(rows)
    layout = {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {"first": "3D!toddler", "second": plots, "direction": "row", "splitPercentage": 45},
    }
    return json.dumps(layout, indent=2, ensure_ascii=False) + "\n"


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
    out.mkdir(parents=True, exist_ok=True)
    (out / "toddler_episode.layout.json").write_text(foxglove_layout(), encoding="utf-8")
    (out / "toddler_episode.lichtblick.layout.json").write_text(lichtblick_layout(), encoding="utf-8")
    print(f"wrote {out / 'toddler_episode.layout.json'} and {out / 'toddler_episode.lichtblick.layout.json'}")


if __name__ == "__main__":
    main()
