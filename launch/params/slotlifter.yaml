# Generated from slotlifter_node.node.params.NodeParams (NodeParams().to_ros_yaml()).
/**:
  ros__parameters:
    rig_file: calibration/rigs/sim-tabletop-4cam.yaml  # rig YAML: camera names, poses, intrinsics, workspace
    # camera_names: []  # cameras to use, by rig-file name; empty = every camera of the rig
    checkpoint: models/slotlifter-tabletop.pt  # trained model checkpoint (.pt)
    device: cpu  # torch device for inference; one of ['cpu', 'cuda']
    render_size: 0  # square resolution masks and depth are rendered at; 0 = the pipeline's default [0, 1024]
    inference_threads: 0  # torch CPU threads for inference; 0 = torch's default (all cores) [0, 256]
    precision: auto  # network float type; auto = bfloat16 where the device has it natively, else float32; one of ['auto', 'float32', 'bfloat16']
    use_measured_depth: true  # where a camera sends depth: clouds from it, and its table pixels are background
    fine_points: 8  # samples per ray of the second render pass, near the coarse surfaces; 0 = whole rays, as one pass [0, 256]
    depth_segments: true  # where every camera sends depth: objects are its connected surfaces above the table, divided among the slots
    refine_masks: false  # snap each camera's slot masks to its image's colour edges (helps where masks come from the slots, not depth)
    surface_masks: false  # where a camera sends depth: read its slot masks on a short segment around the measured surface, not along whole rays
    image_topic: '{camera}/image_raw'  # input image topic template (sensor_msgs/Image)
    camera_info_topic: '{camera}/camera_info'  # input CameraInfo topic template; overrides the rig's intrinsics
    depth_topic: ''  # input depth topic template (sensor_msgs/Image 16UC1 mm or 32FC1 m, registered to the colour image); empty = none
    objects_topic: slotlifter/objects  # slotlifter_msgs/SlotObjectArray output
    cloud_topic: slotlifter/cloud  # sensor_msgs/PointCloud2 of all objects
    labels_topic: slotlifter/labels/{camera}  # per-camera label image (0 = background, else track id)
    detections_topic: slotlifter/detections  # vision_msgs/Detection3DArray output
    markers_topic: slotlifter/markers  # visualization_msgs/MarkerArray boxes for RViz
    diagnostics_topic: /diagnostics  # diagnostic_msgs/DiagnosticArray (absolute, as diagnostic_aggregator expects)
    frame_id: ''  # world frame of the outputs; empty = the rig file's frame_id
    label_encoding: 16UC1  # label image encoding (mono8 holds track ids up to 255); one of ['16UC1', 'mono8']
    sync_slop_s: 0.02  # largest stamp spread within one frame set, seconds [0.0, 1.0]
    sync_queue_size: 10  # images kept per camera while waiting for a match [1, 1000]
    camera_timeout_s: 1.0  # a camera silent this long (by stamps; > one frame period) is reported missing, not waited for [0.01, 60.0]
    min_cameras: 2  # fewest cameras a frame set may have [1, 64]
    inference_queue_length: 2  # frame sets waiting for inference; when full the OLDEST is dropped [1, 100]
    image_qos_reliability: best_effort  # image/camera_info subscription reliability; one of ['reliable', 'best_effort']
    image_qos_depth: 5  # image subscription history depth (keep last) [1, 1000]
    image_qos_durability: volatile  # image subscription durability; one of ['volatile', 'transient_local']
    output_qos_reliability: reliable  # output publisher reliability; one of ['reliable', 'best_effort']
    output_qos_depth: 10  # output publisher history depth (keep last) [1, 1000]
    output_qos_durability: volatile  # output publisher durability; one of ['volatile', 'transient_local']
    diagnostics_period_s: 1.0  # seconds between diagnostics messages [0.05, 60.0]
    rate_window_s: 5.0  # window over which input/output rates and latencies are measured [0.5, 600.0]
