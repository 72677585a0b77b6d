# A real rig: OAK cameras (one device per rig camera), a serial trigger board, the perception
# node and the example grasp client, without ROS:
#
#     slotlifter launch launch/robot_oak.yaml [--checkpoint models/...pt]
#
# Calibrate first (README, "Calibrating a rig"): `slotlifter calibrate run ... --out
# calibration/rigs/robot-oak.yaml`; the camera names below are that rig file's names.
transport: inprocess
params_file: params/slotlifter.yaml
parameters:
  rig_file: calibration/rigs/robot-oak.yaml
  depth_topic: "{camera}/depth/image_rect"   # the cameras with depth: true send their stereo depth
processes: [oak_rig, node, grasp_client]
# the cameras: slotlifter_calibration.oak.OakSourceConfig / OakCameraConfig fields
oak:
  fps: 15.0
  use_factory_intrinsics: false   # true: K and distortion from each device's factory calibration
  intrinsics_tolerance: 0.01      # rig file vs factory K further apart than this is reported
  cameras:                        # device_id: run `slotlifter launch` once, the error lists them
    - {camera: left, device_id: "18443010D1E4F50F00", depth: true, external_trigger: true}
    - {camera: right, device_id: "18443010C1A2B40F00", depth: true, external_trigger: true}
    - {camera: top, device_id: "1844301021D3C50F00", depth: false, external_trigger: true}
  trigger:                        # omit for free-running cameras (frames grouped by time stamp)
    port: /dev/serial/by-id/usb-slotlifter_trigger-if00
    baudrate: 115200
