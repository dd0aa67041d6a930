#ifndef METAROOM_PROTO_TOPICS_H
#define METAROOM_PROTO_TOPICS_H
/* DDS topic names of metaroom. ROS 2 maps topic /metaroom/x to DDS topic rt/metaroom/x. */
#include "metaroom_msgs.h"

#ifdef __cplusplus
extern "C" {
#endif

extern const char* const METAROOM_TOPIC_SWEEP_ACKS; /* rt/metaroom/sweep_acks */

#ifdef __cplusplus
}
#endif
#endif
