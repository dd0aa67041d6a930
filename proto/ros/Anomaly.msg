# Something unexpected in a room; /metaroom/anomalies.
uint64 event_id
int64 anomaly_id
string room
int64 observation_id
int64 object_id
string kind
string description
float64 score
Time stamp
