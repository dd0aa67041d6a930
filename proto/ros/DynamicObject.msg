# A dynamic object found in an observation; /metaroom/dynamic_objects.
uint64 event_id
int64 object_id
int64 track_id
string room
int64 observation_id
string class_name
float64[3] centroid
float64[3] box_center
float64[3] box_extent
float64 box_yaw
uint32 points
float64 class_score
float64 pickup_score
Time stamp
