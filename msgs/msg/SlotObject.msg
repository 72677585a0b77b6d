# One object found by the slotlifter perception node in one synchronised frame set.
# Every position and length is in metres, in the header.frame_id of the SlotObjectArray
# that carries it (the world/rig frame of the rig file).

# Id kept across frame sets while the object stays in view; 0 is reserved for the background
# and never used for an object.
uint32 track_id

# Index of the model slot the object came from in this frame set. It changes between frame
# sets; track_id does not. Two objects share a slot where depth shows that slot's surfaces
# apart.
uint32 slot

# How sure the model is that this is one object, in [0, 1].
float32 confidence

# Mean of the object's points, metres.
geometry_msgs/Point centroid

# Oriented bounding box in the style of vision_msgs/BoundingBox3D: box_center is the box's
# centre (metres) and orientation (its axes); box_size is the full edge length along each
# of the box's own axes, metres.
geometry_msgs/Pose box_center
geometry_msgs/Vector3 box_size

# The object's fused points, with the same fields as the node's PointCloud2 output:
# float32 x, y, z (metres), float32 rgb (packed 0x00RRGGBB, PCL convention),
# uint32 object_id (= track_id), float32 confidence (per point, [0, 1]).
sensor_msgs/PointCloud2 cloud

# Names of the cameras in which the object's mask is non-empty.
string[] visible_cameras
