#include "topics.h"

const char* const METAROOM_TOPIC_SWEEP_ACKS = "rt/metaroom/sweep_acks";
