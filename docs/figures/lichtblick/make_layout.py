# Writes serve/vantage-layout.json (a Lichtblick layout: 3D + Plot + Raw Messages + Log)
import json
pc = lambda color, size: {"visible": True, "colorMode": "flat", "colorField": "z", "flatColor": color, "pointSize": size, "pointShape": "circle", "decayTime": 0}
three = {
  "cameraState": {"perspective": True, "distance": 0.95, "phi": 60, "thetaOffset": 30,
                  "targetOffset": [0.0, 0.05, 0.15], "target": [0, 0, 0], "targetOrientation": [0, 0, 0, 1],
                  "fovy": 45, "near": 0.01, "far": 100},
  "followMode": "follow-pose",
  "followTf": "world",
  "scene": {"transforms": {"showLabel": True, "labelSize": 0.02, "axisScale": 0.3, "lineWidth": 1, "enablePreloading": True}},
  "transforms": {},
  "topics": {
    "/fusion/object": pc("#ff6a00ff", 5),
    "/fusion/table": pc("#9e9e9e80", 3),
    "/fusion/unexplored": pc("#2f80ff59", 3),
    "/fusion/plane": {"visible": True},
    "/grasp/candidates": {"visible": True},
    "/grasp/chosen": {"visible": True},
    "/policy/moves": {"visible": True},
  },
  "layers": {"grid": {"visible": True, "frameLocked": True, "label": "Grid", "instanceId": "grid",
                      "layerId": "foxglove.Grid", "frameId": "world", "size": 1, "divisions": 20, "lineWidth": 1,
                      "color": "#248eff66", "position": [0, 0, 0], "rotation": [0, 0, 0], "order": 1}},
  "publish": {"type": "point", "poseTopic": "/move_base_simple/goal", "pointTopic": "/clicked_point",
              "poseEstimateTopic": "/initialpose", "poseEstimateXDeviation": 0.5,
              "poseEstimateYDeviation": 0.5, "poseEstimateThetaDeviation": 0.26179939},
  "imageMode": {},
}
plot = {"paths": [
          {"value": f"/arm/joints.joints[{i}].position", "enabled": True, "timestampMethod": "receiveTime", "label": f"joint{i+1}"}
          for i in range(6)] + [
          {"value": "/vantage/cycle.fusion_ms", "enabled": True, "timestampMethod": "receiveTime", "label": "/vantage/cycle.fusion_ms"}],
        "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True, "legendDisplay": "left",
        "showPlotValuesInLegend": False, "isSynced": True, "xAxisVal": "timestamp", "sidebarDimension": 240,
        "yAxisLabel": "rad / ms", "lichtblickPanelTitle": "/arm/joints positions + /vantage/cycle.fusion_ms"}
raw = {"diffEnabled": False, "diffMethod": "custom", "diffTopicPath": "", "showFullMessageForDiff": False,
       "topicPath": "/vantage/execution", "expansion": "all"}
log = {"searchTerms": [], "minLogLevel": 1, "topicToRender": "/log"}
layout = {
  "configById": {"3D!vantage": three, "Plot!vantage": plot, "RawMessages!vantage": raw, "RosOut!vantage": log},
  "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1},
  "layout": {"direction": "row", "splitPercentage": 62, "first": "3D!vantage",
             "second": {"direction": "column", "splitPercentage": 40, "first": "Plot!vantage",
                        "second": {"direction": "column", "splitPercentage": 60, "first": "RawMessages!vantage", "second": "RosOut!vantage"}}},
}
json.dump(layout, open("serve/vantage-layout.json", "w"), indent=2)
print("wrote serve/vantage-layout.json")

# The second layout (shoot_raw.js): the raw depth cloud in the 3D panel, and
# every stage's latency per cycle in the plot (a run recorded with --record-raw).
three["topics"]["/camera/cloud"] = {"visible": True, "colorMode": "colormap", "colorMap": "turbo", "colorField": "z",
                                    "pointSize": 3, "pointShape": "circle", "decayTime": 0}
three["topics"]["/fusion/unexplored"]["visible"] = False
three["topics"]["/fusion/table"]["visible"] = False
plot["paths"] = [{"value": f"/vantage/cycle.{k}", "enabled": True, "timestampMethod": "receiveTime", "label": k}
                 for k in ["render_ms", "sensor_send_ms", "fusion_ms", "grasp_ms"]] + \
                [{"value": f"/vantage/direction.{k}", "enabled": True, "timestampMethod": "receiveTime", "label": k}
                 for k in ["encoder_ms", "policy_ms"]]
plot["yAxisLabel"] = "ms"
plot["lichtblickPanelTitle"] = "each stage per cycle (/vantage/cycle, /vantage/direction)"
raw["topicPath"] = "/vantage/cycle"
json.dump(layout, open("serve/vantage-layout-raw.json", "w"), indent=2)
print("wrote serve/vantage-layout-raw.json")
