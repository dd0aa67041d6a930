# A sweep became an observation and a new meta-room version; /metaroom/observations.
uint64 event_id
string robot
string room
string sweep_id
int64 observation_id
int64 metaroom_version
int64 previous_version
uint64 points_added
uint64 points_removed
uint64 metaroom_points
uint32 object_count
float64 seconds_observation
float64 seconds_update
float64 seconds_total
Time stamp
