# ROS-free launch of the live simulated rig, the perception node and the example grasp client:
#
#     slotlifter launch launch/sim_rig.yaml [--checkpoint models/...pt] [--transport zenoh]
#
# transport: inprocess runs all three in this one process; zenoh runs each in its own process,
# speaking rmw_zenoh's wire format on loopback (ROS 2 tools running rmw_zenoh see the topics).
transport: inprocess
# node parameters: a ROS 2 params file (relative to this file), then overrides of single fields
params_file: params/slotlifter.yaml
parameters:
  render_size: 32
  depth_topic: "{camera}/depth/image_rect"   # the simulated cameras are RGB-D; "" = colour only
# the simulated rig: frame sets per second, image width (pixels), how many (0 = until Ctrl-C)
rig:
  rate_hz: 2.0
  width: 64
  frame_sets: 10
  seed: 0
zenoh_endpoint: tcp/127.0.0.1:7447
processes: [sim_rig, node, grasp_client]
