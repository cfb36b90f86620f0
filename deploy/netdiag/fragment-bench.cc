// fragment-bench: how long a reliable Fast DDS 2.9 writer takes to get TOTAL bytes to one reader
// across a lossy link when they travel as one sample or as K samples (K instances of a keyed
// topic, the QoS of atena_weights_*: RELIABLE, KEEP_LAST 1, heartbeat HB_MS, default 20 ms). Each
// round the writer writes the K samples and waits for the reader's one-sample ack; the printed
// times are write → ack received, so they include the ack's one-way trip.
// Why it exists: a reader asks for the fragments it misses with one NACK_FRAG per sample, holding
// at most 256 fragment numbers (FragmentNumberSet_t), so a sample of more than 256 fragments is
// repaired one 256-fragment window at a time; K samples of ≤ 256 fragments are repaired in
// parallel. A diagnostic, built by CMake as build/bin/fragment-bench (target fragment-bench) and
// run between two network namespaces by deploy/netdiag/fragment-bench.sh.
// Usage: fragment-bench pub|sub PEER_IP ROUNDS TOTAL_BYTES K MAX_MESSAGE_SIZE   (domain 93)
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <iostream>
#include <set>
#include <thread>
#include <vector>
using namespace eprosima::fastdds::dds;
using namespace eprosima::fastrtps::rtps;
struct Blob {
  uint32_t id = 0, round = 0;
  std::vector<uint8_t> data;
};
class BlobType : public TopicDataType {
 public:
  BlobType() {
    setName("Blob");
    m_typeSize = 4 * 1024 * 1024;
    m_isGetKeyDefined = true;
  }
  bool serialize(void* d, SerializedPayload_t* p) override {
    auto* b = static_cast<Blob*>(d);
    uint32_t n = b->data.size();
    if (p->max_size < 16 + n) return false;
    uint8_t hdr[4] = {0, 1, 0, 0};
    memcpy(p->data, hdr, 4);
    memcpy(p->data + 4, &b->id, 4);
    memcpy(p->data + 8, &b->round, 4);
    memcpy(p->data + 12, &n, 4);
    memcpy(p->data + 16, b->data.data(), n);
    p->length = 16 + n;
    p->encapsulation = CDR_LE;
    return true;
  }
  bool deserialize(SerializedPayload_t* p, void* d) override {
    auto* b = static_cast<Blob*>(d);
    uint32_t n;
    if (p->length < 16) return false;
    memcpy(&b->id, p->data + 4, 4);
    memcpy(&b->round, p->data + 8, 4);
    memcpy(&n, p->data + 12, 4);
    if (p->length < 16 + n) return false;
    b->data.assign(p->data + 16, p->data + 16 + n);
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* d) override {
    auto* b = static_cast<Blob*>(d);
    return [b] { return 16 + (uint32_t)b->data.size(); };
  }
  void* createData() override { return new Blob; }
  void deleteData(void* d) override { delete static_cast<Blob*>(d); }
  bool getKey(void* d, InstanceHandle_t* h, bool) override {
    auto* b = static_cast<Blob*>(d);
    memset(h->value, 0, 16);
    memcpy(h->value, &b->id, 4);
    return true;
  }
};
// What a writer and a reader of atena_weights_* share: RELIABLE, KEEP_LAST 1, up to 64 instances.
template <typename Qos>
Qos WeightsQos(Qos q) {
  q.reliability().kind = RELIABLE_RELIABILITY_QOS;
  q.history().kind = KEEP_LAST_HISTORY_QOS;
  q.history().depth = 1;
  q.resource_limits().max_instances = 64;
  q.resource_limits().max_samples = 64;
  q.resource_limits().max_samples_per_instance = 1;
  q.endpoint().history_memory_policy = DYNAMIC_REUSABLE_MEMORY_MODE;
  return q;
}
int main(int argc, char** argv) {
  if (argc != 7 || (std::string(argv[1]) != "pub" && std::string(argv[1]) != "sub")) {
    std::cerr << "usage: fragment-bench pub|sub PEER_IP ROUNDS TOTAL_BYTES K MAX_MESSAGE_SIZE\n";
    return 2;
  }
  const bool pub = std::string(argv[1]) == "pub";
  const std::string peer = argv[2];
  const int rounds = atoi(argv[3]);
  const size_t total = atol(argv[4]);
  const int K = atoi(argv[5]);
  const uint32_t maxmsg = atoi(argv[6]);
  if (rounds < 1 || K < 1 || K > 64 || total < (size_t)K || total > 4000000 || maxmsg < 512) {
    std::cerr << "fragment-bench: need ROUNDS >= 1, 1 <= K <= 64, K <= TOTAL_BYTES <= 4000000, "
                 "MAX_MESSAGE_SIZE >= 512\n";
    return 2;
  }
  DomainParticipantQos pq;
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->maxMessageSize = maxmsg;
  udp->sendBufferSize = udp->receiveBufferSize = 4 << 20;
  pq.transport().user_transports.push_back(udp);
  pq.transport().use_builtin_transports = false;
  Locator_t loc;
  IPLocator::setIPv4(loc, peer);
  loc.port = 7410 + 250 * 93 + 0;
  loc.kind = LOCATOR_KIND_UDPv4;
  pq.wire_protocol().builtin.initialPeersList.push_back(loc);
  auto* part = DomainParticipantFactory::get_instance()->create_participant(93, pq);
  TypeSupport ts(new BlobType);
  ts.register_type(part);
  Topic* tdata = part->create_topic("h7/data", "Blob", TOPIC_QOS_DEFAULT);
  Topic* tack = part->create_topic("h7/ack", "Blob", TOPIC_QOS_DEFAULT);
  Publisher* P = part->create_publisher(PUBLISHER_QOS_DEFAULT);
  Subscriber* S = part->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
  DataWriterQos wqos = WeightsQos(P->get_default_datawriter_qos());
  wqos.reliable_writer_qos().times.heartbeatPeriod = {
      0, (uint32_t)(1000000 * atoi(getenv("HB_MS") ? getenv("HB_MS") : "20"))};
  DataWriter* w = P->create_datawriter(pub ? tdata : tack, wqos);
  DataReader* r = S->create_datareader(pub ? tack : tdata, WeightsQos(S->get_default_datareader_qos()));
  auto matched = [&] {
    PublicationMatchedStatus a;
    SubscriptionMatchedStatus b;
    w->get_publication_matched_status(a);
    r->get_subscription_matched_status(b);
    return a.current_count > 0 && b.current_count > 0;
  };
  while (!matched()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  Blob s;
  SampleInfo info;
  if (pub) {
    std::vector<double> lat;
    for (int rd = 0; rd < rounds; ++rd) {
      auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < K; ++k) {
        Blob b;
        b.id = k;
        b.round = rd;
        b.data.resize(total / K);
        for (size_t i = 0; i < b.data.size(); ++i) b.data[i] = (uint8_t)(i * 31 + k + rd);
        w->write(&b);
      }
      bool got = false;
      while (!got) {
        r->wait_for_unread_message({5, 0});
        while (r->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK)
          if (info.valid_data && (int)s.round == rd) got = true;
      }
      lat.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    auto v = lat;
    std::sort(v.begin(), v.end());
    double sum = 0;
    for (double x : v) sum += x;
    printf("K=%d bytes=%zu maxmsg=%u rounds=%d  mean %.0f ms  median %.0f ms  p90 %.0f ms  max %.0f ms\n", K,
           total, maxmsg, rounds, sum / v.size(), v[v.size() / 2], v[v.size() * 9 / 10], v.back());
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  } else {
    std::vector<std::set<uint32_t>> seen(rounds + 1);
    int done = -1;
    while (done < rounds - 1) {
      r->wait_for_unread_message({1, 0});
      while (r->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data || (int)s.round >= rounds) continue;
        bool ok = s.data.size() == total / K;
        for (size_t i = 0; ok && i < s.data.size(); i += 997)
          ok = s.data[i] == (uint8_t)(i * 31 + s.id + s.round);
        if (!ok) {
          fprintf(stderr, "corrupt sample\n");
          return 1;
        }
        seen[s.round].insert(s.id);
        if ((int)seen[s.round].size() == K) {
          Blob a;
          a.id = 0;
          a.round = s.round;
          w->write(&a);
          done = s.round;
        }
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2000));
  }
  part->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(part);
  return 0;
}
