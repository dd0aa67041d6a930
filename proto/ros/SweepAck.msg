# The daemon's answer about one sweep; /metaroom/sweep_acks.
uint8 STORED=0
uint8 REJECTED=1
uint8 PROCESSED=2
uint8 FAILED=3
string robot
string sweep_id
uint8 status
string reason
int64 observation_id
int64 metaroom_version
Time stamp
