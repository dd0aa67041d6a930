// The proto library builds, and an IDL type survives Cyclone DDS serialization: a real
// participant on loopback (config/cyclonedds.xml) writes a SweepAck and a reader takes it back.

#include "topics.h"

#include <dds/dds.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A private domain per test process, so parallel test runs never hear each other.
dds_domainid_t private_domain() { return static_cast<dds_domainid_t>(100 + getpid() % 100); }

TEST(Proto, TopicNamesFollowTheRos2Convention) {
  EXPECT_STREQ(METAROOM_TOPIC_SWEEP_ACKS, "rt/metaroom/sweep_acks");
  EXPECT_STREQ(metaroom_msgs_msg_dds__SweepAck__desc.m_typename,
               "metaroom_msgs::msg::dds_::SweepAck_");
}

TEST(Proto, SweepAckRoundTripsThroughCycloneDdsOnLoopback) {
  const std::string xml = read_file(std::string(METAROOM_SOURCE_DIR) + "/config/cyclonedds.xml");
  ASSERT_FALSE(xml.empty());
  const dds_domainid_t domain_id = private_domain();
  const dds_entity_t domain = dds_create_domain(domain_id, xml.c_str());
  ASSERT_GT(domain, 0) << dds_strretcode(domain);
  const dds_entity_t participant = dds_create_participant(domain_id, nullptr, nullptr);
  ASSERT_GT(participant, 0) << dds_strretcode(participant);
  const dds_entity_t topic = dds_create_topic(participant, &metaroom_msgs_msg_dds__SweepAck__desc,
                                              METAROOM_TOPIC_SWEEP_ACKS, nullptr, nullptr);
  ASSERT_GT(topic, 0) << dds_strretcode(topic);

  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  const dds_entity_t reader = dds_create_reader(participant, topic, qos, nullptr);
  const dds_entity_t writer = dds_create_writer(participant, topic, qos, nullptr);
  dds_delete_qos(qos);
  ASSERT_GT(reader, 0);
  ASSERT_GT(writer, 0);

  // Wait until the writer has matched the reader.
  for (int i = 0; i < 200; ++i) {
    dds_publication_matched_status_t st;
    dds_get_publication_matched_status(writer, &st);
    if (st.current_count > 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }

  metaroom_msgs_msg_dds__SweepAck_ sent{};
  sent.robot = const_cast<char*>("robot-1");
  sent.sweep_id = const_cast<char*>("2026-12-13T07:00:00Z-kitchen");
  sent.status = 2;
  sent.reason = const_cast<char*>("");
  sent.observation_id = 4711;
  sent.metaroom_version = 42;
  sent.stamp.sec = 1797000000;
  sent.stamp.nanosec = 123456789;
  ASSERT_EQ(dds_write(writer, &sent), DDS_RETCODE_OK);

  void* samples[1] = {nullptr};
  dds_sample_info_t info[1];
  int32_t n = 0;
  for (int i = 0; i < 300 && n <= 0; ++i) {
    n = dds_take(reader, samples, info, 1, 1);
    if (n <= 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(n, 1);
  ASSERT_TRUE(info[0].valid_data);
  const auto* got = static_cast<const metaroom_msgs_msg_dds__SweepAck_*>(samples[0]);
  EXPECT_STREQ(got->robot, sent.robot);
  EXPECT_STREQ(got->sweep_id, sent.sweep_id);
  EXPECT_EQ(got->status, 2);
  EXPECT_STREQ(got->reason, "");
  EXPECT_EQ(got->observation_id, 4711);
  EXPECT_EQ(got->metaroom_version, 42);
  EXPECT_EQ(got->stamp.sec, 1797000000);
  EXPECT_EQ(got->stamp.nanosec, 123456789u);
  dds_return_loan(reader, samples, n);
  EXPECT_EQ(dds_delete(domain), DDS_RETCODE_OK);
}

}  // namespace
