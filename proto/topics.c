#include "topics.h"

const char* const METAROOM_TOPIC_SWEEP_FRAMES = "rt/metaroom/sweep_frames";
const char* const METAROOM_TOPIC_SWEEP_ACKS = "rt/metaroom/sweep_acks";
const char* const METAROOM_TOPIC_OBSERVATIONS = "rt/metaroom/observations";
const char* const METAROOM_TOPIC_DYNAMIC_OBJECTS = "rt/metaroom/dynamic_objects";
const char* const METAROOM_TOPIC_ANOMALIES = "rt/metaroom/anomalies";
const char* const METAROOM_TOPIC_QUERY_REQUESTS = "rt/metaroom/query_requests";
const char* const METAROOM_TOPIC_QUERY_REPLIES = "rt/metaroom/query_replies";

const char* const METAROOM_ENCODING_DEPTH16_MM = "depth16_mm";
const char* const METAROOM_ENCODING_POINTCLOUD2 = "pointcloud2";
