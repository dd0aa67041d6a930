# One frame of a pan-tilt sweep; publish on /metaroom/sweep_frames (DDS rt/metaroom/sweep_frames).
# QoS: reliable, keep all. See docs/dds.md.
string robot
string room
string sweep_id
uint32 frame_index
uint32 frame_count
Time stamp
float64[16] t_map_camera      # T_map_camera estimate, row-major 4x4 [m]
Odometry[<=1] odometry        # optional
Intrinsics intrinsics
string encoding               # "depth16_mm" or "pointcloud2"
uint32 width
uint32 height
uint16[] depth_mm             # depth16_mm: width*height millimetres, 0 = no return
uint8[] rgb                   # depth16_mm: empty or width*height*3 (rgb8)
PointField[] fields           # pointcloud2: as sensor_msgs/PointCloud2
bool is_bigendian
uint32 point_step
uint32 row_step
uint8[] data
bool is_dense
Detection[] detections        # optional
