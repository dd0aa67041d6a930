#ifndef METAROOM_PROTO_TOPICS_H
#define METAROOM_PROTO_TOPICS_H
/* DDS topic names of metaroom. ROS 2 maps topic /metaroom/x to DDS topic rt/metaroom/x. */
#include "metaroom_msgs.h"

#ifdef __cplusplus
extern "C" {
#endif

extern const char* const METAROOM_TOPIC_SWEEP_FRAMES;    /* rt/metaroom/sweep_frames */
extern const char* const METAROOM_TOPIC_SWEEP_ACKS;      /* rt/metaroom/sweep_acks */
extern const char* const METAROOM_TOPIC_OBSERVATIONS;    /* rt/metaroom/observations */
extern const char* const METAROOM_TOPIC_DYNAMIC_OBJECTS; /* rt/metaroom/dynamic_objects */
extern const char* const METAROOM_TOPIC_ANOMALIES;       /* rt/metaroom/anomalies */
extern const char* const METAROOM_TOPIC_QUERY_REQUESTS;  /* rt/metaroom/query_requests */
extern const char* const METAROOM_TOPIC_QUERY_REPLIES;   /* rt/metaroom/query_replies */

/* SweepAck_.status values. */
enum {
  METAROOM_ACK_STORED = 0,
  METAROOM_ACK_REJECTED = 1,
  METAROOM_ACK_PROCESSED = 2,
  METAROOM_ACK_FAILED = 3
};

/* SweepFrame_.encoding values. */
extern const char* const METAROOM_ENCODING_DEPTH16_MM;  /* "depth16_mm" */
extern const char* const METAROOM_ENCODING_POINTCLOUD2; /* "pointcloud2" */

#ifdef __cplusplus
}
#endif
#endif
