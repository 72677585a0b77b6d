# All objects the slotlifter perception node found in one synchronised frame set.

# stamp: the input frame set's stamp (not the time inference finished);
# frame_id: the world/rig frame every position below is in.
std_msgs/Header header

# Monotonically increasing id of the input frame set; a gap means frame sets were dropped
# because inference was slower than the cameras.
uint64 sequence

# The objects (the background/table is not one of them).
SlotObject[] objects

# One label image per camera at the camera's native resolution: 16UC1 (or mono8), value 0 =
# background, otherwise the track_id of the object seen at that pixel.
# camera_names[i] names the camera of label_masks[i].
string[] camera_names
sensor_msgs/Image[] label_masks

# Cameras of the rig that delivered no image for this frame set (the objects were found
# with the others).
string[] missing_cameras
